"""MANGEN replay: a recorded or generated history through any configurations.

``replay`` runs N configurations in lockstep over one history, closed loop with
each configuration's motion-base plant, or open loop on the history's measured
feedback columns (``plant="none"``, replay of data logged on hardware). Each
result is a frame table with one row per input frame: the inputs, the commands,
the named internals, with a plant its feedback and truth, and any other column
the history carries.

:class:`Replay` does the same chunk by chunk (``cueing.batch``'s chunked
drivers carry every state across chunks), so a history of any length runs in
constant memory and gives the whole run's results bit for bit. A run of at
most ``cueing.layout.LANES`` configurations uses the drivers compiled at
install (``cueing.aot``) and loads no numba.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import partial

import numpy as np

from cueing.aot import closed_loop_state, run_closed_loop_chunk, run_open_loop_chunk
from cueing.config import CueingConfig
from cueing.config import THESIS_ALGORITHM
from cueing.host import HostGroup, host_loop
from cueing.constants import G_FPS2
from cueing.layout import (M_FRAMES_FAULT, M_MAX_ABS_THETA_CMD_DEG, M_N, M_SUM_THETA_CMD_SQ, M_SUM_X, M_SUM_XX,
                           M_SUM_XY, M_SUM_Y, M_SUM_YY, METRIC_NAMES, N_INPUTS, N_METRICS, N_OUTPUTS, N_STATE,
                           O_AZHF_FPS2, O_FAULT, O_INPUT_HELD, O_THETA_CMD_DEG, OUTPUT_NAMES, U_ACCEL_MEAS_V,
                           U_PHI_MEAS_DEG, U_PSI_MEAS_DEG, U_THETA_MEAS_DEG)
from cueing.params import compile_params
from cueing.systems import HostAlgorithm, algorithm_of
from cueing.plant import build_plant
from cueing.plant.config import PLANT_MODELS
from cueing.plant.layout import PLANT_OUTPUTS
from flightsim.configio import to_toml
from flightsim.errors import FlightsimError
from flightsim.fidelity.metrics import LimitCounter, Limits
from maneuvers.frames import FEEDBACK_COLUMNS, INPUT_COLUMNS, TRUTH_COLUMNS, FrameTable
from maneuvers.io import HistoryStream

PLANT_CHOICES = PLANT_MODELS + ("none",)
FEEDBACK_OUT = PLANT_OUTPUTS.names  # the plant's outputs, in its order (named as the history's columns)
N_AIRCRAFT = len(INPUT_COLUMNS) - 1  # ax, ay, az, p, qbar


@dataclass(frozen=True)
class RunSummary:
    """Objective figures of one configuration's run (from the in-kernel sums)."""

    name: str
    rms_theta_cmd_deg: float
    max_abs_theta_cmd_deg: float
    frames_pitch_clamped: int
    frames_fault: int
    corr_az: float  # aircraft a_z + g against cab a_z + g (flightsim.fidelity.metrics' corr_az)
    gain_az_scaled: float  # Sc1 x least-squares cab/aircraft incremental a_z ratio (metrics' gain_az_scaled)
    frames_held: int = 0  # frames whose input was non-finite or implausible and held
    frames_at_limit: int = 0  # frames with any axis at a command clamp or the cab at a travel stop

    @classmethod
    def from_sums(cls, name: str, m: np.ndarray, sc1: float, frames_held: int = 0,
                  frames_at_limit: int = 0) -> "RunSummary":
        d = dict(zip(METRIC_NAMES, m))
        n = max(d["n"], 1.0)
        with np.errstate(over="ignore", invalid="ignore"):  # sums over an absurd (held) input overflow: nan
            mx, my = d["sum_x"] / n, d["sum_y"] / n
            sxx = d["sum_xx"] / n - mx * mx
            syy = d["sum_yy"] / n - my * my
            sxy = d["sum_xy"] / n - mx * my
            corr = sxy / np.sqrt(sxx * syy) if sxx > 0 and syy > 0 else float("nan")
            gain = sc1 * sxy / sxx if sxx > 0 else float("nan")
        return cls(name, float(np.sqrt(d["sum_theta_cmd_sq"] / n)), float(d["max_abs_theta_cmd_deg"]),
                   int(d["frames_pitch_clamped"]), int(d["frames_fault"]), float(corr), float(gain), int(frames_held),
                   int(frames_at_limit))


