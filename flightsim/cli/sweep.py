"""``flightsim sweep SPEC.toml`` and ``flightsim sweep thesis``.

Imports at the top are the standard library and typer only; the sweep, numpy,
numba, scipy, matplotlib and Dask load inside the command.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

EXIT_FAILED_CASES = 1

SWEEP_EPILOG = """\b
Examples:
  flightsim sweep thesis --out thesis/            # the 22 thesis presets, results.csv, validation.csv, report.html
  flightsim sweep validation --out val/           # the same on fc1 and fc2 flown at seeds 1, 2, 3
  flightsim sweep grid.toml --out runs/grid       # a spec: histories x configurations x grid (docs/sweeps.md)
  flightsim sweep grid.toml --out runs/grid --resume
  flightsim sweep grid.toml --scheduler tcp://10.0.0.5:8786   # on a Dask cluster
Exit code: 0 when every case ran, 1 when some failed (their rows say why), 2 on a bad spec.
"""


def sweep_cmd(
    spec: Annotated[str, typer.Argument(metavar="SPEC.toml|thesis|validation",
                                        help="A sweep spec file, or a built-in sweep: 'thesis' (the 22 presets on "
                                             "the shipped histories), 'validation' (on fc1 and fc2 flown at seeds "
                                             "1, 2, 3).")],
    out: Annotated[Optional[Path], typer.Option(
        "--out", "-o", metavar="DIR", show_default="sweep-NAME",
        help="Folder for results.csv (results.parquet with pyarrow) and report.html.")] = None,
    resume: Annotated[bool, typer.Option(help="Keep the finished cases of DIR/results.csv and run the rest.")] = False,
    scheduler: Annotated[Optional[str], typer.Option(
        metavar="tcp://HOST:PORT", help="Run the cases on this Dask distributed scheduler.")] = None,
    workers: Annotated[Optional[int], typer.Option(
        metavar="N", show_default="1: in this process, the kernel threading over the cores",
        help="Local worker processes.")] = None,
    no_report: Annotated[bool, typer.Option("--no-report", help="Write results only, no report.html.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Run configurations x parameter grids over histories or scenarios; write the metrics and a report."""
    if workers is not None and workers < 1:
        raise FlightsimError(f"--workers: must be at least 1, got {workers}")
    if scheduler is not None and "://" not in scheduler:
        raise FlightsimError(f"--scheduler {scheduler!r}: give the scheduler's address, e.g. tcp://HOST:8786")
    from flightsim.sweep.spec import BUILTIN_SWEEPS, load_spec, thesis_spec

    if spec in BUILTIN_SWEEPS and not Path(spec).exists():
        sw = thesis_spec(spec)
    else:
        if not spec.endswith(".toml") and not Path(spec).exists():
            raise FlightsimError(f"sweep {spec!r}: not a spec file (.toml) and not a built-in sweep "
                                 f"({', '.join(BUILTIN_SWEEPS)})")
        sw = load_spec(spec)
    out = out if out is not None else Path(f"sweep-{sw.name}")
    from flightsim.cli.common import check_output

    check_output(out, "--out", folder=True, parents=True)
    from flightsim.sweep.runner import run_sweep

    res = run_sweep(sw, out, resume=resume, scheduler=scheduler, workers=workers, progress=not quiet,
                    report=not no_report)
    skipped = res.n_cases - res.n_run
    typer.echo(f"sweep {sw.name}: {res.n_cases} cases, {res.n_run} run"
               + (f", {skipped} already done" if skipped else "") + f", {res.n_failed} failed")
    for p in res.files:
        typer.echo(f"wrote {p}")
    if res.n_failed:
        print(f"flightsim: {res.n_failed} case(s) failed; their rows in {out / 'results.csv'} give the error",
              file=sys.stderr)
        raise typer.Exit(EXIT_FAILED_CASES)


def register(app: typer.Typer) -> None:
    """Add ``sweep``."""
    app.command("sweep", epilog=SWEEP_EPILOG)(sweep_cmd)
