"""Ratings kept in a recording's MCAP metadata, and gathered from a folder into one table.

A recording is rewritten to add its records (``maneuvers.io.mcap.append_metadata``: the data
section copied byte for byte, the records and a new summary after it) under a temporary name
beside it, synced and moved over it with ``os.replace`` (``maneuvers.atomic.AtomicFile``), so an
error or an interrupt at any moment leaves the original as it was.

The table (:func:`gather`, :data:`COLUMNS`) has a row per rated recording: the columns the fidelity
validation reads for the thesis's ratings (``preset``, ``condition``, ``status``,
``flightsim.fidelity.report.RATING_COLUMNS``), then the questionnaire's answers and where the row
came from.
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path

from flightsim.errors import FlightsimError
from flightsim.fidelity.report import RATING_COLUMNS
from flightsim.ratings.scale import ATTRIBUTES, QUESTIONS, RECORD

EXPERIMENT = "experiment"
"""The metadata record of a flight of ``flightsim experiment``: ``plan``, ``flight`` (its place in the
session, from 1), ``of``, ``order_seed``."""
COLUMNS = ("preset", "condition", "status", *RATING_COLUMNS, *(q.key for q in QUESTIONS), "scenario", "recording",
           "flight", "rated_utc")


def _records(path: Path) -> dict[str, dict[str, str]]:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            records = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    except OSError:
        raise
    except Exception as exc:   # anything the MCAP parser raises: not a readable recording
        raise FlightsimError(f"{path}: not a valid MCAP recording ({str(exc) or type(exc).__name__})") from None
    return records


def _is_flight(records: dict) -> bool:
    return "flight" in records and "config" in records


def metadata(path: Path) -> dict[str, dict[str, str]]:
    """The metadata records of a flight recording (the last of each name); one-line errors if it is none."""
    path = Path(path)
    records = _records(path)
    if not _is_flight(records):
        raise FlightsimError(f"{path}: not a flight recording of 'flightsim fly' (no 'flight' metadata record)")
    return records


def add_records(path: Path, records: dict[str, dict[str, str]]) -> Path:
    """Add the metadata ``records`` to the recording at ``path``, atomically."""
    from maneuvers.atomic import AtomicFile
    from maneuvers.io.mcap import append_metadata

    path = Path(path)
    metadata(path)
    raw = path.read_bytes()
    with AtomicFile(path) as out:
        try:
            append_metadata(raw, out.file, records)
        except ValueError as exc:
            raise FlightsimError(f"{path}: {exc}") from None
    return path


def rated(answers: dict[str, str]) -> dict[str, str]:
    """The ratings record of ``answers`` (from ``flightsim.ratings.ask.ask``), stamped with the time."""
    now = datetime.now(timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")
    return {**answers, "rated_utc": now}


def condition(scenario: str) -> str:
    """The flight condition the validation names a scenario's flights by (fc1: I), else the scenario's name."""
    from maneuvers.histories import HISTORIES

    return HISTORIES.get(scenario, {}).get("flight_condition", scenario)


def row(path: Path, records: dict[str, dict[str, str]]) -> dict[str, str] | None:
    """The table's row of a recording, None if it holds no ratings."""
    r = records.get(RECORD)
    if r is None:
        return None
    flight = records["flight"]
    scenario = records.get("scenario", {}).get("name", "")
    status = "partial" if flight.get("partial") == "true" else ("stopped" if flight.get("stopped") else "ok")
    out = {"preset": records["config"].get("name", ""), "condition": condition(scenario), "status": status}
    out.update({f"pilot_{a.key}": r.get(a.key, "") for a in ATTRIBUTES})
    out.update({q.key: r.get(q.key, "") for q in QUESTIONS})
    exp = records.get(EXPERIMENT, {})
    out.update({"scenario": scenario, "recording": str(path), "rated_utc": r.get("rated_utc", ""),
                "flight": f"{exp['flight']} of {exp['of']}" if "flight" in exp else ""})
    return {c: out[c] for c in COLUMNS}


def gather(folder: Path) -> tuple[list[dict[str, str]], int]:
    """The rows of every rated flight recording under ``folder`` (recursively, in path order; other
    MCAP files are passed over) and how many flight recordings were read."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FlightsimError(f"{folder}: not a folder")
    rows, n = [], 0
    for p in sorted(p for p in folder.rglob("*.mcap") if not p.name.startswith(".")):
        records = _records(p)
        if _is_flight(records):
            n += 1
            if (r := row(p.relative_to(folder), records)) is not None:
                rows.append(r)
    return rows, n