def _inputs_matrix(history: FrameTable, with_feedback: bool) -> np.ndarray:
    u = np.zeros((history.n_frames, N_INPUTS if with_feedback else N_AIRCRAFT))
    for c, name in enumerate(INPUT_COLUMNS[1:]):
        u[:, c] = history[name]
    if with_feedback:
        for c, name in zip((U_THETA_MEAS_DEG, U_PHI_MEAS_DEG, U_PSI_MEAS_DEG, U_ACCEL_MEAS_V), FEEDBACK_COLUMNS):
            u[:, c] = history[name]
    return u


def with_plant(cfg: CueingConfig, model: str | None, seed: int | None) -> CueingConfig:
    """``cfg`` with another plant ``model`` (None or "none": its own) and sensor-noise ``seed`` (None: its own)."""
    plant = cfg.plant
    if model is not None and model != "none":
        plant = dataclasses.replace(plant, model=model)
    if seed is not None:
        plant = dataclasses.replace(plant, sensor=dataclasses.replace(plant.sensor, seed=seed))
    return dataclasses.replace(cfg, plant=plant)


class Replay:
    """Configurations run in lockstep over a history handed in chunk by chunk.

    ``names`` are the history's columns. :meth:`run` takes the next chunk (a
    :class:`FrameTable` with those columns, frames in order) and returns one
    ``{column: array}`` per configuration, its columns ``columns`` (views,
    valid until the next call); :meth:`summaries` gives the figures so far.
    ``plant``: None keeps each configuration's own model, a model name
    replaces it, "none" runs open loop on the history's feedback columns.
    ``source`` names the history in errors. Configurations of a host algorithm
    (``algorithm = "mpc"``: ``cueing.host``) run closed loop beside the core's
    lockstep batch; a preview (``mpc.preview_s``) sees ``future`` ahead, which
    :func:`replay` sets to the whole history (else the current chunk).
    """

    def __init__(self, configs: list[CueingConfig], dt_s: float, names, plant: str | None = None,
                 seed: int | None = None, source: str = "the history", history_metadata=None):
        if plant is not None and plant not in PLANT_CHOICES:
            raise FlightsimError(f"unknown plant model {plant!r} (choose from {', '.join(PLANT_CHOICES)})")
        if not configs:
            raise FlightsimError("no configuration to run")
        names = tuple(names)
        self.open_loop = plant == "none"
        if self.open_loop:
            missing = [c for c in FEEDBACK_COLUMNS if c not in names]
            if missing:
                raise FlightsimError(f"{source}: an open-loop replay (plant 'none') runs on logged feedback, but the "
                                     f"history has no {', '.join(missing)} column{'s' if len(missing) > 1 else ''}")
        self.plant = plant
        self.configs = [with_plant(c, plant, seed) for c in configs]
        # None: the thesis core (its drivers compiled at install: reached without loading the JIT)
        algorithms = [None if c.algorithm == THESIS_ALGORITHM else algorithm_of(c) for c in self.configs]
        n = len(self.configs)
        self.k0 = 0
        self.metrics = np.zeros((n, N_METRICS))
        self.held = np.zeros(n, dtype=np.int64)
        self.at_limit = np.zeros(n, dtype=np.int64)
        # open loop: the logged feedback's angles tell the travel stops, the logged truth (if any) the cab
        self._at_limit = LimitCounter(Limits.from_configs(self.configs), n, OUTPUT_NAMES,
                                      FEEDBACK_COLUMNS if self.open_loop else FEEDBACK_OUT)
        self.logged_cab = self.open_loop and TRUTH_COLUMNS[0] in names
        self.cab_source = ("cab a_z" if not self.open_loop else
                           "logged cab a_z (the logged run's, not this configuration's)" if self.logged_cab
                           else "commanded a_zHF (open loop: no cab)")
        self.groups = []  # (rows, P, PP, S, PS, Y, chunk driver) per kernel algorithm and plant layout
        self.host_groups = []  # (rows, cueing.host.HostGroup) per host algorithm (cueing.systems.HostAlgorithm)
        if self.open_loop:
            other = next((c for c, a in zip(self.configs, algorithms) if a is not None), None)
            if other is not None:
                raise FlightsimError(f"configuration {other.name!r}: an open-loop replay (plant 'none') runs the "
                                     f"thesis core only, not algorithm {other.algorithm!r}: choose a plant model")
            self.P = np.stack([compile_params(c, dt_s) for c in self.configs])
            self.S = np.zeros((n, N_STATE))
        else:
            by_model: dict[tuple, list[int]] = {}
            by_host: dict[str, list[int]] = {}
            for i, (c, a) in enumerate(zip(self.configs, algorithms)):
                if isinstance(a, HostAlgorithm):
                    by_host.setdefault(a.name, []).append(i)
                else:
                    by_model.setdefault((a and a.name, c.plant.model), []).append(i)
            for idx in by_model.values():
                alg = algorithms[idx[0]]
                plants = [build_plant(self.configs[i].plant, dt_s) for i in idx]
                PP = np.stack([p.params for p in plants])
                if alg is None:
                    P = np.stack([compile_params(self.configs[i], dt_s) for i in idx])
                    S, PS, Y = closed_loop_state(len(idx), plants[0].initial_state())
                    drive = run_closed_loop_chunk
                else:  # another kernel algorithm: its own loop's drivers
                    from cueing.batch import kernel_loop, run_closed_loop_chunk as chunk_of

                    P = np.stack([alg.compile_params(self.configs[i], dt_s) for i in idx])
                    S, PS, Y = closed_loop_state(len(idx), plants[0].initial_state(), alg.state.size)
                    drive = partial(chunk_of, loop=kernel_loop(alg))
                self.groups.append((np.array(idx), P, PP, S, PS, Y, drive))
            for idx in by_host.values():
                plants = [build_plant(self.configs[i].plant, dt_s) for i in idx]
                group = HostGroup(host_loop(algorithms[idx[0]]), [self.configs[i] for i in idx], dt_s,
                                  np.stack([p.params for p in plants]), plants[0].initial_state())
                self.host_groups.append((np.array(idx), group))
        self.future = None  # aircraft inputs known ahead (from frame future_k0) for a host algorithm's preview
        self.future_k0 = 0
        fb_cols = FEEDBACK_COLUMNS if self.open_loop else FEEDBACK_OUT
        produced = INPUT_COLUMNS + OUTPUT_NAMES + fb_cols
        extras = tuple(c for c in names if c not in produced)
        # columns of the history this run recomputes (logged feedback is an input in open loop)
        self.replaced = tuple(c for c in names if c in OUTPUT_NAMES or (not self.open_loop and c in FEEDBACK_OUT))
        self.columns = produced + extras
        self._extras = extras
        self.metadata = []
        for cfg in self.configs:
            meta = {"config": {"name": cfg.name, "toml": to_toml(cfg)},
                    "run": {"plant": plant or cfg.plant.model, "dt_s": repr(dt_s)}}
            if history_metadata and "history" in history_metadata:
                meta["history"] = dict(history_metadata["history"])
            self.metadata.append(meta)
        self._open_sums = np.zeros((n, N_METRICS))

    def run(self, chunk: FrameTable) -> list[dict[str, np.ndarray]]:
        n, t = len(self.configs), chunk.n_frames
        out = np.zeros((n, t, N_OUTPUTS))
        if self.open_loop:
            run_open_loop_chunk(self.P, self.S, _inputs_matrix(chunk, True), out, self.k0)
            fb = None
            self._open_sums_add(chunk, out)
            logged_fb = np.stack([chunk[c] for c in FEEDBACK_COLUMNS], axis=-1)
        else:
            fb = np.zeros((n, t, len(FEEDBACK_OUT)))
            u = _inputs_matrix(chunk, False)
            for idx, P, PP, S, PS, Y, drive in self.groups:
                o = np.zeros((len(idx), t, N_OUTPUTS))
                f = np.zeros((len(idx), t, len(FEEDBACK_OUT)))
                m = self.metrics[idx]
                drive(P, PP, S, PS, Y, u, o, f, m, self.k0)
                out[idx], fb[idx], self.metrics[idx] = o, f, m
            for idx, group in self.host_groups:
                o = np.zeros((len(idx), t, N_OUTPUTS))
                f = np.zeros((len(idx), t, len(FEEDBACK_OUT)))
                future, f_k0 = (u, self.k0) if self.future is None else (self.future, self.future_k0)
                group.run(u, o, f, future, f_k0)
                out[idx], fb[idx], self.metrics[idx] = o, f, group.metrics
        self.k0 += t
        self.held += out[:, :, O_INPUT_HELD].sum(axis=1).astype(np.int64)
        self.at_limit += self._at_limit(out, fb if fb is not None else np.broadcast_to(logged_fb, (n,) + logged_fb.shape))
        results = []
        for i in range(n):
            cols = {name: chunk[name] for name in INPUT_COLUMNS}
            cols.update({name: out[i, :, c] for c, name in enumerate(OUTPUT_NAMES)})
            if fb is not None:
                cols.update({name: fb[i, :, c] for c, name in enumerate(FEEDBACK_OUT)})
            else:
                cols.update({name: chunk[name] for name in FEEDBACK_COLUMNS})
            cols.update({name: chunk[name] for name in self._extras})
            results.append(cols)
        return results

    def _open_sums_add(self, chunk: FrameTable, out: np.ndarray) -> None:
        """Open loop: the logged cab a_z (``cab_source``), else the commanded a_zHF, against the aircraft's
        (chunk sums added up)."""
        x = chunk["az_fps2"] + G_FPS2
        for i in range(len(self.configs)):
            th = out[i, :, O_THETA_CMD_DEG]
            y = chunk[TRUTH_COLUMNS[0]] + G_FPS2 if self.logged_cab else out[i, :, O_AZHF_FPS2]
            m = self._open_sums[i]
            m[[M_N, M_SUM_X, M_SUM_Y, M_SUM_XX, M_SUM_YY, M_SUM_XY]] += (
                len(x), x.sum(), y.sum(), (x * x).sum(), (y * y).sum(), (x * y).sum())
            m[M_MAX_ABS_THETA_CMD_DEG] = max(m[M_MAX_ABS_THETA_CMD_DEG], np.abs(th).max())
            m[M_SUM_THETA_CMD_SQ] += (th * th).sum()
            m[M_FRAMES_FAULT] += out[i, :, O_FAULT].sum()

    def summaries(self) -> list[RunSummary]:
        sums = self._open_sums if self.open_loop else self.metrics
        return [RunSummary.from_sums(c.name, sums[i], c.heave.sc1, self.held[i], self.at_limit[i])
                for i, c in enumerate(self.configs)]


