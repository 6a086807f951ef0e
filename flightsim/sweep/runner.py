"""Running a sweep: sources loaded, cases planned in blocks, tasks executed, rows written as they finish.

Where tasks run:

- default, and ``workers=1``: in this process, one task at a time, the
  kernel's own threads (numba prange over lane groups) using every core and
  the metrics on this thread. Measured on two cores (2,500 configurations of
  ``bench/sweep_speed.py --steps 50``, load average 3-4): 11.4-21.6 s,
  against 20.8-40.4 s in two spawned processes (each takes seconds to import
  numba and load the kernels) and 23.1 s on two threads of this process
  (tasks side by side, serial kernels releasing the GIL: each ran at a
  quarter of the speed);
- ``workers=N`` (N > 1): N spawned local processes, one numba thread each;
- ``scheduler="tcp://HOST:PORT"``: an existing Dask distributed cluster
  (``dask scheduler`` and ``dask worker tcp://HOST:PORT`` on machines where
  flightsim is installed); the tasks carry their history, so workers need no
  shared files.

Each finished task's rows are appended to results.csv at once; a task whose
run failed has its cases recorded with the error, and the sweep goes on. On
SIGINT/SIGTERM the pending tasks are cancelled, local workers terminated, and
the file holds every case finished so far (``--resume`` continues).
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

from flightsim.errors import FlightsimError
from flightsim.sweep.spec import SweepSpec, format_value
from flightsim.sweep.task import Case, Task, TaskResult, block_size, free_buffers, run_task


@dataclass
class Loaded:
    """A source ready to sweep: its inputs in memory."""

    label: str
    inputs: dict  # t_s and the five aircraft inputs
    dt_s: float
    condition: str
    note: str = ""  # where the inputs come from: the flight that recorded a shipped history, a scenario flown


@dataclass
class Outcome:
    n_cases: int
    n_run: int
    n_failed: int
    files: list[Path] = field(default_factory=list)
    plots: dict = field(default_factory=dict)  # thesis: case index -> time-history plot (data: URI)


def load_sources(spec: SweepSpec) -> dict[str, Loaded]:
    """Every history read and validated (errors name the file), every scenario flown once."""
    from maneuvers.frames import INPUT_COLUMNS

    out = {}
    for g in spec.groups:
        s = g.source
        if s.label in out:
            continue
        if s.kind == "history":
            from flightsim.inputs import open_named_history
            from maneuvers.io import CHUNK_FRAMES

            with open_named_history(s.spec, CHUNK_FRAMES) as stream:
                table = stream.table()
            about = (table.metadata or {}).get("history", {})
            condition = about.get("flight_condition", "")
            note = f"recorded by {about['recorded']}" if "recorded" in about else ""
        else:
            from maneuvers import histories

            seed = "its own seed" if s.seed is None else f"seed {s.seed}"
            # a shipped scenario's flight condition is its shipped history's (fc1: I)
            condition = histories.HISTORIES.get(s.spec, {}).get("flight_condition", s.spec)
            table, note = _fly(s.spec, s.seed), f"flown once by the scripted pilot ({seed})"
        out[s.label] = Loaded(s.label, {c: table[c] for c in INPUT_COLUMNS}, table.dt_s, condition, note)
    return out


def _fly(name: str, seed: int | None = None):
    """The pilot-station inputs of scenario ``name`` flown once, at ``seed`` (turbulence, pilot remnant,
    sensor noise) or its own (the scripted pilot does not feel the motion)."""
    from flightsim.interrupts import Stopped
    from flightsim.fly.histories import fly_history

    return fly_history(name, interrupts=(KeyboardInterrupt, Stopped), overrides=None if seed is None else {"seed": seed})


def columns(spec: SweepSpec) -> tuple[list[str], list[str]]:
    """results.csv's columns and the ones that identify a case."""
    config = "preset" if spec.thesis else "config"
    keys = ["source", config] + [a.name for a in spec.axes]
    cols = ["case", "source", "condition", config, "algorithm"] + [a.name for a in spec.axes] + list(spec.metrics)
    if spec.thesis:
        from flightsim.fidelity.report import RATING_COLUMNS

        cols += list(RATING_COLUMNS)
    return cols + ["status", "error"], keys


def plan(spec: SweepSpec, sources: dict[str, Loaded], done: set, block: int | None = None,
         plots: bool = False) -> tuple[list[Task], dict[int, dict]]:
    """Tasks for the cases not in ``done``, and every case's identifying fields (by case number)."""
    config_col = "preset" if spec.thesis else "config"
    tasks, cases = [], {}
    index = 0
    plotted = {}  # condition -> the source whose cases are plotted (the first of that condition)
    labels = [[a.label(i) for i in range(len(a.values))] for a in spec.axes]  # each value formatted once
    names = [a.name for a in spec.axes]
    for g in spec.groups:
        src = sources[g.source.label]
        size = block or spec.block_configs or block_size(len(src.inputs["t_s"]))
        todo = []
        for cfg in g.configs:
            for point in spec.points():
                point_labels = tuple(lab[i] for lab, i in zip(labels, point))
                fields = {"case": str(index), "source": src.label, "condition": src.condition, config_col: cfg}
                fields.update(zip(names, point_labels))
                cases[index] = fields
                if (src.label, cfg) + point_labels not in done:
                    todo.append(Case(index, cfg, [(a.name, a.values[i]) for a, i in zip(spec.axes, point)]))
                index += 1
        draw = plots and plotted.setdefault(src.condition, src.label) == src.label
        for k in range(0, len(todo), size):
            tasks.append(Task(len(tasks), src.label, src.inputs, src.dt_s, todo[k:k + size], spec.settings,
                              spec.plant, spec.metrics, draw))
    return tasks, cases


