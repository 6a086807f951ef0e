"""Sweep specifications: sources (histories or scenarios) x configurations x a parameter grid.

A spec is a TOML file::

    histories = ["fc1", "my_flight.mcap"]     # shipped names or .csv/.mcap files
    scenarios = ["fc2"]                      # formation flights, flown once each
    seeds = [1, 2, 3]                        # each scenario flown at each seed (default: the scenario's own)
    ratings = true                           # thesis presets: the pilot's ratings, validation.csv
    configs = ["fc1/af1-1", "my.toml"]         # presets or TOML files (default: final)
    set = ["schedule.enabled=false"]         # fixed overrides applied to every case
    plant = "rigid-beam"                     # default: each configuration's own
    metrics = ["corr_az", "perceived_err_rms"]   # default: all
    block_configs = 128                      # configurations per lockstep block (default: by memory)

    [grid]
    "heave.kp" = { from = 0.1, to = 10, steps = 100 }
    "heave.tau_il_s" = { from = 0.02, to = 6, steps = 100, scale = "log" }
    "heave.algorithm" = ["AF1", "AF2"]       # or a list of values

    [[group]]                                # optional: a source with its own configurations
    history = "fc2"
    configs = ["fc2/af1-3"]
    # seeds = [1, 2]                         # a scenario group's own seeds

The cases are every source x configuration (plus every group's) x grid point,
numbered in that order; a case's key is (source, configuration, grid values).
Every field is checked when the spec is read (each grid value against each
configuration), and a bad one is a one-line :class:`FlightsimError` naming the
file and the field.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flightsim.errors import FlightsimError

PLANTS = ("rigid-beam", "identified", "lti")  # cueing.plant.config.PLANT_MODELS; a test checks
TOP_KEYS = ("name", "histories", "scenarios", "seeds", "configs", "set", "plant", "metrics", "block_configs", "ratings",
            "rank", "constraints", "grid", "group")
GROUP_KEYS = ("history", "scenario", "seeds", "configs")
RANK_METRIC = "perceived_err_rms"
"""The default ranking's metric (report.html, lower is better)."""
RANK_CONSTRAINTS = ("limit_time_frac<=0.01",)
"""The default ranking's constraints: a case at a clamp or stop beyond 1 % of its frames ranks after every
case that meets them (``constraints = []`` in a spec drops them)."""
VALIDATION_SEEDS = (1, 2, 3)
RANGE_KEYS = ("from", "to", "steps", "scale")
MAX_CASES = 10_000_000


@dataclass(frozen=True)
class Axis:
    """One grid dimension: the dotted setting and its values."""

    name: str
    values: tuple

    def label(self, i: int) -> str:
        return format_value(self.values[i])


@dataclass(frozen=True)
class Source:
    """A history (shipped name or file) or a scenario flown once (at ``seed``, or its own seed when None)."""

    kind: str  # "history" or "scenario"
    spec: str
    seed: int | None = None

    @property
    def label(self) -> str:
        if self.kind == "history":
            return self.spec
        return f"scenario:{self.spec}" + ("" if self.seed is None else f":seed={self.seed}")


@dataclass(frozen=True)
class Group:
    source: Source
    configs: tuple[str, ...]


@dataclass(frozen=True)
class SweepSpec:
    """A resolved sweep: groups of (source, configurations), the grid, fixed settings."""

    name: str
    groups: tuple[Group, ...]
    axes: tuple[Axis, ...] = ()
    settings: tuple[str, ...] = ()
    plant: str | None = None
    metrics: tuple[str, ...] = ()
    block_configs: int | None = None
    thesis: bool = False  # rows carry the pilot's ratings (the thesis sweeps, or ratings = true)
    origin: str = "spec"
    rank: str = RANK_METRIC
    constraints: tuple[str, ...] = RANK_CONSTRAINTS

    @property
    def n_points(self) -> int:
        return math.prod(len(a.values) for a in self.axes)

    @property
    def n_cases(self) -> int:
        return sum(len(g.configs) for g in self.groups) * self.n_points

    def points(self):
        """Grid points in order: tuples of value indices."""
        return itertools.product(*(range(len(a.values)) for a in self.axes))


