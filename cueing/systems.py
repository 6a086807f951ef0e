"""Systems with declared interfaces, their registry, and the closed loop that wires them.

A system declares its tables (``cueing.tables.Region``: parameters, state, inputs, outputs, by
name with units), where its regions sit in a block workspace, and its numba block kernels:

* an **algorithm** (cueing): ``load(w, P_rows, S_rows, i0, n)``, ``store(w, S_rows, i0, n)``,
  ``reset(w, n)`` (from the first frame's inputs), ``frame(w, n)`` (inputs -> outputs);
  its regions lie in the first ``ALGORITHM_SLOTS`` slots of the workspace;
* a **plant**: ``load(w, PP, PS, i0, n) -> ctx``, ``step(w, n, command_at, k, ctx)`` (hold the
  commands at ``command_at``, in its input order, for one frame; outputs of sample k + 1),
  ``store(w, PS, i0, n)`` and ``output(pp, ps, k, y)`` (one row's sample k, no step);
* a **host algorithm** (``HostAlgorithm``): one configuration at a time on the host, so that it may
  call a library per frame (the MPC's QP solver): ``make(configuration, dt_s)`` gives an instance
  with ``params_row`` (its parameter region's values, for observers), ``reset(u)`` and
  ``frame(u, out, future)`` (one row of its inputs in, one row of its outputs out; ``future``: the
  aircraft inputs of the frames ahead when a replay knows them, else None); the drivers write its
  rows into the workspace slots of its regions, so observers and plants see it as any algorithm;
* a **host plant** (``HostPlant``): a plant outside the process, one configuration (a networked
  base): its instance ``sample(k, y)`` writes its output of sample k (the sensors frame k reads) and
  returns ``MEASURED``, ``PREDICTED`` (ridden through a lost sample) or ``MISSING`` (``y`` NaN: the
  algorithm's envelope holds), ``hold(commands, k)`` holds the commands, in its input order, over
  [t_k, t_k+1); ``cueing.host.HostPlantLoop`` drives it;
* an **observer**: ``kernel(w, n, at)`` accumulating into its sums from the offsets ``at`` of the
  signals it reads (``reads``: (system, signal) pairs, system "algorithm" for an input, output
  or parameter, "plant" for a plant output).

``register`` files a system under its name (``ALGORITHMS``, ``PLANTS``, ``OBSERVERS``): a new
algorithm or plant is one module that declares its tables and kernels and registers itself.
``ClosedLoop(algorithm, plant, wiring)`` names each connection once; ``drivers(loop)`` gives its
drivers from the one factory (``cueing.drivers``), made once per loop.
"""

from __future__ import annotations

import importlib
from collections import namedtuple
from dataclasses import dataclass, field
from typing import Callable

from cueing.layout import M
from cueing.tables import AIRCRAFT_INPUTS, COMMAND_WIRING, INPUTS, LANES, OUTPUTS, SENSOR_WIRING, Region

ALGORITHM_SLOTS = M[0] // LANES
"""The block workspace's algorithm area: the thesis core's regions, before the observer's sums
(``cueing.tables.CORE_REGIONS``) and the plant's; an algorithm's regions lie inside it."""


def offsets(region: Region, base: int):
    """Namedtuple of workspace offsets (lane 0) of ``region``'s slots placed at slot ``base``: for a
    system declared outside ``cueing.tables`` (the shipped ones read the generated constants)."""
    kind = namedtuple(region.kind or f"{region.prefix}Offsets", [name for name, _, _ in region.fields()])
    return kind(*[(base + row) * LANES for _, row, _ in region.fields()])


class _Regions:
    """Regions placed in the workspace's algorithm area at ``bases``, each looked up by kind."""

    def _check_bases(self):
        spans = sorted((b, b + self._region(k).size, k) for k, b in self.bases.items())
        for (_, end, a), (start, _, b) in zip(spans, spans[1:]):
            if end > start:
                raise ValueError(f"algorithm {self.name!r}: regions {a} and {b} overlap in the workspace")
        if spans[-1][1] > ALGORITHM_SLOTS:
            raise ValueError(f"algorithm {self.name!r}: needs {spans[-1][1]} workspace slots, the algorithm "
                             f"area has {ALGORITHM_SLOTS}")

    def _region(self, kind: str) -> Region:
        return self.scratch[kind] if kind in self.scratch else getattr(self, kind)

    def at(self, kind: str, name: str) -> int:
        """Workspace offset (lane 0) of slot ``name`` of region ``kind`` ("params", "inputs", ...)."""
        region = self._region(kind)
        if name not in region.row:
            raise KeyError(f"algorithm {self.name!r} has no {kind[:-1]} {name!r}")
        return (self.bases[kind] + region.row[name]) * LANES


