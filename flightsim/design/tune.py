"""Automatic tuning of a cueing configuration on a history: the thesis's 120 trial flights as a search.

``tune`` minimises one objective metric (``flightsim.fidelity.metrics``) under
constraints on others, over bounded parameters of the heave channel, with
``scipy.optimize.differential_evolution``: a global, derivative-free search
(the metrics of a closed-loop run with clamps are not smooth in the
parameters), whose whole population each generation runs as one lockstep
batch of the core (``vectorized=True``: ``flightsim.replay.run_configs`` with
one row per candidate). Parameters are searched on log10 scales (gains and
time constants span decades). A candidate that breaks a constraint scores
``INFEASIBLE`` plus its violation, so any feasible candidate beats every
infeasible one (a penalty ordering in the manner of Deb's rules). Unless the caller
constrains ``limit_time_frac`` itself, ``DEFAULT_CONSTRAINTS`` apply (at a limit at most
1 % of frames), and the result's ``note`` says so.

The algorithm is fixed (``heave.algorithm``, or ``algorithm = "mpc"``: its
candidates run one at a time on the host, ``cueing.host``) and the gain
schedule switched off, as in the thesis's fixed-gain presets, so the tuned
gains are the ones in force on the history.
"""

from __future__ import annotations

import math
import operator
import re
from dataclasses import dataclass

import numpy as np

from cueing.config import CueingConfig
from flightsim.errors import FlightsimError
from flightsim.fidelity.metrics import METRIC_NAMES

SEARCH = {
    "AF1": (("heave.kp", 0.1, 10.0), ("heave.tau_il_s", 0.02, 6.0)),
    "AF2": (("heave.kp", 0.1, 10.0), ("heave.tau_il_s", 0.02, 6.0), ("heave.tau_ol_s", 0.5, 10.0)),
    "CW": (("heave.sc2", 0.02, 1.0), ("heave.tau_il_s", 0.02, 6.0)),
    "MPC": (("mpc.az_gain", 0.05, 2.0), ("mpc.neutral_weight", 1e-4, 1.0), ("mpc.effort_weight", 1e-5, 1e-1)),
}
"""Default parameters and bounds per algorithm: the thesis's KP x tau_IL (AF; Sc2 only scales KP
when KI = 0) and Sc2 x tau_IL (CW), tau_OL for AF2; the ranges of issue 8's example grid; for the
model-predictive cueing (``algorithm = "mpc"``) its wanted a_z gain and its pull to neutral and
effort weights (docs/mpc.md)."""
HOST = {"MPC": "mpc"}  # the --algorithm values that are systems of their own (``CueingConfig.algorithm``)

# How each metric is optimised: "min" as it is, "max" negated, "abs" its magnitude, "one" |ln x| (gains: 1 is ideal).
SENSE = {
    "corr_az": "max", "gain_az_scaled": "one", "lag_az_ms": "abs", "corr_cmd_meas": "max", "meas_over_cmd": "one",
    "gain_1rad": "one", "phase_1rad_deg": "abs", "perceived_err_rms": "min", "false_cue_frac": "min",
    "limit_time_frac": "min", "max_pitch_deg": "min", "end_pitch_deg": "abs", "jerk_rms": "min",
    "gain_cmd_meas": "one", "lag_cmd_meas_ms": "abs", "coherence_1rad": "max", "perceived_exceed_frac": "min",
    "az_cab_rms_mps2": "max", "fidelity_gain_scaled": "one", "rot_cue_exceed_frac": "min",
    "tilt_false_cue_frac": "min", "jerk_exceed_frac": "min", "phase_defect": "min", "cue_defect_score": "min",
}
NUMERIC_METRICS = tuple(n for n in METRIC_NAMES if n in SENSE)  # every metric but the categorical fidelity

DEFAULT_CONSTRAINTS = ("limit_time_frac<=0.01",)
"""Constraints every search has unless it constrains the same metric itself: a configuration at a clamp or
stop beyond 1 % of its frames is infeasible (``--constraint 'limit_time_frac<=1'`` lifts it)."""

INFEASIBLE = 1.0e6
_OPS = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt}


@dataclass(frozen=True)
class Constraint:
    """``metric op value``, e.g. limit_time_frac < 0.01."""

    metric: str
    op: str
    value: float

    def violation(self, x: np.ndarray) -> np.ndarray:
        """0 where satisfied, else how far from the bound (nan counts as infinitely far)."""
        ok = _OPS[self.op](x, self.value)
        return np.where(ok, 0.0, np.where(np.isfinite(x), np.abs(x - self.value), np.inf))

    def __str__(self) -> str:
        return f"{self.metric}{self.op}{self.value:g}"


