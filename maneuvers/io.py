"""Frame-table files: CSV and MCAP readers and writers, whole or in chunks.

CSV: one header row of column names, then one row per frame; floats are
written as their shortest round-trip text (orjson's Ryu formatter: the digits
of Python's ``repr``), so a table round-trips bit-for-bit.  CSV holds columns
only, not metadata.

MCAP: JSON messages with a JSON Schema per channel (Foxglove plots them), every
field's unit and meaning in its schema (:data:`COLUMN_DOCS`), the header's
profile :data:`PROFILE`. One channel per message type, each message
``{column: value}`` including ``t_s``, ``log_time = publish_time = start_ns +
round(t_s * 1e9)`` ns (``start_ns`` 0 unless the writer is given the start, as a
flight's recording is):

===========================  =====================================================
``/aircraft/pilot_station``  ``t_s`` + :data:`INPUT_COLUMNS` present in the table
``/plant/feedback``          ``t_s`` + :data:`FEEDBACK_COLUMNS` present
``/cueing/command``          ``t_s`` + :data:`COMMAND_COLUMNS` present
``/plant/truth``             ``t_s`` + :data:`TRUTH_COLUMNS` present
``/cueing/internal``         ``t_s`` + every other column
===========================  =====================================================

These are the topics of a flight's recording (``flightsim fly``), so a
recording reads as a history; files of earlier versions used ``/inputs``,
``/feedback``, ``/commands``, ``/truth``, ``/internals`` and still read.
A writer may add further channels (``extra_topics``, a message every frame;
``own_rate_topics``, messages at their own times): readers ignore them.
Only channels that have columns besides ``t_s`` are written
(``/aircraft/pilot_station`` always is, it carries ``t_s``).  ``FrameTable.metadata`` becomes MCAP metadata
records; one more record, ``maneuvers.frame_table``, stores the column order so
reading reassembles the same table.  Other topics in an MCAP are ignored.

Long histories stream: :func:`open_history` validates a CSV chunk by chunk
(parsed rows are spooled to an anonymous temporary file, so memory does not
grow with length) and :meth:`HistoryStream.chunks` hands them back;
:class:`FrameWriter` writes a table chunk by chunk.  Writers are atomic
(:mod:`maneuvers.atomic`): a temporary beside the target, moved into place
once complete.  Rows are encoded in bulk with orjson (a well-kept, exact,
vectorised float formatter; ``repr`` per cell costs a microsecond or more).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import struct
import tempfile
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import numpy as np
import orjson

from maneuvers.atomic import AtomicFile
from maneuvers.errors import HistoryError
from maneuvers.frames import COMMAND_COLUMNS, FEEDBACK_COLUMNS, INPUT_COLUMNS, TRUTH_COLUMNS, FrameTable, _check_metadata

REL_TOL_DT = 1e-6
"""Allowed deviation of any frame interval from the median interval, relative to it."""

CHUNK_FRAMES = 16384
"""Frames per chunk when streaming (about 4.5 minutes at 60 Hz; a chunk's text and arrays take some 40 MB)."""

ENCODE_FRAMES = 4096
"""Frames encoded per orjson call when writing (bounds the text held at once)."""

TABLE_RECORD = "maneuvers.frame_table"
"""Name of the MCAP metadata record holding the column order (reserved)."""

TOPICS = {
    "/aircraft/pilot_station": INPUT_COLUMNS,
    "/plant/feedback": FEEDBACK_COLUMNS,
    "/cueing/command": COMMAND_COLUMNS,
    "/plant/truth": TRUTH_COLUMNS,
    "/cueing/internal": (),
}
LEGACY_TOPICS = {"/inputs": "/aircraft/pilot_station", "/feedback": "/plant/feedback", "/commands": "/cueing/command",
                 "/truth": "/plant/truth", "/internals": "/cueing/internal"}
"""Topic names of files written before the flight recordings (read, never written)."""

_UNITS = {"_s": "s", "_fps2": "ft/s^2", "_dps": "deg/s", "_psf": "lb/ft^2", "_deg": "deg", "_v": "V", "_ft": "ft",
          "_fps": "ft/s", "_kt": "kt", "_lbs": "lb", "_g": "g"}
"""A column's unit by its name's suffix, for a column :data:`COLUMN_DOCS` does not describe."""

PROFILE = "flightsim"
"""The MCAP header's profile: JSON messages on JSON Schema channels, one message per frame and channel
(a topic written at its own rate excepted) carrying its ``t_s``, every field's unit and meaning in its
schema's description, the column order in the ``maneuvers.frame_table`` metadata record."""

COLUMN_DOCS = {   # a frame-table column: (unit, meaning); "1" is a pure number
    "t_s": ("s", "the frame's own time, 0 at the first frame (log_time is the start time plus t_s)"),
    "ax_fps2": ("ft/s^2", "specific force at the pilot station, body x (forward)"),
    "ay_fps2": ("ft/s^2", "specific force at the pilot station, body y (right)"),
    "az_fps2": ("ft/s^2", "specific force at the pilot station, body z (down): level flight -32.174"),
    "p_dps": ("deg/s", "body roll rate, right wing down positive"),
    "qbar_psf": ("lb/ft^2", "dynamic pressure (schedules KP for AF, Sc2 for CW)"),
    "theta_meas_deg": ("deg", "measured cab pitch (potentiometer), nose up positive"),
    "phi_meas_deg": ("deg", "measured cab roll (potentiometer), right down positive"),
    "psi_meas_deg": ("deg", "measured cab yaw (potentiometer), nose right positive"),
    "accel_meas_v": ("V", "raw cockpit z accelerometer, axis up, 0.5 V/g"),
    "theta_cmd_deg": ("deg", "commanded cab pitch after the clamps (PITCHPOS), nose up positive"),
    "phi_cmd_deg": ("deg", "commanded cab roll after the clamps (ROLLPOS)"),
    "psi_cmd_deg": ("deg", "commanded cab yaw after the clamps (YAWPOS)"),
    "pitch_cmd_v": ("V", "pitch servo-card command (AO61), -0.04 V/deg, within +-0.999 V"),
    "roll_cmd_v": ("V", "roll servo-card command (AO62), -0.015 V/deg, within +-0.999 V"),
    "yaw_cmd_v": ("V", "yaw servo-card command (AO63), +0.03 V/deg, within +-0.999 V"),
    "az_cab_fps2": ("ft/s^2", "specific force the pilot feels in the cab, z down (the plant's truth)"),
    "azhf_fps2": ("ft/s^2", "washed-out commanded cab acceleration a_zHF (AZPOUTHI), down positive"),
    "amotz_fps2": ("ft/s^2", "AMOTZ: Sc2 a_z (CW) or Sc2 (KP e + KI int e) (AF)"),
    "err_fps2": ("ft/s^2", "AF error e: reference minus filtered accelerometer"),
    "kp": ("1", "KP, the AF proportional gain in force this frame (after the q-bar schedule)"),
    "sc2": ("1", "Sc2 (AZSCALE), the acceleration scale in force this frame (after the q-bar schedule)"),
    "azol_g": ("g", "AF reference a_zOL (AZPOUTHIOL), g/Sc1, down positive"),
    "accel_filt_g": ("g", "filtered accelerometer less 1 g (ACC_FILT_SCALE), down positive"),
    "theta_tilt_deg": ("deg", "pitch tilt-coordination angle (THETMOT; 0 unless tilt.enabled)"),
    "phi_tilt_deg": ("deg", "roll tilt-coordination angle (PHIMOT; 0 unless tilt.enabled)"),
    "input_held": ("1", "1 when an input was replaced by the last good one (safety envelope), else 0"),
    "fault": ("1", "1 once the fade to neutral is latched (safety envelope), else 0"),
}
"""Every column the runners write, described in its MCAP schema (``"unit: U; meaning"``)."""

TOPIC_DOCS = {
    "/aircraft/pilot_station": "The cueing inputs: pilot-station specific force (body axes x forward, y right, "
                               "z down), roll rate, dynamic pressure; one message per frame.",
    "/plant/feedback": "The motion base's measured feedback the cueing core reads; one message per frame.",
    "/cueing/command": "The cueing core's commands to the motion base; one message per frame.",
    "/plant/truth": "What the motion base really does (the plant model's truth); one message per frame.",
    "/cueing/internal": "The cueing core's named internals and the history's other columns; one message per frame.",
}


def describe(unit: str, meaning: str) -> str:
    """A schema field's description."""
    return f"unit: {unit}; {meaning}"


def _doc_of(name: str) -> str:
    if name in COLUMN_DOCS:
        return describe(*COLUMN_DOCS[name])
    unit = next((u for s, u in _UNITS.items() if name.endswith(s)), None)
    return describe(unit, "a column of the history") if unit else "unit: not stated; a column of the history"
_MCAP_MAGIC = b"\x89MCAP0\r\n"


# ---------------------------------------------------------------- reading

class HistoryStream:
    """A validated history, handed out in chunks of at most ``chunk_frames`` frames.

    ``names`` (column order), ``n_frames``, ``dt_s`` (mean frame time, as
    :attr:`FrameTable.dt_s`) and ``metadata`` are known before the first chunk.
    :meth:`chunks` may be iterated any number of times; every chunk is a
    :class:`FrameTable` whose columns are those of the file.  Close it (or use
    ``with``) to drop the spool.
    """

    def __init__(self, path, names, n_frames, t_first, t_last, metadata, chunk_frames):
        self.path = Path(path)
        self.names = tuple(names)
        self.n_frames = n_frames
        self.dt_s = float((t_last - t_first) / (n_frames - 1))
        self.metadata = metadata
        self.chunk_frames = chunk_frames
        self._table: FrameTable | None = None
        self._spool = None
        self._parts: list[tuple[int, object]] = []  # (frames, rows) per spooled chunk
        self._ref_dt = 0.0
        self._rel_tol = REL_TOL_DT

    @classmethod
    def from_table(cls, table: FrameTable, chunk_frames: int = CHUNK_FRAMES, path: str = "the history") -> HistoryStream:
        """Stream an in-memory table (already valid) in chunks."""
        t = table["t_s"]
        self = cls(path, table.names, table.n_frames, t[0], t[-1], table.metadata, chunk_frames)
        self._table = table
        return self

    def chunks(self) -> Iterator[FrameTable]:
        if self._table is not None:
            tab, step = self._table, self.chunk_frames
            for k0 in range(0, tab.n_frames, step):
                yield FrameTable._trusted({n: a[k0:k0 + step] for n, a in tab.items()}, tab.metadata)
            return
        m = len(self.names)
        it = self.names.index("t_s")
        self._spool.seek(0)
        prev = None
        for k, rows in self._parts:
            arr = np.fromfile(self._spool, dtype=np.float64, count=k * m).reshape(k, m)
            t = arr[:, it]
            _check_even(self.path, t, prev, rows, self._ref_dt, self._rel_tol)
            prev = t[-1]
            yield FrameTable._trusted(_columns(self.names, arr), self.metadata)

    def table(self) -> FrameTable:
        """The whole history as one table."""
        if self._table is not None:
            return self._table
        parts = list(self.chunks())
        cols = {n: np.concatenate([p[n] for p in parts]) for n in self.names}
        for arr in cols.values():
            arr.setflags(write=False)
        return FrameTable._trusted(cols, self.metadata)

    def close(self) -> None:
        if self._spool is not None:
            self._spool.close()
            self._spool = None

    def __enter__(self) -> HistoryStream:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_history(path: str | os.PathLike, require: Iterable[str] = INPUT_COLUMNS, *, rel_tol: float = REL_TOL_DT) -> FrameTable:
    """Read a frame table from ``.csv`` or ``.mcap`` (by suffix) and validate it.

    ``t_s`` and every column in ``require`` must be present; all other columns
    are kept in file order.  Every cell must be a finite number (NaN or inf
    is an error, never repaired), ``t_s`` must strictly increase and every
    frame interval must equal the median one within ``rel_tol`` relative.

    Raises :class:`HistoryError` naming the file and, where they apply, the
    row and the column.  Row numbers: for CSV the line number in the file
    (the header is line 1, so the first data row is row 2); for MCAP the
    1-based frame number (message order on the channel).
    """
    with open_history(path, require, rel_tol=rel_tol) as stream:
        return stream.table()


def open_history(path: str | os.PathLike, require: Iterable[str] = INPUT_COLUMNS, *, rel_tol: float = REL_TOL_DT,
                 chunk_frames: int = CHUNK_FRAMES, progress=None) -> HistoryStream:
    """Validate a history file and return it as a :class:`HistoryStream`.

    The checks and errors are :func:`read_history`'s.  A CSV is parsed in
    chunks of ``chunk_frames`` lines: every cell, ``t_s`` order and the
    median frame time are checked here, before any chunk is handed out; the
    even-spacing check needs that median, so for a CSV longer than one chunk
    it runs as :meth:`HistoryStream.chunks` hands each chunk out.  An MCAP is
    read whole.  ``progress``, if given, is called with the fraction of the
    file checked so far.
    """
    path = Path(path)
    kind = _kind(path)
    if not path.exists():
        raise HistoryError(path, "file not found")
    if path.is_dir():
        raise HistoryError(path, "is a folder, not a history file")
    if isinstance(require, str):
        require = (require,)
    required = ["t_s"] + [c for c in require if c != "t_s"]
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise HistoryError(path, f"cannot read: {exc.strerror or exc}") from None
    with f:
        if kind == "csv":
            return _scan_csv(path, f, required, rel_tol, chunk_frames, progress)
        raw = f.read()
    if not raw.strip():
        raise HistoryError(path, "file is empty")
    names, data, rows, metadata = _parse_mcap(path, raw, required)
    if len(rows) < 2:
        raise HistoryError(path, "has only one frame; a history needs at least two to define its frame time", row=rows[0])
    _check_time(path, data["t_s"], rows, rel_tol)
    for arr in data.values():
        arr.setflags(write=False)
    return HistoryStream.from_table(FrameTable._trusted({n: data[n] for n in names}, metadata), chunk_frames, str(path))


def _columns(names, arr: np.ndarray) -> dict[str, np.ndarray]:
    cols = {}
    for j, n in enumerate(names):
        col = np.ascontiguousarray(arr[:, j])
        col.setflags(write=False)
        cols[n] = col
    return cols


def _kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".mcap"):
        raise HistoryError(path, f"unsupported file type '{path.suffix or '(none)'}'; use .csv or .mcap")
    return suffix[1:]