@dataclass(frozen=True, eq=False)
class Algorithm(_Regions):
    """A cueing algorithm: its tables, the slot base of each region, its block kernels."""

    name: str
    params: Region
    state: Region
    inputs: Region
    outputs: Region
    bases: dict  # "params", "state", "inputs", "outputs" (and any scratch) -> first slot
    load: Callable
    store: Callable
    reset: Callable
    frame: Callable
    compile_params: Callable | None = None  # (configuration, dt_s) -> parameter row
    scratch: dict = field(default_factory=dict)  # further regions by name (workspace only)

    def __post_init__(self):
        self._check_bases()


@dataclass(frozen=True, eq=False)
class HostAlgorithm(_Regions):
    """A cueing algorithm run on the host, one configuration at a time (see the module docstring):
    its tables, where the drivers place them in the workspace, and ``make``."""

    name: str
    params: Region
    inputs: Region
    outputs: Region
    bases: dict  # "params", "inputs", "outputs" -> first slot
    make: Callable  # (configuration, dt_s) -> instance (params_row, reset(u), frame(u, out, future))
    scratch: dict = field(default_factory=dict)

    def __post_init__(self):
        self._check_bases()


@dataclass(frozen=True, eq=False)
class Plant:
    """A plant behind the seam: its tables, its regions' slot bases, its kernels."""

    name: str
    params: Region
    state: Region
    inputs: tuple
    outputs: Region
    outputs_base: int  # first slot of its outputs in the workspace
    load: Callable
    step: Callable
    store: Callable
    output: Callable

    def at(self, name: str) -> int:
        if name not in self.outputs.row:
            raise KeyError(f"plant {self.name!r} has no output {name!r}")
        return (self.outputs_base + self.outputs.row[name]) * LANES


MEASURED, PREDICTED, MISSING = range(3)
"""What a host plant's sample of a frame is: measured, predicted in place of a lost one, or none."""


@dataclass(frozen=True, eq=False)
class HostPlant:
    """A plant outside the process (see the module docstring): the algorithm outputs it holds
    (``inputs``, by name), its outputs (a region placed at ``outputs_base`` for the observers); its
    instances are made with their link's settings and handed to ``cueing.host.HostPlantLoop``."""

    name: str
    inputs: tuple
    outputs: Region
    outputs_base: int

    at = Plant.at


@dataclass(frozen=True, eq=False)
class Observer:
    """An observer: the signals it reads, its sums (a region at ``base``), its block kernel, and the
    kernel of a frame whose plant outputs were not measured (a host plant's lost sample; default: the
    same)."""

    name: str
    reads: tuple  # ((system, kind, signal), ...), system "algorithm" (kind its region) or "plant"
    sums: Region
    base: int
    kernel: Callable
    unmeasured: Callable | None = None


ALGORITHMS: dict[str, Algorithm | HostAlgorithm] = {}
PLANTS: dict[str, Plant | HostPlant] = {}
OBSERVERS: dict[str, Observer] = {}
SHIPPED = ("cueing.core", "cueing.plant.kernel", "cueing.observers", "cueing.mpc.algorithm")  # the modules that register the shipped systems


def _lookup(table: dict, kind: str, name: str):
    for module in SHIPPED:
        importlib.import_module(module)
    if name not in table:
        raise KeyError(f"no {kind} {name!r} is registered (registered: {', '.join(sorted(table))})")
    return table[name]


def algorithm(name: str) -> Algorithm | HostAlgorithm:
    """The registered algorithm ``name`` (the shipped ones register on first look-up)."""
    return _lookup(ALGORITHMS, "algorithm", name)


def algorithm_of(cfg) -> Algorithm | HostAlgorithm:
    """The algorithm a configuration names (``CueingConfig.algorithm``). A ConfigError if none is
    registered under that name, or if its inputs and outputs are not the recording's
    (``cueing.tables.INPUTS``, ``OUTPUTS``: what replays, recordings and metrics read), or a kernel
    algorithm has no ``compile_params`` (a configuration is compiled into its parameter row)."""
    from cueing.errors import ConfigError

    try:
        alg = algorithm(cfg.algorithm)
    except KeyError as e:
        raise ConfigError("algorithm", e.args[0]) from None
    if alg.inputs.names != INPUTS.names or alg.outputs.names != OUTPUTS.names:
        raise ConfigError("algorithm", f"{alg.name!r} does not take and give the recording's signals "
                                       "(cueing.tables INPUTS and OUTPUTS): it runs through ClosedLoop's drivers, "
                                       "not from a configuration")
    if isinstance(alg, Algorithm) and alg.compile_params is None:
        raise ConfigError("algorithm", f"{alg.name!r} has no compile_params: a configuration cannot select it")
    return alg