def format_value(v: Any) -> str:
    """A grid value as results.csv writes it (floats round-trip: ``repr``)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return format_value(v)


class _Where:
    """Errors of one spec file: ``FILE: FIELD: message``."""

    def __init__(self, origin: str):
        self.origin = origin

    def error(self, fld: str, message: str) -> FlightsimError:
        return FlightsimError(f"{self.origin}: {fld}: {message}")


def _strings(w: _Where, fld: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
        raise w.error(fld, f"expected a list of names, got {value!r}")
    return tuple(value)


def _range_axis(w: _Where, fld: str, r: dict) -> tuple:
    for k in r:
        if k not in RANGE_KEYS:
            raise w.error(f"{fld}.{k}", f"unknown key (a range has {', '.join(RANGE_KEYS)})")
    for k in ("from", "to", "steps"):
        if k not in r:
            raise w.error(fld, f"a range needs from, to and steps (missing {k})")
    lo, hi, steps, scale = r["from"], r["to"], r["steps"], r.get("scale", "linear")
    for k, v in (("from", lo), ("to", hi)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise w.error(f"{fld}.{k}", f"expected a finite number, got {v!r}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise w.error(f"{fld}.steps", f"expected a whole number of at least 1, got {steps!r}")
    if scale not in ("linear", "log"):
        raise w.error(f"{fld}.scale", f"expected \"linear\" or \"log\", got {scale!r}")
    if steps == 1 and lo != hi:
        raise w.error(f"{fld}.steps", "1 step needs from == to")
    if scale == "log" and not (lo > 0 and hi > 0):
        raise w.error(f"{fld}.from", "a log range needs from and to above zero")
    import numpy as np

    vals = np.geomspace(lo, hi, steps) if scale == "log" else np.linspace(lo, hi, steps)
    return tuple(float(v) for v in vals)


def _grid_axes(w: _Where, grid: Any, prefix: str = "") -> list[Axis]:
    """``[grid]``: dotted keys or nested tables down to a list of values or a range table."""
    if not isinstance(grid, dict):
        raise w.error(prefix or "grid", f"expected a table, got {grid!r}")
    axes = []
    for key, value in grid.items():
        name = f"{prefix}.{key}" if prefix else key
        fld = f"grid.{name}"
        if isinstance(value, dict) and "from" in value:
            axes.append(Axis(name, _range_axis(w, fld, value)))
        elif isinstance(value, dict):
            axes.extend(_grid_axes(w, value, name))
        elif isinstance(value, list):
            if not value:
                raise w.error(fld, "the list of values is empty")
            kinds = {"bool" if isinstance(v, bool) else "number" if isinstance(v, (int, float))
                     else "string" if isinstance(v, str) else "other" for v in value}
            if len(kinds) > 1 or "other" in kinds:
                raise w.error(fld, f"values must be all numbers, all strings or all true/false, got {value!r}")
            if kinds == {"number"} and not all(math.isfinite(v) for v in value):
                raise w.error(fld, f"values must be finite, got {value!r}")
            vals = tuple(value)
            if len(set(vals)) != len(vals):
                raise w.error(fld, "a value repeats")
            axes.append(Axis(name, vals))
        else:
            raise w.error(fld, f"expected a list of values or {{ from, to, steps }}, got {value!r}")
    return axes


def _seeds(w: _Where, fld: str, value: Any) -> tuple:
    """A list of seeds (whole numbers >= 0, none repeated); (None,) when not given: the scenario's own."""
    if value is None:
        return (None,)
    if not isinstance(value, list) or not value or not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value):
        raise w.error(fld, f"expected a list of whole numbers >= 0, got {value!r}")
    if len(set(value)) != len(value):
        raise w.error(fld, "a seed repeats")
    return tuple(value)