def _check_required(path: Path, names: list[str], required: list[str]) -> None:
    missing = [c for c in required if c not in names]
    if missing:
        hint = ""
        if len(names) == 1 and (";" in names[0] or "\t" in names[0]):
            hint = "; the header looks ';'- or tab-separated, columns must be separated by commas"
        raise HistoryError(path, f"missing required column{'s' if len(missing) > 1 else ''} "
                                 f"{', '.join(repr(c) for c in missing)} (the file has: {', '.join(names)}){hint}")


def _row_of(rows, i: int) -> int:
    """Line number of data row ``i`` of a chunk: ``rows`` is the first line (no blank lines) or a list."""
    return rows + i if isinstance(rows, int) else int(rows[i])


def _check_increasing(path: Path, t: np.ndarray, prev: float | None, rows) -> np.ndarray:
    """Raise at the first ``t_s`` not after its predecessor; return the chunk's intervals."""
    tt = t if prev is None else np.concatenate(([prev], t))
    dt = np.diff(tt)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = int(back[0]) + 1
        row = _row_of(rows, i if prev is None else i - 1)
        raise HistoryError(path, f"t_s = {float(tt[i])!r} is not after the previous frame's {float(tt[i - 1])!r}; t_s must strictly increase",
                           row=row, column="t_s")
    return dt