def row(spec: SweepSpec, cols: list[str], fields: dict, values: dict, error: str) -> list[str]:
    r = dict(fields)
    r.update({k: format_value(v) for k, v in values.items()})  # Python values: run_task's tolist()
    if spec.thesis:
        from flightsim.fidelity.report import ratings

        r.update({k: format_value(v) for k, v in ratings(fields["preset"]).items()})
    r["status"], r["error"] = ("failed", error) if error else ("ok", "")
    return [r.get(c, "") for c in cols]


def run_sweep(spec: SweepSpec, out: Path, resume: bool = False, scheduler: str | None = None,
              workers: int | None = None, progress: bool = False, block: int | None = None,
              report: bool = True) -> Outcome:
    """Run ``spec`` into folder ``out`` (results.csv, report.html); see the module text."""
    from flightsim.interrupts import Stopped, stop_received
    from flightsim.sweep.results import ResultsFile

    if out.exists() and not out.is_dir():
        raise FlightsimError(f"output folder {out}: exists and is not a folder")
    sources = load_sources(spec)
    out.mkdir(parents=True, exist_ok=True)
    cols, keys = columns(spec)
    results = ResultsFile(out, cols, keys, resume)
    tasks, cases = plan(spec, sources, results.done, block, plots=spec.thesis)
    n_todo = sum(len(t.cases) for t in tasks)
    outcome = Outcome(len(cases), n_todo, 0)
    with _progress(progress, n_todo, f"sweep {spec.name}") as advance, _executor(tasks, scheduler, workers) as done:
        for res in done:
            if (signum := stop_received()) is not None:  # a result finished after the signal may carry it as its error
                raise Stopped(signum)
            rows = [row(spec, cols, cases[r.index], r.values, r.error) for r in res.results]
            results.append(rows)
            outcome.n_failed += sum(1 for r in res.results if r.error)
            outcome.plots.update(res.plots)
            advance(len(res.results))
    free_buffers()
    outcome.files = results.finish("case")
    if spec.thesis:
        from flightsim.sweep.validation import write_validation

        outcome.files.append(write_validation(out, spec.metrics))
    if report and spec.thesis:
        _redo_plots(spec, sources, outcome.plots)
    if report:
        from flightsim.fidelity.report import write_report

        outcome.files.append(write_report(spec, out, outcome.plots, sources))
    return outcome


def _redo_plots(spec: SweepSpec, sources: dict[str, Loaded], plots: dict) -> None:
    """The time-history plots of cases finished by an earlier (resumed) run, drawn here."""
    tasks, _ = plan(spec, sources, set(), plots=True)
    for t in tasks:
        t.cases = [c for c in t.cases if c.index not in plots]
        if t.cases:
            plots.update(run_task(t).plots)


@contextlib.contextmanager
def _progress(enabled: bool, total: int, label: str):
    if not enabled or not sys.stderr.isatty():
        yield lambda n: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True), transient=True) as prog:
        task = prog.add_task(label, total=total)
        yield lambda n: prog.advance(task, n)


def _executor(tasks: list[Task], scheduler: str | None, workers: int | None):
    if scheduler is not None:
        for t in tasks:
            t.serial_kernel = True  # a Dask worker's threads run tasks side by side
        return _dask(tasks, scheduler)
    n = min(workers or 1, len(tasks))
    if n <= 1:
        return contextlib.nullcontext(run_task(t) for t in tasks)
    return _processes(tasks, n)


def _worker_init() -> None:
    """A local worker: one numba thread (the workers share the cores), Ctrl-C left to the parent."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ["NUMBA_NUM_THREADS"] = "1"
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _failed(task: Task, exc: BaseException) -> TaskResult:
    from flightsim.sweep.task import CaseResult, _one_line

    return TaskResult(task.id, [CaseResult(c.index, {}, f"worker failed: {_one_line(exc)}") for c in task.cases], 0.0)


@contextlib.contextmanager
def _processes(tasks: list[Task], n: int):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init)
    futures = {pool.submit(run_task, t): t for t in tasks}

    def results():
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:  # a worker died (BrokenProcessPool) or the task did not pickle
                yield _failed(futures[fut], exc)

    try:
        yield results()
    except BaseException:
        # Python 3.11 has no public way to stop running workers (3.14: terminate_workers); shutdown drops the list
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.terminate()
        raise
    else:
        pool.shutdown()


@contextlib.contextmanager
def _dask(tasks: list[Task], address: str):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise FlightsimError("--scheduler needs Dask: pip install 'flightsim[sweep]'") from None
    try:
        client = Client(address, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise FlightsimError(f"--scheduler {address}: cannot connect ({exc})") from None
    futures = {}
    try:
        futures = {client.submit(run_task, t, pure=False): t for t in tasks}

        def results():
            for fut in as_completed(list(futures), loop=client.loop):
                try:
                    yield fut.result()
                except Exception as exc:  # the worker running it died, or (de)serialising failed
                    yield _failed(futures[fut], exc)

        yield results()
    finally:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))
        client.close()
