"""The closed-loop drivers of host systems: host algorithms (``cueing.systems.HostAlgorithm``) and
host plants (``cueing.systems.HostPlant``).

A host algorithm runs one configuration at a time on the host (it may call a library per frame);
its plant and observer are the loop's numba kernels, reached through ``host_frame`` of the one
factory (``cueing.drivers``), so that a host algorithm's run is the same loop as a kernel
algorithm's: frame k reads the aircraft inputs and the plant's sensors at t_k (the wiring's
``sensors``), resets the algorithm at k == 0, commands; the observer takes the frame; the plant
holds the commands over [t_k, t_k+1) and writes sample k + 1.

``HostGroup`` carries the instances, plants and sums of configurations of one host algorithm
across chunks; ``run`` has the semantics of ``cueing.batch.run_closed_loop_chunk``.
``HostPlantLoop`` runs one configuration's algorithm (kernel or host) with a host plant's instance
(a networked base), frame by frame.
"""

from __future__ import annotations

import numpy as np

from cueing.aot import workspace
from cueing.config import THESIS_ALGORITHM
from cueing.systems import MEASURED, MISSING, ClosedLoop, HostAlgorithm, HostPlant, Wiring, algorithm_of, drivers, plant
from cueing.tables import AIRCRAFT_INPUTS


class HostGroup:
    """Configurations ``configs`` of the host algorithm of ``loop``, at frame time ``dt_s``, their
    plants' parameter rows ``PP`` (one per configuration) and initial state ``PS0``."""

    def __init__(self, loop: ClosedLoop, configs, dt_s: float, PP: np.ndarray, PS0: np.ndarray):
        alg = loop.algorithm
        if not isinstance(alg, HostAlgorithm):
            raise TypeError(f"{alg.name!r} is not a host algorithm")
        self.loop, self.n = loop, len(configs)
        self.instances = [alg.make(c, dt_s) for c in configs]
        self.PP = np.ascontiguousarray(PP, dtype=np.float64)
        self.PS = np.tile(np.asarray(PS0, dtype=np.float64), (self.n, 1))
        self.Y = np.zeros((self.n, loop.plant.outputs.size))
        self.metrics = np.zeros((self.n, loop.observer_.sums.size))
        self.k0 = 0
        self._frame = drivers(loop).host_frame
        # the sensors each frame reads: (plant output column, algorithm input column)
        self._sensors = [(loop.plant.outputs.row[src], alg.inputs.row[dst]) for src, dst in loop.wiring.sensors]
        self._aircraft = [(c, alg.inputs.row[name]) for c, name in enumerate(AIRCRAFT_INPUTS) if name in alg.inputs.row]
        self._u = np.zeros(alg.inputs.size)
        self._o = np.zeros(alg.outputs.size)

    def run(self, inputs: np.ndarray, out: np.ndarray | None = None, fb: np.ndarray | None = None,
            future: np.ndarray | None = None, future_k0: int = 0) -> None:
        """Frames k0 .. k0 + T - 1 of aircraft inputs ``inputs`` (T, 5). ``out`` (n, T, outputs) and
        ``fb`` (n, T, plant outputs: the sensors each frame read) are written when given.
        ``future``: aircraft inputs known ahead (frames ``future_k0`` ..), handed to each
        instance as the frames after the current one (a replay's preview); None: causal."""
        plant, w, frame, u, o = self.loop.plant, workspace(), self._frame, self._u, self._o
        if self.k0 == 0:
            self.metrics[:] = 0.0
            for i in range(self.n):
                plant.output(self.PP[i], self.PS[i], 0, self.Y[i])
        for kk in range(inputs.shape[0]):
            k = self.k0 + kk
            a_in = inputs[kk]
            ahead = None if future is None else future[k + 1 - future_k0:]
            for i, inst in enumerate(self.instances):
                y = self.Y[i]
                if fb is not None:
                    fb[i, kk] = y
                for c, at in self._aircraft:
                    u[at] = a_in[c]
                for src, dst in self._sensors:
                    u[dst] = y[src]
                if k == 0:
                    inst.reset(u)
                inst.frame(u, o, ahead)
                frame(w, self.PP, self.PS, self.Y, self.metrics, inst.params_row, a_in, o, i, k)
                if out is not None:
                    out[i, kk] = o
        self.k0 += inputs.shape[0]


_LOOPS: dict = {}


def host_loop(alg: HostAlgorithm) -> ClosedLoop:
    """The closed loop of host algorithm ``alg`` with the motion base and the fidelity sums (the
    loop every replay, sweep and flight of a host configuration runs), made once per algorithm."""
    loop = _LOOPS.get(alg.name)
    if loop is None:
        loop = _LOOPS[alg.name] = ClosedLoop(alg, plant("motion-base"))
    return loop