def _check_even(path: Path, t: np.ndarray, prev: float | None, rows, ref: float, rel_tol: float) -> None:
    tt = t if prev is None else np.concatenate(([prev], t))
    dt = np.diff(tt)
    uneven = np.flatnonzero(np.abs(dt - ref) > rel_tol * ref)
    if uneven.size:
        i = int(uneven[0]) + 1
        row = _row_of(rows, i if prev is None else i - 1)
        raise HistoryError(path, f"frame time {float(dt[i - 1])!r} s (from the previous frame) differs from the file's "
                                 f"{float(ref)!r} s by more than {rel_tol:g} relative; frames must be evenly spaced",
                           row=row, column="t_s")


def _check_time(path: Path, t: np.ndarray, rows, rel_tol: float) -> None:
    rows = list(rows)
    dt = _check_increasing(path, t, None, rows)
    _check_even(path, t, None, rows, float(np.median(dt)), rel_tol)


def _median(counts: Counter) -> float:
    """``np.median`` of the multiset ``{value: count}`` (same arithmetic for an even count: the
    two middle values' sum halved; written out, as np.median's first call imports numpy.ma, ~40 ms)."""
    values = sorted(counts)
    cum = np.cumsum([counts[v] for v in values])
    total = int(cum[-1])
    pick = [total // 2] if total % 2 else [total // 2 - 1, total // 2]
    middle = [float(values[int(np.searchsorted(cum, k, side="right"))]) for k in pick]
    return middle[0] if len(middle) == 1 else (middle[0] + middle[1]) / 2.0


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
def _looks_like_text(raw: bytes) -> bool:
    head = raw[:4096]
    try:
        head.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return b"\x00" not in head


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


# ---------------------------------------------------------------- writing

def write_frames(path: str | os.PathLike, table: FrameTable,
                 extra_topics: Mapping[str, Mapping[str, np.ndarray]] | None = None) -> Path:
    """Write ``table`` to ``.csv`` or ``.mcap`` (by suffix), atomically; return the path.

    The table is checked first with the same rules the reader applies (a
    ``t_s`` column, finite values, strictly increasing evenly spaced ``t_s``;
    for MCAP also ``t_s >= 0``), so whatever is written reads back.  An
    existing file is replaced only once the new one is complete.  Errors
    are :class:`HistoryError`; their row is the 1-based frame number.
    ``extra_topics`` (MCAP only): ``{topic: {column: array}}`` written as
    further channels, one message per frame with the table's ``t_s``.
    """
    path = Path(path)
    _kind(path)
    if not table.has("t_s"):
        raise HistoryError(path, "the table has no 't_s' column to write")
    _check_table_finite(path, table, 0)
    if table.n_frames < 2:
        raise HistoryError(path, "the table has only one frame; a history needs at least two")
    _check_time(path, table["t_s"], range(1, table.n_frames + 1), REL_TOL_DT)
    extra = {topic: tuple(cols) for topic, cols in (extra_topics or {}).items()}
    writer = FrameWriter(path, table.names, table.metadata, extra)
    try:
        writer.write(table, extra_topics)
        return writer.commit()
    except BaseException:
        writer.discard()
        raise


def _check_table_finite(path: Path, table: FrameTable, first_frame: int) -> None:
    for name, arr in table.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise HistoryError(path, f"cannot write non-finite value {arr[bad[0]]}", row=first_frame + int(bad[0]) + 1, column=name)


class FrameWriter:
    """Write a frame table chunk by chunk to ``.csv`` or ``.mcap``, atomically.

    ``names`` fixes the column order (``t_s`` among them); ``metadata`` goes
    into an MCAP.  :meth:`write` takes a chunk (a :class:`FrameTable` or a
    ``{name: array}`` mapping with those columns), :meth:`write_rows` the same
    as one array of rows, and both check its values are finite and its ``t_s``
    increases; :meth:`commit` moves the finished file into place,
    :meth:`discard` (or any exception inside ``with``) removes it.  Errors are
    :class:`HistoryError` naming ``path``.  ``compiled``: an MCAP's messages
    are laid out by :mod:`maneuvers.io_compiled` (same bytes; imports numba).

    MCAP only: ``extra_topics`` are further channels with a message every
    frame; ``own_rate_topics`` channels with messages at their own times
    (``write_rows``'s ``own_rate``: their ``t_s`` and rows); ``docs`` per
    further topic ``(description, {field: description})``; ``start_ns``, the
    log time (ns since the Unix epoch) of ``t_s = 0``: every message's
    ``log_time = publish_time = start_ns + round(t_s * 1e9)``.
    """

    def __init__(self, path: str | os.PathLike, names: Iterable[str], metadata: Mapping[str, Mapping[str, str]] | None = None,
                 extra_topics: Mapping[str, Iterable[str]] | None = None, compiled: bool = False, *,
                 own_rate_topics: Mapping[str, Iterable[str]] | None = None,
                 docs: Mapping[str, tuple[str, Mapping[str, str]]] | None = None, start_ns: int = 0):
        self.path = Path(path)
        self.kind = _kind(self.path)
        self.names = tuple(names)
        self.extra = {topic: tuple(c for c in cols if c != "t_s") for topic, cols in (extra_topics or {}).items()}
        self.own_rate = {topic: tuple(c for c in cols if c != "t_s") for topic, cols in (own_rate_topics or {}).items()}
        self._own_last: dict[str, float | None] = dict.fromkeys(self.own_rate)
        if not 0 <= start_ns < 2 ** 63 - 2 ** 62:
            raise HistoryError(self.path, f"start time {start_ns} ns is not a time from 1970 to 2116")
        for topic in (*self.extra, *self.own_rate):
            if self.kind != "mcap":
                raise HistoryError(self.path, f"extra topic {topic}: only an MCAP file has topics")
            if topic in TOPICS or topic in LEGACY_TOPICS:
                raise HistoryError(self.path, f"extra topic {topic} is one of the frame table's")
        if "t_s" not in self.names:
            raise HistoryError(self.path, "the table has no 't_s' column to write")
        metadata = dict(metadata or {})
        if self.kind == "mcap":
            if TABLE_RECORD in metadata:
                raise HistoryError(self.path, f"metadata record name '{TABLE_RECORD}' is reserved")
            try:
                _check_metadata(metadata)
            except ValueError as exc:
                raise HistoryError(self.path, str(exc)) from None
        folder = self.path.parent
        if not folder.is_dir():
            raise HistoryError(self.path, f"folder '{folder}' does not exist")
        if self.path.is_dir():
            raise HistoryError(self.path, "is a folder; give a file name")
        try:
            self._file = AtomicFile(self.path)
        except OSError as exc:
            raise HistoryError(self.path, f"cannot write: {exc.strerror or exc}") from None
        self.n_frames = 0
        self._last_t: float | None = None
        self._it = self.names.index("t_s")
        try:
            if self.kind == "csv":
                self._file.write((",".join(self.names) + "\n").encode("utf-8"))
            else:
                self._mcap = _McapChunks(self._file.file, self.names, metadata, self.extra, compiled,
                                         self.own_rate, dict(docs or {}), int(start_ns))
        except BaseException:
            self._file.discard()
            raise

    def write(self, chunk, extra: Mapping[str, Mapping[str, np.ndarray]] | None = None) -> None:
        """Append a chunk; ``extra`` holds the same frames of every extra topic's columns."""
        cols = chunk if isinstance(chunk, FrameTable) else FrameTable._trusted(dict(chunk), {})
        m = cols["t_s"].shape[0]
        if m == 0:
            return
        for topic, names in self.extra.items():
            got = (extra or {}).get(topic, {})
            for n in names:
                if n not in got or len(got[n]) != m:
                    raise HistoryError(self.path, f"extra topic {topic}: column {n} is missing or has "
                                                  f"{len(got.get(n, ()))} frames, the chunk {m}")
        for a in range(0, m, ENCODE_FRAMES):
            b = min(m, a + ENCODE_FRAMES)
            self.write_rows(np.column_stack([cols[n][a:b] for n in self.names]),
                            {topic: np.column_stack([extra[topic][n][a:b] for n in names]) if names
                             else np.empty((b - a, 0)) for topic, names in self.extra.items()})

    def write_rows(self, matrix: np.ndarray, extra: Mapping[str, np.ndarray] | None = None,
                   own_rate: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None) -> None:
        """Append frames as rows: ``matrix`` (frames, columns in ``names`` order) and, per extra
        topic, its columns (frames, columns in the order given at construction); per own-rate
        topic, its messages in these frames' span: their ``t_s`` and rows (messages, columns)."""
        m = matrix.shape[0]
        if m == 0:
            return
        if matrix.shape[1] != len(self.names):
            raise HistoryError(self.path, f"a chunk of {matrix.shape[1]} columns, the table has {len(self.names)}")
        if not np.isfinite(matrix).all():
            i, j = (int(k) for k in np.argwhere(~np.isfinite(matrix))[0])
            raise HistoryError(self.path, f"cannot write non-finite value {matrix[i, j]}", row=self.n_frames + i + 1,
                               column=self.names[j])
        t = matrix[:, self._it]
        _check_increasing(self.path, t, self._last_t, self.n_frames + 1)
        if self.kind == "mcap" and self.n_frames == 0 and t[0] < 0:
            raise HistoryError(self.path, f"MCAP log times cannot be negative; t_s starts at {t[0]}", row=1, column="t_s")
        rows = [(extra or {}).get(topic) for topic in self.extra]
        for (topic, names), r in zip(self.extra.items(), rows):
            if r is None or r.shape != (m, len(names)):
                raise HistoryError(self.path, f"extra topic {topic}: {len(names)} columns of {m} frames expected, "
                                              f"got {'none' if r is None else ' x '.join(map(str, r.shape[::-1]))}")
        sparse = []
        for topic, names in self.own_rate.items():
            ts, r = (own_rate or {}).get(topic, (np.empty(0), np.empty((0, len(names)))))
            if r.shape != (len(ts), len(names)) or not (np.isfinite(ts).all() and np.isfinite(r).all()):
                raise HistoryError(self.path, f"topic {topic}: {len(names)} finite columns expected, got "
                                              f"{' x '.join(map(str, r.shape[::-1]))}")
            if len(ts):
                _check_increasing(self.path, ts, self._own_last[topic], 1)
                if self._own_last[topic] is None and ts[0] < 0:
                    raise HistoryError(self.path, f"topic {topic}: MCAP log times cannot be negative")
                self._own_last[topic] = float(ts[-1])
            sparse.append((ts, r))
        try:
            for a in range(0, m, ENCODE_FRAMES):
                if self.kind == "csv":
                    self._file.write(_csv_body(matrix[a:a + ENCODE_FRAMES]))
                else:   # the own-rate messages go with the first of the frames' chunks
                    self._mcap.write(matrix[a:a + ENCODE_FRAMES], self.n_frames + a, [r[a:a + ENCODE_FRAMES] for r in rows],
                                     sparse if a == 0 else [(ts[:0], r[:0]) for ts, r in sparse])
        except OSError as exc:
            raise HistoryError(self.path, f"cannot write: {exc.strerror or exc}") from None
        self.n_frames += m
        self._last_t = float(t[-1])

    def flush(self) -> None:
        """Hand what is written so far to the OS (before forking a process that goes on writing)."""
        self._file.file.flush()

    def sync(self) -> None:
        """Hand what is written so far to the disk (fdatasync), so that :meth:`commit`'s fsync has little left."""
        try:
            self._file.file.flush()
            os.fdatasync(self._file.file.fileno())
        except OSError as exc:
            raise HistoryError(self.path, f"cannot write: {exc.strerror or exc}") from None

    def commit(self, metadata: Mapping[str, Mapping[str, str]] | None = None, to: str | os.PathLike | None = None) -> Path:
        """Finish the file and move it into place (at ``to`` if given, else the path it was opened for);
        ``metadata`` (MCAP only): records known only at the end."""
        if to is not None:
            self.path = self._file.path = Path(to)
        try:
            if self.kind == "mcap":
                for name, record in (metadata or {}).items():
                    self._mcap.writer.add_metadata(name, dict(record))
                self._mcap.finish()
            return self._file.commit()
        except OSError as exc:
            self._file.discard()
            raise HistoryError(self.path, f"cannot write: {exc.strerror or exc}") from None

    def discard(self) -> None:
        self._file.discard()

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def _rows_text(matrix: np.ndarray) -> bytes:
    """``a,b,c],[d,e,f`` for a (frames, columns) array: orjson's shortest round-trip floats."""
    return orjson.dumps(np.ascontiguousarray(matrix), option=orjson.OPT_SERIALIZE_NUMPY)[2:-2]


def _csv_bytes(table: FrameTable) -> bytes:
    """The whole CSV file of ``table`` (header and rows), as :func:`write_frames` writes it."""
    return (",".join(table.names) + "\n").encode("utf-8") + _csv_body(np.column_stack([a for _, a in table.items()]))


def _csv_body(matrix: np.ndarray) -> bytes:
    return _rows_text(matrix).replace(b"],[", b"\n") + b"\n"


def _topic_of(name: str) -> str:
    for topic, cols in TOPICS.items():
        if name in cols:
            return topic
    return "/cueing/internal"


def _schema(topic: str, names: list[str], doc: tuple[str, Mapping[str, str]] | None) -> bytes:
    """A channel's JSON Schema: every field a number, its unit and meaning in its description."""
    text, fields = doc or (TOPIC_DOCS.get(topic, "Further columns of the history."), {})
    props = {n: {"type": "number", "description": fields.get(n) or _doc_of(n)} for n in names}
    return json.dumps({
        "title": f"flightsim{topic.replace('/', '.')}",
        "description": text,
        "type": "object",
        "properties": props,
        "required": names,
    }).encode()


def _fragments(chan: list[str]) -> list[bytes]:
    """``{"a":``, ``,"b":``, ..., ``}``: one message's JSON around its numbers."""
    return [(("{" if i == 0 else ",") + json.dumps(c) + ":").encode() for i, c in enumerate(chan)] + [b"}"]


class _McapChunks:
    """The MCAP side of :class:`FrameWriter`: channels, metadata, messages encoded in bulk.

    A chunk's numbers, gathered into message order (frame by frame, channel by
    channel), are one orjson call, slotted with the record headers into one
    precompiled ``%b{"name":%b,...}`` template (:class:`_Messages`); each
    :meth:`write` becomes one MCAP chunk (:class:`_McapFile`).
    """

    def __init__(self, file, names: tuple[str, ...], metadata: dict, extra: dict[str, tuple[str, ...]], compiled: bool,
                 own_rate: dict[str, tuple[str, ...]], docs: dict, start_ns: int):
        if compiled:
            from maneuvers.io_compiled import CompiledMessages as messages_of
        else:
            messages_of = _Messages

        groups: dict[str, list[str]] = {topic: [] for topic in TOPICS}
        for name in names:
            if name != "t_s":
                groups[_topic_of(name)].append(name)
        self.writer = _McapFile(file, library="flightsim maneuvers")
        for name, record in metadata.items():
            self.writer.add_metadata(name, record)
        self.writer.add_metadata(TABLE_RECORD, {"columns": json.dumps(list(names)), "version": "1",
                                                "start_ns": str(start_ns)})
        self.it = names.index("t_s")
        self.start_ns = start_ns
        # every channel's columns, as indexes into the table's columns followed by the extra topics'
        at = len(names)
        channels, order = [], []
        for topic, cols in [(t, c) for t, c in groups.items() if c or t == "/aircraft/pilot_station"] + list(extra.items()):
            chan = ["t_s", *cols]
            channels.append((self._channel(topic, chan, docs.get(topic)), chan))
            if topic in groups:
                order += [names.index(c) for c in chan]
            else:
                order += [self.it, *range(at, at + len(cols))]
                at += len(cols)
        self.messages: _Messages = messages_of(channels)
        self.order = np.array(order, dtype=np.intp)
        # a topic at its own rate: a channel with its own message layout and count
        self.own_rate = [messages_of([(self._channel(topic, ["t_s", *cols], docs.get(topic)), ["t_s", *cols])])
                         for topic, cols in own_rate.items()]
        self.own_count = [0] * len(self.own_rate)

    def _channel(self, topic: str, chan: list[str], doc) -> int:
        from mcap.well_known import MessageEncoding, SchemaEncoding

        sid = self.writer.register_schema(f"flightsim{topic.replace('/', '.')}", SchemaEncoding.JSONSchema,
                                          _schema(topic, chan, doc))
        return self.writer.register_channel(topic, MessageEncoding.JSON, sid)

    def _log_ns(self, t_s: np.ndarray) -> np.ndarray:
        return np.rint(t_s * 1e9).astype(np.int64) + self.start_ns

    def write(self, matrix: np.ndarray, first_frame: int, extra: list[np.ndarray],
              own_rate: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """A chunk of frames: the table's rows, the extra topics' rows (in the order given at construction),
        the own-rate topics' messages (their t_s and rows)."""
        values = np.concatenate([matrix, *extra], axis=1)[:, self.order]
        groups = [(self._log_ns(matrix[:, self.it]), first_frame, values, self.messages)]
        for i, ((ts, rows), messages) in enumerate(zip(own_rate, self.own_rate)):
            groups.append((self._log_ns(ts), self.own_count[i], np.column_stack([ts, rows]), messages))
            self.own_count[i] += len(ts)
        self.writer.add_chunk(groups)

    def finish(self) -> None:
        self.writer.finish()


class _Messages:
    """How a chunk's frames become MCAP Message records: per frame and channel (``channels``:
    id, field names) a record header, then ``{"name":number,...}``, the numbers orjson's
    shortest round-trip text of a (frames, fields of every channel in turn) array.

    A frame is a run of slots, per channel its record header then its numbers, each slot
    followed by its fragment of JSON (``fragments``). :meth:`records` formats ``n`` frames
    as ``(frame * n) % args``, ``frame`` the slots as ``%b`` between the fragments and
    ``args`` filled a slot at a time by strided slice assignment (one C loop per slot, no
    per-number Python); ``maneuvers.io_compiled`` lays out the same bytes in one compiled pass.
    """

    def __init__(self, channels: list[tuple[int, list[str]]]):
        widths = [len(fields) for _, fields in channels]
        self.n = len(channels)
        self.width = sum(widths)                            # numbers per frame
        self.stride = self.width + self.n                   # slots per frame
        self.ids = np.array([cid for cid, _ in channels], dtype=np.uint16)
        self.starts = np.cumsum([0, *widths[:-1]])          # a channel's first number in a frame
        self.fragments = [f for _, fields in channels for f in _fragments(fields)]
        self.fixed = np.array([len(b"".join(_fragments(fields))) for _, fields in channels])   # JSON bytes besides numbers
        self.frame = b"".join(b"%b" + f.replace(b"%", b"%%") for f in self.fragments)
        self.head_slots = [int(s) + c for c, s in enumerate(self.starts)]
        self.number_slots = [h + 1 + i for h, w in zip(self.head_slots, widths) for i in range(w)]

    def headers(self, log_ns: np.ndarray, first_seq: int, size: np.ndarray) -> np.ndarray:
        """The records' headers (frame-major), their messages ``size`` bytes long."""
        n_f, n_c = len(log_ns), self.n
        head = np.empty(n_f * n_c, dtype=_MESSAGE_HEADER)
        head["op"] = 0x05
        head["length"] = size + 22
        head["channel"] = np.tile(self.ids, n_f)
        head["sequence"] = np.repeat(np.arange(first_seq, first_seq + n_f), n_c)
        head["log_time"] = head["publish_time"] = np.repeat(log_ns, n_c)
        return head

    def records(self, log_ns: np.ndarray, first_seq: int, values: np.ndarray) -> tuple[bytes, np.ndarray]:
        """The Message records of frames ``first_seq``... (their numbers the rows of ``values``, at
        ``log_ns``), frame by frame, and each message's size (bytes of its JSON)."""
        n_f, n_c, width, stride = len(log_ns), self.n, self.width, self.stride
        w = _MESSAGE_HEADER.itemsize
        text = _numbers(values)
        numbers = text[1:-1].split(b",")
        ends = np.flatnonzero(np.frombuffer(text, dtype=np.uint8) == _COMMA)     # numbers hold no commas
        digits = np.diff(ends, prepend=0, append=len(text) - 1) - 1
        size = (np.add.reduceat(digits.reshape(n_f, width), self.starts, axis=1) + self.fixed).ravel()
        raw = self.headers(log_ns, first_seq, size).tobytes()
        heads = [raw[i:i + w] for i in range(0, len(raw), w)]
        parts = []
        for f0 in range(0, n_f, _FORMAT_FRAMES):          # a few frames at a time: the slot list stays in cache
            m = min(n_f, f0 + _FORMAT_FRAMES) - f0
            hs, ns = heads[f0 * n_c:(f0 + m) * n_c], numbers[f0 * width:(f0 + m) * width]
            args: list = [None] * (m * stride)
            for c, slot in enumerate(self.head_slots):
                args[slot::stride] = hs[c::n_c]
            for q, slot in enumerate(self.number_slots):
                args[slot::stride] = ns[q::width]
            parts.append((self.frame * m) % tuple(args))
        return b"".join(parts), size


_FORMAT_FRAMES = 64
"""Frames formatted per ``%`` by ``_Messages.records``."""


def _numbers(values: np.ndarray) -> bytes:
    """``[a,b,...]``: the numbers of ``values``, row by row, as orjson's shortest round-trip text."""
    return orjson.dumps(np.ascontiguousarray(values).ravel(), option=orjson.OPT_SERIALIZE_NUMPY)


ZSTD_LEVEL = 1
"""Chunk compression: zstd level 1 packs frame JSON smaller than level 3 here, in a third of the time."""

_COMMA = ord(",")
_MESSAGE_HEADER = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                            ("log_time", "<u8"), ("publish_time", "<u8")])
"""An MCAP Message record up to its data (opcode, record length, then the message's fields)."""