def parse_constraint(text: str) -> Constraint:
    """``NAME<VALUE`` (or <=, >, >=); errors list the metric names."""
    m = re.fullmatch(r"\s*([A-Za-z_0-9]+)\s*(<=|>=|<|>)\s*([^\s]+)\s*", text)
    if not m:
        raise FlightsimError(f"--constraint {text!r}: write NAME<VALUE (or <=, >, >=), e.g. 'limit_time_frac<0.01'")
    name, op, value = m.groups()
    if name not in NUMERIC_METRICS:
        raise FlightsimError(f"--constraint {text!r}: unknown metric {name!r} (valid: {', '.join(NUMERIC_METRICS)})")
    try:
        v = float(value)
    except ValueError:
        raise FlightsimError(f"--constraint {text!r}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise FlightsimError(f"--constraint {text!r}: the bound must be finite")
    return Constraint(name, op, v)


def check_objective(name: str) -> str:
    if name not in NUMERIC_METRICS:
        raise FlightsimError(f"--objective {name!r}: unknown metric (valid: {', '.join(NUMERIC_METRICS)})")
    return name


def score(name: str, values: np.ndarray) -> np.ndarray:
    """The objective in minimisation form (``SENSE``); nan becomes +inf."""
    v = np.asarray(values, dtype=np.float64)
    sense = SENSE[name]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = {"min": v, "max": -v, "abs": np.abs(v), "one": np.abs(np.log(v))}[sense]
    return np.where(np.isfinite(s), s, np.inf)


def parse_param(text: str) -> tuple[str, float, float]:
    """``NAME=LO:HI`` (a heave parameter and its positive bounds)."""
    m = re.fullmatch(r"\s*([a-z_.0-9]+)\s*=\s*([^:]+):(.+)", text)
    if not m:
        raise FlightsimError(f"--param {text!r}: write NAME=LO:HI, e.g. heave.kp=0.1:10")
    name, lo, hi = m.groups()
    try:
        lo_v, hi_v = float(lo), float(hi)
    except ValueError:
        raise FlightsimError(f"--param {text!r}: bounds must be numbers") from None
    if not (0.0 < lo_v < hi_v and math.isfinite(hi_v)):
        raise FlightsimError(f"--param {text!r}: needs 0 < LO < HI (searched on a log scale)")
    return name, lo_v, hi_v


class Evaluator:
    """Candidates (rows of parameter values) -> their metrics, run as one lockstep batch on ``history``."""

    def __init__(self, history, base: dict, names: tuple[str, ...]):
        from cueing.plant import build_plant
        from cueing.typedconfig import from_mapping
        from maneuvers.frames import INPUT_COLUMNS

        self.base = base
        self.names = names
        self.dt_s = history.dt_s
        self.u = np.stack([history[c] for c in INPUT_COLUMNS[1:]], axis=1)
        self.az = np.asarray(history["az_fps2"])
        # one plant for every candidate: the searched parameters are the core's (tune() refuses plant.*)
        self.plant = build_plant(from_mapping(CueingConfig, base, source="tune").plant, self.dt_s)

    def config(self, values: np.ndarray) -> CueingConfig:
        """The configuration with parameter ``names`` set to ``values``."""
        from cueing.typedconfig import from_mapping, merge

        update: dict = {}
        for name, v in zip(self.names, values):
            *sections, field = name.split(".")
            d = update
            for s in sections:
                d = d.setdefault(s, {})
            d[field] = float(v)
        return from_mapping(CueingConfig, merge(self.base, update), source="tune")

    def metrics(self, rows: np.ndarray) -> dict:
        """run_metrics of every candidate row (one lockstep closed-loop batch)."""
        from cueing.layout import N_OUTPUTS, OUTPUT_NAMES
        from flightsim.fidelity.metrics import Limits, run_metrics
        from flightsim.replay import FEEDBACK_OUT, run_configs

        cfgs = [self.config(r) for r in rows]
        n, t = len(cfgs), self.u.shape[0]
        out = np.zeros((n, t, N_OUTPUTS))
        fb = np.zeros((n, t, len(FEEDBACK_OUT)))
        run_configs(cfgs, self.dt_s, self.u, self.plant.params[None, :], self.plant.initial_state(), out, fb)
        table = {"az_fps2": self.az}
        table.update({name: out[:, :, c].T for c, name in enumerate(OUTPUT_NAMES)})
        table.update({name: fb[:, :, c].T for c, name in enumerate(FEEDBACK_OUT)})
        return run_metrics(table, self.dt_s, Limits.from_configs(cfgs))


@dataclass
class TuneResult:
    config: CueingConfig
    params: dict
    objective: str
    value: float
    constraints: dict
    feasible: bool
    evaluations: int
    generations: int
    note: str = ""  # the default constraints added, said in the output


def tune(history, algorithm: str = "AF1", objective: str = "perceived_err_rms", constraints=(),
         base: str = "final", params=None, popsize: int = 10, maxiter: int = 20, seed: int = 0,
         name: str | None = None) -> TuneResult:
    """Search the parameters (``params``: (name, lo, hi) tuples; default ``SEARCH[algorithm]``)
    of ``base`` with the algorithm fixed, minimising ``objective`` subject to ``constraints``."""
    from scipy.optimize import differential_evolution

    from cueing.presets import config_mapping
    from cueing.typedconfig import merge

    algo = algorithm.upper()
    if algo not in SEARCH:
        raise FlightsimError(f"--algorithm {algorithm!r}: choose from {', '.join(a.lower() for a in SEARCH)}")
    check_objective(objective)
    cons = [c if isinstance(c, Constraint) else parse_constraint(c) for c in constraints]
    added = [d for d in map(parse_constraint, DEFAULT_CONSTRAINTS) if d.metric not in {c.metric for c in cons}]
    cons += added
    note = (f"default constraint {', '.join(map(str, added))}: a configuration at a clamp or stop beyond 1 % of "
            "its frames is infeasible (--constraint 'limit_time_frac<=X' replaces it)") if added else ""
    space = tuple(params) if params else SEARCH[algo]
    # merge builds new tables: the preset's own (cached) tables are never written to
    fixed = {"algorithm": HOST[algo]} if algo in HOST else {"heave": {"algorithm": algo}}
    mapping = merge(config_mapping(base), {
        **fixed, "schedule": {"enabled": False}, "name": name or f"tuned-{algo.lower()}",
        "description": (f"flightsim tune: {objective} minimised ({SENSE[objective]}) subject to "
                        f"{', '.join(map(str, cons)) or 'nothing'}, from {base}")})
    names = tuple(p[0] for p in space)
    for n in names:
        if n.startswith("plant.") or n.count(".") != 1:
            raise FlightsimError(f"--param {n}: give a core parameter SECTION.FIELD, e.g. heave.kp (not the plant's)")
    ev = Evaluator(history, mapping, names)
    ev.config(np.array([p[1] for p in space]))  # a parameter that is not a configuration field fails here, once
    bounds = [(math.log10(lo), math.log10(hi)) for _, lo, hi in space]
    count = [0]

    def energy(z: np.ndarray) -> np.ndarray:  # z: (n_params, S) log10 values
        rows = 10.0 ** np.atleast_2d(z.T)
        m = ev.metrics(rows)
        count[0] += rows.shape[0]
        e = score(objective, m[objective])
        viol = sum((c.violation(np.asarray(m[c.metric], dtype=np.float64)) for c in cons), np.zeros(rows.shape[0]))
        e = np.where(viol > 0.0, INFEASIBLE + np.minimum(viol, INFEASIBLE), e)
        return np.where(np.isfinite(e), e, 2.0 * INFEASIBLE)

    # tol = 0: run every generation. The default relative tolerance on the population's spread
    # stops at once on objectives that move by under 1 % across candidates (perceived_err_rms:
    # the aircraft's own cue dominates the error of a cab that gives a fiftieth of it).
    res = differential_evolution(energy, bounds, popsize=popsize, maxiter=maxiter, seed=seed, polish=False,
                                 vectorized=True, updating="deferred", init="sobol", tol=0.0, atol=0.0)
    best = 10.0 ** np.asarray(res.x)
    m = ev.metrics(best[None, :])
    cfg = ev.config(best)
    return TuneResult(cfg, dict(zip(names, best.tolist())), objective, float(m[objective][0]),
                      {c.metric: float(m[c.metric][0]) for c in cons},
                      all(c.violation(np.asarray(m[c.metric]))[0] == 0.0 for c in cons), count[0], int(res.nit), note)
