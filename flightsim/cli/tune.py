"""``flightsim tune``: search a configuration's heave parameters for the best objective metric on a history.

Imports the standard library and typer only at start; scipy, numpy and the
core load inside the command.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

TUNE_EPILOG = """\b
Examples:
  flightsim tune --history fc1 --algorithm af1 --objective perceived_err_rms --constraint 'limit_time_frac<0.01' --out best.toml
  flightsim tune --history fc2 --algorithm cw --objective corr_az --param heave.sc2=0.05:0.5 --out cw.toml
  flightsim tune --history fc1 --algorithm mpc --objective cue_defect_score --popsize 5 --maxiter 5 --out mpc.toml
  flightsim replay fc1 --config best.toml
"""


def run_tune(history: str, algorithm: str, objective: str, constraints: list[str], base: str,
             params: list[str], popsize: int, maxiter: int, seed: int, out: Path | None, quiet: bool = False) -> None:
    """The ``tune`` command."""
    from flightsim.design import tune as T

    T.check_objective(objective)
    cons = [T.parse_constraint(c) for c in constraints]
    space = [T.parse_param(p) for p in params]
    if popsize < 1 or maxiter < 1:
        raise FlightsimError(f"--popsize and --maxiter must be at least 1, got {popsize} and {maxiter}")
    if out is not None:
        from flightsim.cli.common import check_output

        if out.suffix.lower() != ".toml":
            raise FlightsimError(f"--out {out}: the configuration is written as TOML; name it *.toml")
        check_output(out, "--out")
    from flightsim.inputs import open_named_history
    from maneuvers.io import CHUNK_FRAMES

    with open_named_history(history, CHUNK_FRAMES) as stream:
        table = stream.table()
    name = out.stem if out is not None else None
    res = T.tune(table, algorithm, objective, cons, base, space or None, popsize, maxiter, seed, name)
    if out is not None:
        from maneuvers.atomic import AtomicFile
        from flightsim import interrupts
        from flightsim.configio import to_toml

        f = AtomicFile(out)
        try:
            f.write(to_toml(res.config).encode())
            with interrupts.held():
                f.commit()
        finally:
            f.discard()
    _print_result(history, res, out)


def _print_result(history: str, res, out: Path | None) -> None:
    from rich.console import Console

    console = Console(highlight=False, soft_wrap=True)  # a path or setting stays on one line
    params = ", ".join(f"{k} = {v:.4g}" for k, v in res.params.items())
    console.print(f"tune on {history}: {res.evaluations} runs in {res.generations} generations")
    console.print(f"best: {params}")
    console.print(f"{res.objective} = {res.value:.6g}")
    for k, v in res.constraints.items():
        console.print(f"{k} = {v:.6g}")
    if res.note:
        console.print(res.note)
    if not res.feasible:
        console.print("warning: no candidate met every constraint; the best shown breaks one "
                      "(widen the bounds, relax the constraint, or raise --maxiter)")
    console.print(f"wrote {out}" if out is not None else "nothing written (no --out)")


def tune_cmd(
    history: Annotated[str, typer.Option("--history", "-H", metavar="HISTORY",
                                         help="History file (.csv/.mcap) or a built-in one: fc1, fc2.")] = "fc1",
    algorithm: Annotated[str, typer.Option("--algorithm", "-a", metavar="af1|af2|cw|mpc",
                                           help="Algorithm to tune: a thesis heave algorithm, or the "
                                                "model-predictive cueing (its weights; slower: one "
                                                "candidate at a time).")] = "af1",
    objective: Annotated[str, typer.Option("--objective", metavar="METRIC",
                                           help="Metric to optimise (errors minimised, correlations "
                                                "maximised, gains brought to 1).")] = "perceived_err_rms",
    constraint: Annotated[Optional[list[str]], typer.Option(
        "--constraint", metavar="METRIC<VALUE", help="Constraint on a metric (<, <=, >, >=); repeatable.")] = None,
    base: Annotated[str, typer.Option("--base", metavar="PRESET|FILE.toml",
                                      help="Configuration whose other settings are kept.")] = "final",
    param: Annotated[Optional[list[str]], typer.Option(
        "--param", metavar="NAME=LO:HI", show_default="kp, tau_il_s (AF; AF2 also tau_ol_s) or sc2, tau_il_s (CW)",
        help="Parameter to search and its bounds; repeatable.")] = None,
    popsize: Annotated[int, typer.Option(help="Population per parameter (scipy's popsize).")] = 10,
    maxiter: Annotated[int, typer.Option(help="Generations to run (all of them: no early stop).")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the search.")] = 0,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", metavar="FILE.toml",
                                                help="Write the best configuration here (--config takes it).")] = None,
) -> None:
    """Tune a configuration on a history: differential evolution over bounded parameters, each
    generation run as one lockstep batch, the best written as a TOML configuration."""
    run_tune(history, algorithm, objective, constraint or [], base, param or [], popsize, maxiter, seed, out)


def register(app: typer.Typer) -> None:
    """Add ``tune``."""
    app.command("tune", epilog=TUNE_EPILOG)(tune_cmd)