class _McapFile:
    """An MCAP file written one chunk of frames at a time, the message records built in bulk.

    mcap's ``Writer`` takes one message per call, some 20 us of Python each:
    nine topics at 60 Hz cost more than the flight that makes them.  Here a
    chunk's message records (frame-major, every channel's message of a frame
    in turn) are laid out at once (:class:`_Messages`), and the message
    indexes are one array per channel; every other
    record (header, schema, channel, metadata, chunk, indexes, statistics,
    summary, footer) is serialised by mcap's own record classes, laid out as
    its ``Writer`` lays them out (zstd chunks, summary with CRC, summary offsets; zstd level :data:`ZSTD_LEVEL`).
    """

    def __init__(self, stream, library: str):
        from mcap.data_stream import RecordBuilder
        from mcap.records import Header
        from mcap.writer import MCAP0_MAGIC

        self.stream = stream
        self.rb = RecordBuilder()
        self.schemas, self.channels, self.chunk_indexes, self.metadata_indexes = [], [], [], []
        self.counts: dict[int, int] = {}
        self.start_ns = self.end_ns = 0
        self.n_messages = 0
        stream.write(MCAP0_MAGIC)
        Header(profile=PROFILE, library=library).write(self.rb)
        self._flush()

    def _flush(self) -> None:
        self.stream.write(self.rb.end())

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        from mcap.records import Metadata, MetadataIndex

        offset = self.stream.tell()
        Metadata(name=name, metadata=data).write(self.rb)
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=self.rb.count, name=name))
        self._flush()

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        from mcap.records import Schema

        self.schemas.append(Schema(id=len(self.schemas) + 1, data=data, encoding=encoding, name=name))
        self.schemas[-1].write(self.rb)
        self._flush()
        return len(self.schemas)

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        from mcap.records import Channel

        cid = len(self.channels) + 1
        self.channels.append(Channel(id=cid, topic=topic, message_encoding=message_encoding, metadata={},
                                     schema_id=schema_id))
        self.channels[-1].write(self.rb)
        self._flush()
        self.counts[cid] = 0
        return cid

    def add_chunk(self, groups: list[tuple[np.ndarray, int, np.ndarray, _Messages]]) -> None:
        """One chunk: per group (log times, first sequence number, values, messages), frame i's
        messages (``messages``: channels, layout of ``values``) with the numbers of row i of
        ``values`` at log time ``log_ns[i]``; the groups' records one after the other."""
        import zlib

        import zstandard
        from mcap.records import Chunk, ChunkIndex

        w = _MESSAGE_HEADER.itemsize
        parts, where, pos, n_messages = [], [], 0, 0
        for log_ns, first_seq, values, messages in groups:
            n_f, n_c = len(log_ns), messages.n
            if n_f == 0:
                continue
            records, size = messages.records(log_ns, first_seq, values)
            offsets = pos + np.concatenate(([0], np.cumsum(size + w)[:-1])).reshape(n_f, n_c)
            pos += len(records)
            parts.append(records)
            where += [(cid, log_ns, offsets[:, j]) for j, cid in enumerate(messages.ids.tolist())]
            n_messages += n_f * n_c
        if not parts:
            return
        records = parts[0] if len(parts) == 1 else b"".join(parts)
        t0 = min(int(ns.min()) for _, ns, _ in where)
        t1 = max(int(ns.max()) for _, ns, _ in where)
        compressed = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(records)
        chunk = Chunk(compression="zstd", data=compressed, message_start_time=t0, message_end_time=t1,
                      uncompressed_crc=zlib.crc32(records), uncompressed_size=len(records))
        start = self.stream.tell()
        chunk.write(self.rb)
        length = self.rb.count
        self._flush()
        index_start = self.stream.tell()
        index_offsets, pos, indexes = {}, 0, []
        for cid, log_ns, offsets in where:
            pairs = np.empty((len(log_ns), 2), dtype="<u8")
            pairs[:, 0] = log_ns
            pairs[:, 1] = offsets
            body = pairs.tobytes()
            rec = struct.pack("<BQHI", 0x07, 6 + len(body), cid, len(body)) + body
            index_offsets[cid] = index_start + pos
            pos += len(rec)
            indexes.append(rec)
            self.counts[cid] += len(log_ns)
        self.stream.write(b"".join(indexes))
        self.chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=start, chunk_length=length,
            message_index_offsets=index_offsets, message_index_length=pos, compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(records)))
        self.start_ns = t0 if self.n_messages == 0 else min(self.start_ns, t0)
        self.end_ns = max(self.end_ns, t1)
        self.n_messages += n_messages

    def finish(self) -> None:
        """Data end, the summary (schemas, channels, statistics, chunk and metadata indexes, offsets), footer."""
        import zlib

        from mcap.data_stream import RecordBuilder
        from mcap.opcode import Opcode
        from mcap.records import DataEnd, Footer, Statistics, SummaryOffset
        from mcap.writer import MCAP0_MAGIC

        DataEnd(data_section_crc=0).write(self.rb)
        self._flush()
        summary_start = self.stream.tell()
        sb = RecordBuilder()
        stats = Statistics(attachment_count=0, channel_count=len(self.channels), channel_message_counts=self.counts,
                           chunk_count=len(self.chunk_indexes), message_count=self.n_messages,
                           message_end_time=self.end_ns, message_start_time=self.start_ns,
                           metadata_count=len(self.metadata_indexes), schema_count=len(self.schemas))
        offsets = []
        for opcode, group in ((Opcode.SCHEMA, self.schemas), (Opcode.CHANNEL, self.channels),
                              (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, self.chunk_indexes),
                              (Opcode.METADATA_INDEX, self.metadata_indexes)):
            g0 = sb.count
            for record in group:
                record.write(sb)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g0,
                                         group_length=sb.count - g0))
        offset_start = summary_start + sb.count
        for record in offsets:
            record.write(sb)
        summary = sb.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), zlib.crc32(summary))
        self.stream.write(summary)
        Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc).write(self.rb)
        self._flush()
        self.stream.write(MCAP0_MAGIC)


