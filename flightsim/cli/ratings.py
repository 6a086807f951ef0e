"""``flightsim ratings DIR``: the ratings of every flight recording under DIR, as one table."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

CSV_NAME = "ratings.csv"


def ratings_cmd(
    folder: Annotated[Path, typer.Argument(help="A folder of recordings (searched recursively).")],
    out: Annotated[Optional[Path], typer.Option(
        "--out", "-o", help="The table (CSV). [default: DIR/ratings.csv]")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print no table.")] = False,
) -> None:
    """Gather the pilot's ratings of the recordings under DIR into a table with the columns the
    fidelity validation reads for the thesis's ratings (preset, condition, pilot_overall, ...)."""
    import csv
    import io

    from flightsim.cli.common import check_output
    from flightsim.ratings.store import COLUMNS, gather
    from maneuvers.atomic import AtomicFile

    out = out if out is not None else folder / CSV_NAME
    if not folder.is_dir():
        raise FlightsimError(f"{folder}: not a folder")
    check_output(out, "--out")
    rows, n = gather(folder)
    if not rows:
        raise FlightsimError(f"{folder}: no rated recording among its {n} flight recordings "
                             "(rate one with 'flightsim rate RECORDING')")
    text = io.StringIO()
    w = csv.DictWriter(text, COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    with AtomicFile(out) as f:
        f.write(text.getvalue().encode("utf-8"))
    if not quiet:
        _print(rows, n)
    typer.echo(f"wrote {out}")


def _print(rows: list[dict[str, str]], n: int) -> None:
    from rich.console import Console
    from rich.table import Table

    from cueing.presets import preset_rating
    from flightsim.ratings.scale import ATTRIBUTES

    t = Table(title=f"pilot ratings: {len(rows)} of {n} flight recordings rated (1 = best; amplitude: 1 = no motion)",
              caption="thesis: the overall rating of the same preset in Tables 5.7 and 5.9, where it has one")
    for c in ("recording", "preset", "condition", *(a.label for a in ATTRIBUTES), "thesis"):
        t.add_column(c, justify="left" if c in ("recording", "preset") else "right")
    for r in rows:
        thesis = preset_rating(r["preset"])
        t.add_row(r["recording"], r["preset"], r["condition"], *(r[f"pilot_{a.key}"] for a in ATTRIBUTES),
                  "" if thesis is None else str(thesis))
    Console(soft_wrap=True).print(t)


def register(app: typer.Typer) -> None:
    app.command("ratings")(ratings_cmd)