def host_algorithm(cfg) -> HostAlgorithm | None:
    """The host algorithm configuration ``cfg`` names, None for a kernel one (the thesis core: no
    look-up, which would load the JIT)."""
    if cfg.algorithm == THESIS_ALGORITHM:
        return None
    alg = algorithm_of(cfg)
    return alg if isinstance(alg, HostAlgorithm) else None


class HostPlantLoop:
    """Configuration ``cfg``'s algorithm with ``instance`` of host plant ``system``, wired by ``wiring``.

    Frame k: ``instance.sample(k, y)``; the algorithm reads the aircraft inputs and the wired
    sensors of y (NaN when the sample is ``MISSING``: its envelope holds, then fades), resets at
    k == 0, commands; the observer takes the frame (its ``unmeasured`` kernel unless the sample was
    ``MEASURED``); ``instance.hold`` gets the wired commands for [t_k, t_k+1). The recorded plant
    output is the sample the algorithm read (the last one it had when it had none). A host
    algorithm's instance runs real time (its solves have their budget)."""

    def __init__(self, system: HostPlant, instance, cfg, dt_s: float, wiring: Wiring):
        alg = algorithm_of(cfg)
        self.loop = ClosedLoop(alg, system, wiring)
        self.instance = instance
        self._observe = drivers(self.loop).host_observe
        self._host = alg.make(cfg, dt_s) if isinstance(alg, HostAlgorithm) else None
        if self._host is not None:
            self._host.realtime = True
        else:  # the algorithm's own row driver (its loop with the motion base: compiled once for both)
            self._step_rows = drivers(ClosedLoop(alg, plant("motion-base"))).step_rows
        self._sensors = [(system.outputs.row[src], alg.inputs.row[dst]) for src, dst in wiring.sensors]
        command = {dst: src for src, dst in wiring.commands}
        self._commands = [alg.outputs.row[command[name]] for name in system.inputs]
        self._aircraft = [(c, alg.inputs.row[name]) for c, name in enumerate(AIRCRAFT_INPUTS) if name in alg.inputs.row]
        self._u, self._o = np.zeros((1, alg.inputs.size)), np.zeros((1, alg.outputs.size))
        self._y, self._last_y = np.zeros(system.outputs.size), np.zeros(system.outputs.size)
        self._cmd = np.zeros(len(system.inputs))

    def warm_up(self, P) -> None:
        """Compile (or load) the kernels on scratch rows, so that the first frame is on time."""
        scratch = np.zeros((1, self.loop.observer_.sums.size))
        if self._host is None:
            S = np.zeros((1, self.loop.algorithm.state.size))
            self._step_rows(P[:1], S, self._u, self._o, True, workspace())
            self._step_rows(P[:1], S, self._u, self._o, False, workspace())
            p_row = P[0]
        else:
            p_row = self._host.params_row
        self._observe(workspace(), scratch[0], p_row, self._u[0], self._o[0], self._y, True)

    def closed_loop_chunk(self, P, PP, S, PS, Y, inputs, out, fb, metrics, k0) -> None:
        """``cueing.batch.run_closed_loop_chunk``'s call for one configuration (row 0 of P, S, Y,
        metrics; PP and PS unused: the plant is the instance)."""
        u, o, y, w = self._u[0], self._o[0], self._y, workspace()
        record = out.shape[1] == inputs.shape[0]
        for kk in range(inputs.shape[0]):
            k = k0 + kk
            status = self.instance.sample(k, y)
            a_in = inputs[kk]
            for c, at in self._aircraft:
                u[at] = a_in[c]
            for src, dst in self._sensors:
                u[dst] = y[src]
            if status != MISSING:
                self._last_y[:] = y
            Y[0] = self._last_y
            if record:
                fb[0, kk] = self._last_y
            if k == 0:
                metrics[0] = 0.0
            if self._host is None:
                if k == 0:
                    self._step_rows(P, S, self._u, self._o, True, w)
                self._step_rows(P, S, self._u, self._o, False, w)
                p_row = P[0]
            else:
                if k == 0:
                    self._host.reset(u)
                self._host.frame(u, o, None)
                p_row = self._host.params_row
            if record:
                out[0, kk] = o
            self._observe(w, metrics[0], p_row, u, o, y, status == MEASURED)
            for j, c in enumerate(self._commands):
                self._cmd[j] = o[c]
            self.instance.hold(self._cmd, k)