# ---------------------------------------------------------------- MCAP reading

def _parse_mcap(path: Path, raw: bytes, required: list[str]):
    from mcap.reader import make_reader
    from mcap.well_known import MessageEncoding

    try:
        reader = make_reader(io.BytesIO(raw))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        messages: dict[str, list[bytes]] = {}
        encodings: dict[str, str] = {}
        for _schema_rec, channel, message in reader.iter_messages(topics=[*TOPICS, *LEGACY_TOPICS],
                                                                  log_time_order=True):
            topic = LEGACY_TOPICS.get(channel.topic, channel.topic)
            encodings[topic] = channel.message_encoding
            messages.setdefault(topic, []).append(message.data)
    except Exception as exc:  # any failure inside the MCAP parser means a broken or foreign file
        if not raw.startswith(_MCAP_MAGIC) and _looks_like_text(raw):
            raise HistoryError(path, "is text, not MCAP (a CSV file? give it the .csv suffix)") from None
        detail = str(exc) or type(exc).__name__
        raise HistoryError(path, f"not a valid MCAP file: truncated, corrupt or not MCAP ({detail})") from None
    if not messages:
        raise HistoryError(path, f"has no frames: no messages on {', '.join(TOPICS)}")
    for topic, enc in encodings.items():
        if enc != MessageEncoding.JSON:
            raise HistoryError(path, f"channel {topic} uses message encoding '{enc}'; only json is supported")
    names: list[str] = []
    data: dict[str, np.ndarray] = {}
    owner: dict[str, str] = {}
    n = None
    for topic in TOPICS:
        if topic not in messages:
            continue
        cols, topic_data = _decode_channel(path, topic, messages[topic])
        count = len(topic_data["t_s"]) if "t_s" in topic_data else len(messages[topic])
        if n is None:
            n, first_topic = count, topic
        elif count != n:
            raise HistoryError(path, f"channel {topic} has {count} frames but {first_topic} has {n}")
        for c in cols:
            if c == "t_s":
                if "t_s" in data and data["t_s"].tobytes() != topic_data["t_s"].tobytes():
                    k = int(np.flatnonzero(data["t_s"] != topic_data["t_s"])[0])
                    raise HistoryError(path, f"t_s on {topic} disagrees with {owner['t_s']}", row=k + 1, column="t_s")
                if "t_s" in data:
                    continue
            elif c in owner:
                raise HistoryError(path, f"duplicate column (on {owner[c]} and {topic})", column=c)
            owner[c] = topic
            names.append(c)
            data[c] = topic_data[c]
    order = metadata.pop(TABLE_RECORD, None)
    if order is not None:
        try:
            stored = json.loads(order.get("columns", ""))
        except ValueError:
            stored = None
        if not isinstance(stored, list) or sorted(stored) != sorted(names):
            raise HistoryError(path, f"metadata record '{TABLE_RECORD}' does not list the columns found in the messages")
        names = stored
    _check_required(path, names, required)
    return names, data, list(range(1, n + 1)), metadata


