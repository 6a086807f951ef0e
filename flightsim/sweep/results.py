"""results.csv: one row per case, appended as each task finishes, always a valid table.

Rows are appended by one ``write`` of whole lines while signals are held
(``flightsim.interrupts.held``), and flushed to disk, so an interrupted
sweep leaves a file of complete rows; a line cut short by a hard kill
(SIGKILL, power loss) is dropped when the sweep is resumed. ``--resume`` keeps
the rows of finished cases (status ``ok``), rewrites the file without the
failed ones (atomically), and the sweep runs the rest. At the end the rows are
sorted by case number, and a Parquet copy is written when pyarrow is installed.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

from flightsim.errors import FlightsimError

RESULTS = "results.csv"
PARQUET = "results.parquet"


def _lines(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def _read(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and complete rows of ``path`` (a last line without its newline is dropped)."""
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return [], []
    return rows[0], rows[1:]


class ResultsFile:
    """``DIR/results.csv`` with ``columns``; ``key_columns`` identify a case across runs."""

    def __init__(self, folder: Path, columns: list[str], key_columns: list[str], resume: bool):
        self.path = folder / RESULTS
        self.columns = list(columns)
        self.key_columns = list(key_columns)
        self._keys = [self.columns.index(k) for k in key_columns]
        self.done: set[tuple[str, ...]] = set()
        status = self.columns.index("status")
        if self.path.exists():
            if not resume:
                raise FlightsimError(f"{self.path}: exists; add --resume to continue that sweep, or choose another --out")
            try:
                header, rows = _read(self.path)
            except (OSError, UnicodeDecodeError, csv.Error) as exc:
                raise FlightsimError(f"{self.path}: cannot be read to resume ({exc})") from None
            if header != self.columns:
                raise FlightsimError(f"{self.path}: its columns are not this sweep's; a resumed sweep must be "
                                     "the same spec (choose another --out for a new one)")
            kept = [r for r in rows if len(r) == len(header) and r[status] == "ok"]
            self.done = {self.key(r) for r in kept}
            if len(kept) != len(rows) or not self.path.read_bytes().endswith(b"\n"):
                self._rewrite(kept)
        else:
            self._rewrite([])

    def key(self, row: list[str]) -> tuple[str, ...]:
        return tuple(row[i] for i in self._keys)

    def _rewrite(self, rows: list[list[str]]) -> None:
        from maneuvers.atomic import AtomicFile

        with AtomicFile(self.path) as f:
            f.write(_lines([self.columns] + rows).encode("utf-8"))

    def append(self, rows: list[list[str]]) -> None:
        """Add complete rows: one write, held against signals, flushed to disk."""
        from flightsim import interrupts

        data = _lines(rows).encode("utf-8")
        with interrupts.held():
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
            finally:
                os.close(fd)

    def finish(self, case_column: str) -> list[Path]:
        """Sort the rows by case number; write the Parquet copy if pyarrow is there. Returns the files written."""
        header, rows = _read(self.path)
        c = header.index(case_column)
        order = [int(r[c]) for r in rows]
        if any(a > b for a, b in zip(order, order[1:])):  # tasks finished out of order, or a resumed sweep
            rows.sort(key=lambda r: int(r[c]))
            from flightsim import interrupts

            with interrupts.held():
                self._rewrite(rows)
        written = [self.path]
        parquet = write_parquet(self.path, header, rows)
        if parquet is not None:
            written.append(parquet)
        return written


def write_parquet(csv_path: Path, header: list[str], rows: list[list[str]]) -> Path | None:
    """``results.parquet`` beside ``csv_path`` (numbers as float64, other columns as text), if pyarrow imports."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    from maneuvers.atomic import AtomicFile

    cols = {}
    for j, name in enumerate(header):
        vals = [r[j] for r in rows]
        try:
            cols[name] = pa.array([float(v) if v != "" else None for v in vals], pa.float64())
        except ValueError:
            cols[name] = pa.array(vals, pa.string())
    path = csv_path.with_name(PARQUET)
    with AtomicFile(path) as f:
        pq.write_table(pa.table(cols), f.file)
    return path