def _source(w: _Where, fld: str, kind: str, spec: str) -> Source:
    if kind == "history":
        from maneuvers import histories

        if spec not in histories.HISTORIES and not Path(spec).exists():
            raise w.error(fld, f"history {spec!r}: no such file, and not a built-in history "
                               f"({', '.join(histories.HISTORIES)})")
    else:
        from flightsim.fly.scenario import BUILTIN

        if spec not in BUILTIN and not Path(spec).exists():
            raise w.error(fld, f"scenario {spec!r}: no such file, and not a built-in scenario ({', '.join(BUILTIN)})")
    return Source(kind, spec)


def parse_spec(data: dict[str, Any], origin: str) -> SweepSpec:
    """Check the tables of a spec file and resolve them (grid values checked against every configuration)."""
    from flightsim.fidelity.metrics import METRIC_NAMES

    w = _Where(origin)
    for k in data:
        if k not in TOP_KEYS:
            raise w.error(k, f"unknown key (known: {', '.join(TOP_KEYS)})")
    name = data.get("name", Path(origin).stem)
    if not isinstance(name, str) or not name.strip():
        raise w.error("name", f"expected a non-empty string, got {name!r}")
    configs = _strings(w, "configs", data.get("configs", ["final"]))
    seeds = _seeds(w, "seeds", data.get("seeds"))
    groups = []
    for kind, key in (("history", "histories"), ("scenario", "scenarios")):
        for i, s in enumerate(_strings(w, key, data.get(key, []))):
            src = _source(w, f"{key}[{i}]", kind, s)
            for seed in (seeds if kind == "scenario" else (None,)):
                groups.append(Group(Source(kind, s, seed), configs))
    extra = data.get("group", [])
    if not isinstance(extra, list) or not all(isinstance(g, dict) for g in extra):
        raise w.error("group", "expected an array of tables ([[group]])")
    for i, g in enumerate(extra):
        for k in g:
            if k not in GROUP_KEYS:
                raise w.error(f"group[{i}].{k}", f"unknown key (known: {', '.join(GROUP_KEYS)})")
        kinds = [k for k in ("history", "scenario") if k in g]
        if len(kinds) != 1 or not isinstance(g[kinds[0]], str):
            raise w.error(f"group[{i}]", "needs exactly one of history = \"...\" or scenario = \"...\"")
        src = _source(w, f"group[{i}].{kinds[0]}", kinds[0], g[kinds[0]])
        group_seeds = _seeds(w, f"group[{i}].seeds", g.get("seeds"))
        if group_seeds != (None,) and src.kind != "scenario":
            raise w.error(f"group[{i}].seeds", "a history is recorded once: seeds go with a scenario")
        for seed in (group_seeds if src.kind == "scenario" else (None,)):
            groups.append(Group(Source(src.kind, src.spec, seed),
                                _strings(w, f"group[{i}].configs", g.get("configs", ["final"]))))
    if not groups:
        raise w.error("histories", "no history or scenario to run (give histories, scenarios or [[group]])")
    settings = _strings(w, "set", data.get("set", [])) if data.get("set") else ()
    plant = data.get("plant")
    if plant is not None and plant not in PLANTS:
        raise w.error("plant", f"expected one of {', '.join(PLANTS)}, got {plant!r}")
    metrics = _strings(w, "metrics", data.get("metrics", list(METRIC_NAMES)))
    for m in metrics:
        if m not in METRIC_NAMES:
            raise w.error("metrics", f"unknown metric {m!r} (known: {', '.join(METRIC_NAMES)})")
    block = data.get("block_configs")
    if block is not None and (isinstance(block, bool) or not isinstance(block, int) or block < 1):
        raise w.error("block_configs", f"expected a whole number of at least 1, got {block!r}")
    axes = tuple(_grid_axes(w, data.get("grid", {}), ""))
    rated = data.get("ratings", False)
    if not isinstance(rated, bool):
        raise w.error("ratings", f"expected true or false, got {rated!r}")
    from flightsim.design.tune import NUMERIC_METRICS, parse_constraint

    numeric = [m for m in metrics if m in NUMERIC_METRICS]
    rank = data.get("rank", RANK_METRIC if RANK_METRIC in metrics or not numeric else numeric[0])
    if rank not in numeric:
        raise w.error("rank", f"expected a numeric metric of this sweep's metrics, got {rank!r}")
    if "constraints" in data:
        constraints = _strings(w, "constraints", data["constraints"]) if data["constraints"] else ()
    else:  # the default constraints on the metrics this sweep computes
        constraints = tuple(c for c in RANK_CONSTRAINTS if parse_constraint(c).metric in metrics)

    for c in constraints:
        try:
            parsed = parse_constraint(c)
        except FlightsimError as exc:
            raise w.error("constraints", str(exc).replace("--constraint ", "")) from None
        if parsed.metric not in metrics:
            raise w.error("constraints", f"{c!r}: metric {parsed.metric!r} is not among this sweep's metrics")
    spec = SweepSpec(name.strip(), tuple(groups), axes, settings, plant, metrics, block, thesis=rated, origin=origin,
                     rank=rank, constraints=constraints)
    if spec.n_cases > MAX_CASES:
        raise w.error("grid", f"{spec.n_cases} cases is more than {MAX_CASES:,}")
    check_configs(spec, w)
    return spec


