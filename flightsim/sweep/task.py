"""One unit of sweep work, run wherever a worker is (this process, a local process, a Dask worker).

A :class:`Task` is a block of cases on one history: each case a configuration
name and its ``name=value`` settings. :func:`run_task` builds every case's
configuration (a case whose settings are invalid fails alone), runs the valid
ones closed loop in the core's lockstep batch (``cueing.batch.run_closed_loop``,
one plant layout at a time), computes the metrics of the whole block at once
(``flightsim.fidelity.metrics.run_metrics`` on ``(frames, configs)`` arrays) and returns
one row per case; the block's outputs are dropped before the next block, so
memory is bounded by the block size. Any other exception fails the block's
cases with its message: a task never raises.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

BLOCK_BYTES = 192 << 20  # default budget of one block's recorded columns


@dataclass
class Case:
    index: int
    config: str  # preset name or TOML path
    grid: list[tuple[str, object]]  # the grid point: (dotted setting, value)


@dataclass
class Task:
    """Cases of one source; ``inputs`` the history's columns (t_s and the five aircraft inputs)."""

    id: int
    source: str
    inputs: dict
    dt_s: float
    cases: list[Case]
    settings: tuple[str, ...] = ()  # fixed name=value settings of every case, before its grid point
    plant: str | None = None
    metrics: tuple[str, ...] = ()
    plots: bool = False  # also return each case's time-history plot (the thesis report)
    serial_kernel: bool = False  # the kernel on the calling thread alone (a Dask worker's threads run tasks side by side)


@dataclass
class CaseResult:
    index: int
    values: dict  # metric name -> number or string; "algorithm"
    error: str = ""


@dataclass
class TaskResult:
    id: int
    results: list[CaseResult]
    seconds: float
    plots: dict = field(default_factory=dict)  # case index -> time-history plot (PNG data: URI)


def recorded_columns() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The core outputs and the plant outputs a block records: the series ``run_metrics`` reads
    (the clamp and stop columns are counted by the recording driver, not recorded)."""
    from cueing.layout import OUTPUT_NAMES
    from flightsim.fidelity.metrics import SERIES_READ
    from flightsim.replay import FEEDBACK_OUT

    return (tuple(c for c in SERIES_READ if c in OUTPUT_NAMES), tuple(c for c in SERIES_READ if c in FEEDBACK_OUT))


def block_size(n_frames: int, budget: int = BLOCK_BYTES) -> int:
    """Configurations per block so that one block's recorded columns stay within ``budget`` bytes:
    whole lane groups, as many per core (the kernel's threads share a block's groups evenly)."""
    from cueing.layout import LANES

    core, plant = recorded_columns()
    n = budget // max(n_frames * 8 * (len(core) + len(plant)), 1)
    step = LANES * (os.cpu_count() or 1)
    return int(max(step, n // step * step))


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def run_task(task: Task) -> TaskResult:
    """Run a task; never raises (a failure is recorded on its cases)."""
    t0 = time.perf_counter()
    try:
        results, plots = _run(task)
    except Exception as exc:  # recorded: the sweep goes on
        where = traceback.extract_tb(exc.__traceback__)[-1]
        msg = f"{_one_line(exc)} (at {where.filename.rsplit('/', 1)[-1]}:{where.lineno})"
        results, plots = [CaseResult(c.index, {}, msg) for c in task.cases], {}
    return TaskResult(task.id, results, time.perf_counter() - t0, plots)


def _freeze(v):
    return tuple(_freeze(x) for x in v) if isinstance(v, list) else v


def with_settings(obj, settings: list[tuple[list[str], object]]):
    """``obj`` (a configuration dataclass) with each dotted field ``parts`` of ``settings`` set
    to its value, validated: one ``dataclasses.replace`` per section touched (a grid point of
    two ``heave`` settings replaces ``heave`` once).

    The fast path of a grid point: ``dataclasses.replace`` runs each section's
    checks, while the value's type was checked when the spec was read
    (``spec.check_configs`` builds every value through ``load_config``).
    """
    import dataclasses

    changes, nested = {}, {}
    for parts, value in settings:
        head = parts[0]
        if len(parts) > 1:
            nested.setdefault(head, []).append((parts[1:], value))
            continue
        old = getattr(obj, head)
        if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        changes[head] = _freeze(value)
    for head, sub in nested.items():
        changes[head] = with_settings(getattr(obj, head), sub)
    return dataclasses.replace(obj, **changes)


def _configs(task: Task):
    from cueing.config import THESIS_ALGORITHM
    from cueing.errors import CueingError
    from cueing.presets import load_config
    from cueing.systems import algorithm_of
    from flightsim.replay import with_plant

    good, failed, bases = [], [], {}
    for c in task.cases:
        try:
            if c.config not in bases:
                bases[c.config] = with_plant(load_config(c.config, task.settings), task.plant, None)
            cfg = with_settings(bases[c.config], [(name.split("."), value) for name, value in c.grid])
            if cfg.algorithm != THESIS_ALGORITHM:
                algorithm_of(cfg)  # an algorithm no configuration may name fails its case alone
            good.append((c, cfg))
        except CueingError as exc:
            failed.append(CaseResult(c.index, {}, _one_line(exc)))
    return good, failed


def algorithm_label(cfg) -> str:
    """The ``algorithm`` column of a case: CW, AF1 or AF2 for the thesis core, else the system's name."""
    return cfg.heave.algorithm if cfg.algorithm == "thesis" else cfg.algorithm