def _decode_channel(path: Path, topic: str, payloads: list[bytes]):
    cols: list[str] | None = None
    values: list[list[float]] = []
    for i, payload in enumerate(payloads, start=1):
        try:
            pairs = json.loads(payload, object_pairs_hook=lambda kv: kv)
        except (ValueError, UnicodeDecodeError):
            raise HistoryError(path, f"message on {topic} is not valid JSON", row=i) from None
        if not isinstance(pairs, list):
            raise HistoryError(path, f"message on {topic} is not a JSON object", row=i)
        keys = [k for k, _ in pairs]
        if len(set(keys)) != len(keys):
            dup = next(k for k in keys if keys.count(k) > 1)
            raise HistoryError(path, f"duplicate column in a message on {topic}", row=i, column=dup)
        if cols is None:
            cols = keys
        elif keys != cols:
            gone = [k for k in cols if k not in keys]
            extra = [k for k in keys if k not in cols]
            what = f"lacks {', '.join(gone)}" if gone else (f"has extra {', '.join(extra)}" if extra else "has its columns in a different order")
            raise HistoryError(path, f"message on {topic} {what} (ragged frames: every message needs the same columns)", row=i)
        row = []
        for k, v in pairs:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise HistoryError(path, f"not a number: {v!r}", row=i, column=k)
            try:
                v = float(v)
            except OverflowError:
                v = math.inf
            if not math.isfinite(v):
                raise HistoryError(path, f"non-finite value {float(v)!r} (NaN and inf are not allowed)", row=i, column=k)
            row.append(v)
        values.append(row)
    arr = np.array(values, dtype=np.float64).reshape(len(values), len(cols))
    return cols, {c: np.ascontiguousarray(arr[:, j]) for j, c in enumerate(cols)}