def check_configs(spec: SweepSpec, w: _Where) -> None:
    """Every configuration, with the fixed settings and then each grid value alone, must be valid."""
    from cueing.errors import CueingError
    from cueing.presets import load_config
    from flightsim.inputs import check_scheduled_settings

    seen = set()
    for gi, g in enumerate(spec.groups):
        for c in g.configs:
            if c in seen:
                continue
            seen.add(c)
            try:
                cfg = load_config(c, spec.settings)
                check_scheduled_settings(cfg, list(spec.settings) + [f"{a.name}=0" for a in spec.axes])
            except (CueingError, FlightsimError) as exc:
                raise w.error("configs", f"{c}: {exc}") from None
            for a in spec.axes:
                for v in a.values:
                    try:
                        load_config(c, list(spec.settings) + [f"{a.name}={toml_value(v)}"])
                    except CueingError as exc:
                        raise w.error(f"grid.{a.name}", f"value {format_value(v)} with {c}: {exc}") from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a spec file."""
    from cueing.errors import ConfigError
    from cueing.typedconfig import read_toml

    try:
        data = read_toml(path, "spec")
    except ConfigError as exc:
        raise FlightsimError(f"{path}: {exc.message}") from None
    return parse_spec(data, str(path))


BUILTIN_SWEEPS = ("thesis", "validation")


def thesis_spec(name: str = "thesis") -> SweepSpec:
    """A built-in sweep of the 22 presets of Tables 5.1-5.6, each on its own flight condition:
    ``thesis`` on the shipped histories (one recorded flight each), ``validation`` on fc1 and fc2
    flown at each of ``VALIDATION_SEEDS`` (turbulence, pilot remnant and sensor noise)."""
    from cueing.presets import preset_names
    from flightsim.fidelity.metrics import METRIC_NAMES

    def presets(fc):
        return tuple(n for n in preset_names() if n.startswith(f"{fc}/"))

    if name == "validation":
        groups = tuple(Group(Source("scenario", fc, seed), presets(fc)) for fc in ("fc1", "fc2")
                       for seed in VALIDATION_SEEDS)
    else:
        groups = tuple(Group(Source("history", fc), presets(fc)) for fc in ("fc1", "fc2"))
    return SweepSpec(name, groups, metrics=tuple(METRIC_NAMES), thesis=True, origin=name)