def _run(task: Task):
    from cueing.batch import kernel_loop
    from cueing.config import THESIS_ALGORITHM
    from cueing.core import compile_params
    from cueing.host import HostGroup, host_loop
    from cueing.plant import build_plant
    from cueing.systems import HostAlgorithm, algorithm_of
    from flightsim.fidelity.metrics import Limits

    good, results = _configs(task)
    if not good:
        return results, {}
    u, dt_s = task.inputs, task.dt_s
    by_model: dict[tuple, list] = {}  # (algorithm, None for the thesis core; plant model) -> cases
    for c, cfg in good:
        alg = None if cfg.algorithm == THESIS_ALGORITHM else algorithm_of(cfg)
        by_model.setdefault((alg, cfg.plant.model), []).append((c, cfg))
    plots = {}
    for (alg, _), group in by_model.items():
        cfgs = [cfg for _, cfg in group]
        built = {}  # one discretisation per distinct plant configuration (each costs tens of ms)
        for cfg in cfgs:
            if cfg.plant not in built:
                built[cfg.plant] = build_plant(cfg.plant, dt_s)
        first = built[cfgs[0].plant]
        limits = Limits.from_configs(cfgs)
        parallel = False if task.serial_kernel else None
        if not isinstance(alg, HostAlgorithm):
            P = np.stack([(compile_params if alg is None else alg.compile_params)(cfg, dt_s) for cfg in cfgs])
            PP = first.params[None, :] if len(built) == 1 else np.stack([built[cfg.plant].params for cfg in cfgs])
            loop = {} if alg is None else {"loop": kernel_loop(alg)}
            values, tr = run_block(P, PP, first.initial_state(), u, dt_s, task.metrics, limits, task.plots, parallel,
                                   **loop)
        else:
            group_run = HostGroup(host_loop(alg), cfgs, dt_s, np.stack([built[cfg.plant].params for cfg in cfgs]),
                                  first.initial_state())
            values, tr = run_host_block(group_run, u, dt_s, task.metrics, limits, task.plots, parallel)
        cols = {m: values[m].tolist() for m in task.metrics}  # Python floats and str, each column at once
        for i, (c, cfg) in enumerate(group):
            row = {"algorithm": algorithm_label(cfg)}
            row.update({m: cols[m][i] for m in task.metrics})
            results.append(CaseResult(c.index, row))
        if task.plots:
            from flightsim.fidelity.report import time_history_pngs

            titles = [f"{c.config} ({algorithm_label(cfg)}, {task.source})" for c, cfg in group]
            plots.update(zip([c.index for c, _ in group], time_history_pngs(u["t_s"], tr, titles)))
    results.sort(key=lambda r: r.index)
    return results, plots


_recording = threading.local()  # each thread's recording buffer, reused block after block (see _record_buffer)


def _record_buffer(shape: tuple[int, ...]) -> np.ndarray:
    """An uninitialised float64 array of ``shape`` on this thread's recording buffer (threads of
    a Dask worker run tasks side by side): a fresh block-sized array (about 180 MB) is mapped
    afresh by the allocator every time and its first writes page-fault (measured 0.2 ms per
    configuration), so the largest one so far is kept."""
    size = int(np.prod(shape))
    buf = getattr(_recording, "buf", None)
    if buf is None or buf.size < size:
        buf = _recording.buf = np.empty(size)
    return buf[:size].reshape(shape)


def free_buffers() -> None:
    """Drop this thread's recording buffer (the sweep is over)."""
    _recording.buf = None