def plant(name: str) -> Plant:
    return _lookup(PLANTS, "plant", name)


def observer(name: str) -> Observer:
    return _lookup(OBSERVERS, "observer", name)


def register(system):
    """File ``system`` under its name; returns it (a registered name cannot be taken twice)."""
    table = {Algorithm: ALGORITHMS, HostAlgorithm: ALGORITHMS, Plant: PLANTS, HostPlant: PLANTS,
             Observer: OBSERVERS}[type(system)]
    if table.get(system.name, system) is not system:
        raise ValueError(f"a {type(system).__name__.lower()} {system.name!r} is registered already")
    table[system.name] = system
    return system


@dataclass(frozen=True)
class Wiring:
    """The loop's connections, each once: (plant output -> algorithm input) sensors and (algorithm
    output -> plant input) commands (every plant input must be driven)."""

    sensors: tuple = SENSOR_WIRING
    commands: tuple = COMMAND_WIRING


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """An algorithm, a plant and an observer, wired. ``key`` names its drivers (and their cache)."""

    algorithm: Algorithm | HostAlgorithm
    plant: Plant | HostPlant
    wiring: Wiring = Wiring()
    observer: Observer | None = None

    @property
    def key(self) -> str:
        parts = (self.algorithm.name, self.plant.name, self.observer_.name)
        return "__".join("".join(c if c.isalnum() else "_" for c in p) for p in parts)

    @property
    def observer_(self) -> Observer:
        return self.observer or observer("fidelity")

    def bindings(self) -> dict:
        """The names ``cueing.drivers``' templates read, for this loop."""
        a, p, obs = self.algorithm, self.plant, self.observer_
        driven = [dst for _, dst in self.wiring.commands]
        if sorted(driven) != sorted(p.inputs):
            raise ValueError(f"loop {self.key}: the commands drive plant inputs {sorted(driven)}, the plant has "
                             f"{sorted(p.inputs)}")
        command = dict((dst, src) for src, dst in self.wiring.commands)

        def signal(system, kind, name):
            return p.at(name) if system == "plant" else a.at(kind, name)

        kernels = (a.load, a.store, a.reset, a.frame) if isinstance(a, Algorithm) else (None,) * 4
        return dict(
            ALG_LOAD=kernels[0], ALG_STORE=kernels[1], ALG_RESET=kernels[2], ALG_FRAME=kernels[3],
            U0=a.bases["inputs"] * LANES, N_IN=a.inputs.size, O0=a.bases["outputs"] * LANES, N_OUT=a.outputs.size,
            P0=a.bases["params"] * LANES, N_P=a.params.size,
            AIRCRAFT_AT=tuple((c, a.at("inputs", name)) for c, name in enumerate(AIRCRAFT_INPUTS)
                              if name in a.inputs.row),
            PLANT_LOAD=getattr(p, "load", None), PLANT_STEP=getattr(p, "step", None),
            PLANT_STORE=getattr(p, "store", None), PLANT_OUTPUT=getattr(p, "output", None),
            Y0=p.outputs_base * LANES, N_Y=p.outputs.size,
            SENSOR_AT=tuple((p.at(src), a.at("inputs", dst)) for src, dst in self.wiring.sensors),
            COMMAND_AT=tuple(a.at("outputs", command[name]) for name in p.inputs),
            OBSERVE=obs.kernel, OBSERVE_UNMEASURED=obs.unmeasured or obs.kernel,
            OBSERVER_AT=(obs.base * LANES,) + tuple(signal(*r) for r in obs.reads),
            M0=obs.base * LANES,
            N_SUMS=obs.sums.size,
        )


_DRIVERS: dict = {}


def drivers(loop: ClosedLoop):
    """The loop's drivers (``cueing.drivers.make_drivers``), made once per loop key."""
    made = _DRIVERS.get(loop.key)
    if made is None:
        from cueing.drivers import make_drivers

        made = _DRIVERS[loop.key] = make_drivers(loop)
    return made

