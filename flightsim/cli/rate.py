"""``flightsim rate RECORDING``: the thesis's rating scale and questionnaire, asked in the terminal
and kept in the recording's metadata (``flightsim.ratings``)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer


def rate_recording(path: Path, say_done: bool = True) -> dict[str, str]:
    """Ask the ratings of the recording at ``path`` and store them in it (atomically); the record stored."""
    from flightsim.ratings.ask import ask
    from flightsim.ratings.scale import RECORD
    from flightsim.ratings.store import add_records, metadata, rated

    metadata(path)                          # a flight recording, before any question is asked
    record = rated(ask())
    add_records(path, {RECORD: record})
    if say_done:
        print(f"flightsim: ratings stored in {path}", file=sys.stderr)
    return record


def rate_cmd(
    recording: Annotated[Path, typer.Argument(help="A recording of 'flightsim fly' (.mcap).")],
) -> None:
    """Rate a flight the way the thesis's pilot did (Tables 5.7, 5.8): seven attributes from 1 to 5 and
    seven questions, read from standard input; stored in the recording's metadata."""
    rate_recording(recording)


def register(app: typer.Typer) -> None:
    app.command("rate")(rate_cmd)