def run_block(P, PP, PS0, inputs: dict, dt_s: float, metrics, limits, want_traces: bool = False,
              parallel: bool | None = None, loop=None):
    """Closed-loop run of the rows of P over ``inputs``: each row's ``metrics`` (``limits``: the rows'
    ``flightsim.fidelity.metrics.Limits``), and with ``want_traces`` the series the time-history plots draw;
    ``parallel`` as ``cueing.batch.run_closed_loop_recording``'s (the metrics' too); ``loop``: a kernel
    algorithm's (``cueing.batch.kernel_loop``; default the thesis core's)."""
    from cueing.batch import THESIS_LOOP, record_offsets, run_closed_loop_recording

    loop = loop or THESIS_LOOP
    from cueing.layout import OUTPUT_NAMES
    from flightsim.fidelity.metrics import limit_bounds
    from flightsim.replay import FEEDBACK_OUT
    from maneuvers.frames import INPUT_COLUMNS

    n, T = P.shape[0], len(inputs["t_s"])
    u = np.empty((T, len(INPUT_COLUMNS) - 1))
    for c, name in enumerate(INPUT_COLUMNS[1:]):
        u[:, c] = inputs[name]
    core, plant = recorded_columns()
    out_at, fb_at = record_offsets(core, [FEEDBACK_OUT.index(c) for c in plant], loop)
    buf = _record_buffer(((len(core) + len(plant)), n, T))
    out, fb = buf[:len(core)], buf[len(core):]
    # the clamp and stop columns are counted, not recorded: the core's bounds first, then the plant's
    bounded, lo, hi = limit_bounds(limits, n)
    on_core = [q for q, c in enumerate(bounded) if c in OUTPUT_NAMES]
    on_plant = [q for q, c in enumerate(bounded) if c not in OUTPUT_NAMES]
    lim_out_at, lim_fb_at = record_offsets([bounded[q] for q in on_core],
                                           [FEEDBACK_OUT.index(bounded[q]) for q in on_plant], loop)
    frames_at_limit = np.empty(n)
    run_closed_loop_recording(P, PP, PS0, u, out_at, out, fb_at, fb, parallel,
                              bounds=(lim_out_at, lim_fb_at, lo[on_core + on_plant], hi[on_core + on_plant],
                                      frames_at_limit), loop=loop)
    # (frames, configs) views whose transposes are each configuration's contiguous series
    table = {name: np.asarray(inputs[name]) for name in INPUT_COLUMNS}
    table.update({name: out[j].T for j, name in enumerate(core)})
    table.update({name: fb[j].T for j, name in enumerate(plant)})
    return _block_metrics(table, n, dt_s, metrics, limits, frames_at_limit, want_traces, parallel)


def run_host_block(group, inputs: dict, dt_s: float, metrics, limits, want_traces: bool = False,
                   parallel: bool | None = None):
    """``run_block`` of a host algorithm's configurations (a fresh ``cueing.host.HostGroup``): the
    whole history through the group, its frames at a limit counted as ``LimitCounter`` counts them."""
    from cueing.layout import N_OUTPUTS, OUTPUT_NAMES
    from flightsim.fidelity.metrics import LimitCounter
    from flightsim.replay import FEEDBACK_OUT
    from maneuvers.frames import INPUT_COLUMNS

    n, T = group.n, len(inputs["t_s"])
    u = np.column_stack([np.asarray(inputs[name], dtype=np.float64) for name in INPUT_COLUMNS[1:]])
    out, fb = np.empty((n, T, N_OUTPUTS)), np.empty((n, T, len(FEEDBACK_OUT)))
    group.run(u, out, fb, u, 0)  # the whole history known: a preview sees it
    frames_at_limit = LimitCounter(limits, n, OUTPUT_NAMES, FEEDBACK_OUT)(out, fb).astype(np.float64)
    core, plant = recorded_columns()
    table = {name: np.asarray(inputs[name]) for name in INPUT_COLUMNS}
    table.update({name: np.ascontiguousarray(out[:, :, OUTPUT_NAMES.index(name)]).T for name in core})
    table.update({name: np.ascontiguousarray(fb[:, :, FEEDBACK_OUT.index(name)]).T for name in plant})
    return _block_metrics(table, n, dt_s, metrics, limits, frames_at_limit, want_traces, parallel)


def _block_metrics(table, n, dt_s, metrics, limits, frames_at_limit, want_traces, parallel):
    """The block's ``metrics`` from its (frames, configs) ``table``, and its traces (``run_block``)."""
    from cueing.constants import G_FPS2
    from flightsim.fidelity.metrics import run_metrics

    got = run_metrics(table, dt_s, limits, compiled=True, frames_at_limit=frames_at_limit, parallel=parallel)
    values = {m: np.broadcast_to(np.array(got[m]), (n,)) for m in metrics}  # copies: none may view the buffer
    traces = {}
    if want_traces:
        filt = table["accel_filt_g"].T
        traces = {"aircraft": (table["az_fps2"] + G_FPS2).astype(np.float32),
                  "sensed": (filt * (G_FPS2 * np.asarray(limits.sc1))[:, None]).astype(np.float32),
                  "commanded": table["azhf_fps2"].T.astype(np.float32),
                  "measured2": (2.0 * G_FPS2 * filt).astype(np.float32)}
    return values, traces
