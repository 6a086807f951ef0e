"""CSV frame tables: the chunked scanner that validates a file as it parses it, and the row
formatter of the writer (orjson's shortest round-trip floats, so a table round-trips bit-for-bit)."""

from __future__ import annotations

import csv
import io
import itertools
import os
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
import orjson

from maneuvers.errors import HistoryError
from maneuvers.frames import INPUT_COLUMNS, FrameTable
from maneuvers.io.spool import (_MCAP_MAGIC, HistoryStream, _check_even, _check_increasing, _check_required, _columns,
                                _median, _row_of)


def _scan_csv(path: Path, f, required: list[str], rel_tol: float, chunk_frames: int, progress) -> HistoryStream:
    if f.read(len(_MCAP_MAGIC)) == _MCAP_MAGIC:
        raise HistoryError(path, "is an MCAP file, not CSV; give it the .mcap suffix")
    f.seek(0)
    offset, line = 0, 0
    header = None
    while header is None:
        raw = f.readline()
        if not raw:
            raise HistoryError(path, "file is empty")
        line += 1
        text = _decode(path, raw, offset)
        offset += len(raw)
        cells = next(csv.reader([text]), [])
        if cells and any(c.strip() for c in cells):
            header = _header(path, cells, line)
            _check_required(path, header, required)
    it = header.index("t_s")
    size = os.fstat(f.fileno()).st_size
    parts: list[tuple[int, object]] = []  # (frames, rows) of every chunk
    pending = None  # the latest chunk's array, spooled once another follows
    spool = None
    counts: Counter = Counter()
    n, t_first, prev = 0, None, None
    try:
        while True:
            lines = list(itertools.islice(f, chunk_frames))
            if not lines:
                break
            raw = b"".join(lines)
            arr, rows = _parse_block(path, _decode(path, raw, offset), line + 1, header)
            offset += len(raw)
            line += len(lines)
            if progress is not None:
                progress(offset / max(size, 1))
            if arr.shape[0] == 0:
                continue
            t = arr[:, it]
            values, k = np.unique(_check_increasing(path, t, prev, rows), return_counts=True)
            counts.update(dict(zip(values.tolist(), k.tolist())))
            if t_first is None:
                t_first = float(t[0])
            prev = float(t[-1])
            n += arr.shape[0]
            parts.append((arr.shape[0], rows))
            if pending is not None:
                if spool is None:
                    spool = tempfile.TemporaryFile(prefix="flightsim-spool-")
                pending.tofile(spool)
            pending = arr
        if n == 0:
            raise HistoryError(path, "has a header but no data rows")
        if n < 2:
            raise HistoryError(path, "has only one frame; a history needs at least two to define its frame time",
                               row=_row_of(parts[0][1], 0))
        ref = _median(counts)
        stream = HistoryStream(path, header, n, t_first, prev, {}, chunk_frames)
        stream._ref_dt, stream._rel_tol = ref, rel_tol
        if spool is None:
            _check_even(path, pending[:, it], None, parts[0][1], ref, rel_tol)
            stream._table = FrameTable._trusted(_columns(header, pending), {})
        else:
            pending.tofile(spool)
            stream._spool, stream._parts = spool, parts
        return stream
    except BaseException:
        if spool is not None:
            spool.close()
        raise
def _decode(path: Path, raw: bytes, offset: int) -> str:
    if b"\x00" in raw:
        raise HistoryError(path, "contains NUL bytes: a binary file, not CSV text")
    try:
        return raw.decode("utf-8-sig" if offset == 0 else "utf-8")
    except UnicodeDecodeError as exc:
        raise HistoryError(path, f"not UTF-8 text (undecodable byte 0x{raw[exc.start]:02x} at offset {offset + exc.start}); "
                                 "is it a binary file?") from None


def _header(path: Path, cells: list[str], line: int) -> list[str]:
    names = [c.strip() for c in cells]
    if all(_is_number(c) for c in names):
        raise HistoryError(path, f"has no header: line {line} is numbers; the first line must name the columns "
                                 f"({', '.join(INPUT_COLUMNS)}, ...)", row=line)
    seen: dict[str, int] = {}
    for j, name in enumerate(names, start=1):
        if not name:
            raise HistoryError(path, f"header cell {j} is empty; every column needs a name", row=line)
        if name in seen:
            raise HistoryError(path, f"duplicate column (header cells {seen[name]} and {j})", row=line, column=name)
        seen[name] = j
    return names


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _parse_block(path: Path, text: str, first_line: int, header: list[str]):
    """Rows of one chunk of CSV text as a (frames, columns) float array, and their line numbers.

    Fast path: every line has the header's number of cells and every cell
    converts with ``float`` (numpy's str-to-float64 cast calls it), rows are
    consecutive lines.  Anything else (blank lines, quoting, bad cells) goes
    through the ``csv`` module, which gives the exact error.
    """
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    m = len(header)
    if all(ln.count(",") == m - 1 for ln in lines):
        try:
            arr = np.array(",".join(lines).split(","), dtype=np.float64).reshape(len(lines), m)
        except ValueError:
            arr = None
        if arr is not None:
            _check_finite(path, arr, first_line, header)
            return arr, first_line
    reader = csv.reader(io.StringIO(text, newline=""))
    values: list[list[float]] = []
    rows: list[int] = []
    try:
        for cells in reader:
            if not cells or not any(c.strip() for c in cells):
                continue
            line = first_line + reader.line_num - 1
            if len(cells) != m:
                raise HistoryError(path, f"row has {len(cells)} cells but the header has {m} columns", row=line)
            try:
                values.append([float(c) for c in cells])
            except ValueError:
                for name, cell in zip(header, cells):
                    if not _is_number(cell):
                        what = "empty cell" if not cell.strip() else f"not a number: {cell.strip()!r}"
                        raise HistoryError(path, what, row=line, column=name) from None
            rows.append(line)
    except csv.Error as exc:
        raise HistoryError(path, f"malformed CSV: {exc}", row=first_line + reader.line_num - 1) from None
    arr = np.array(values, dtype=np.float64).reshape(len(values), m)
    _check_finite(path, arr, rows, header)
    return arr, rows


def _check_finite(path: Path, arr: np.ndarray, rows, header: list[str]) -> None:
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = (int(k) for k in bad[0])
        raise HistoryError(path, f"non-finite value {float(arr[i, j])!r} (NaN and inf are not allowed)",
                           row=_row_of(rows, i), column=header[j])


def _rows_text(matrix: np.ndarray) -> bytes:
    """``a,b,c],[d,e,f`` for a (frames, columns) array: orjson's shortest round-trip floats."""
    return orjson.dumps(np.ascontiguousarray(matrix), option=orjson.OPT_SERIALIZE_NUMPY)[2:-2]


def _csv_bytes(table: FrameTable) -> bytes:
    """The whole CSV file of ``table`` (header and rows), as :func:`write_frames` writes it."""
    return (",".join(table.names) + "\n").encode("utf-8") + _csv_body(np.column_stack([a for _, a in table.items()]))


def _csv_body(matrix: np.ndarray) -> bytes:
    return _rows_text(matrix).replace(b"],[", b"\n") + b"\n"