def replay(history: FrameTable, configs: list[CueingConfig], plant: str | None = None,
           seed: int | None = None, source: str = "the history",
           chunk_frames: int | None = None) -> tuple[list[FrameTable], list[RunSummary]]:
    """Run every configuration over ``history``; returns their frame tables and summaries.

    ``plant`` and ``source`` as for :class:`Replay`; ``chunk_frames`` (default:
    the whole history at once) runs it in chunks, with the same results.
    """
    stream = HistoryStream.from_table(history, chunk_frames or history.n_frames)
    run = Replay(configs, stream.dt_s, history.names, plant, seed, source, history.metadata)
    run.future = _inputs_matrix(history, False)  # the whole history: a preview sees past chunk ends
    parts = [run.run(chunk) for chunk in stream.chunks()]
    tables = []
    for i, meta in enumerate(run.metadata):
        cols = {name: np.concatenate([p[i][name] for p in parts]) for name in run.columns}
        tables.append(FrameTable(cols, meta))
    return tables, run.summaries()


def run_configs(configs: list[CueingConfig], dt_s: float, u: np.ndarray, PP: np.ndarray, PS0: np.ndarray,
                out: np.ndarray, fb: np.ndarray) -> None:
    """Configurations of one algorithm closed loop over aircraft inputs ``u`` (T, 5) from rest, their
    plants' rows ``PP`` (one, or one per configuration) starting at ``PS0``: ``out`` (n, T, outputs) and
    ``fb`` (n, T, plant outputs) written. The thesis core and other kernel algorithms run as one
    lockstep batch, a host algorithm's configurations in a ``cueing.host.HostGroup`` (``u`` known
    ahead: a preview sees it)."""
    n = len(configs)
    alg = None if configs[0].algorithm == THESIS_ALGORITHM else algorithm_of(configs[0])
    if any(c.algorithm != configs[0].algorithm for c in configs):
        raise FlightsimError("run_configs: the configurations must share one algorithm")
    if isinstance(alg, HostAlgorithm):
        HostGroup(host_loop(alg), configs, dt_s, np.broadcast_to(PP, (n, PP.shape[-1])).copy(), PS0).run(
            u, out, fb, u, 0)
        return
    from cueing.batch import THESIS_LOOP, kernel_loop, run_closed_loop

    make_row = compile_params if alg is None else alg.compile_params
    run_closed_loop(np.stack([make_row(c, dt_s) for c in configs]), PP, PS0, u, out, fb, np.zeros((n, N_METRICS)),
                    THESIS_LOOP if alg is None else kernel_loop(alg))
