"""A validated history handed out in chunks (:class:`HistoryStream`, a long CSV spooled to an
anonymous temporary file so memory does not grow with length) and the checks every format
shares: the file kind by suffix, the required columns, ``t_s`` strictly increasing and evenly
spaced."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from maneuvers.errors import HistoryError
from maneuvers.frames import FrameTable

REL_TOL_DT = 1e-6
"""Allowed deviation of any frame interval from the median interval, relative to it."""

CHUNK_FRAMES = 16384
"""Frames per chunk when streaming (about 4.5 minutes at 60 Hz; a chunk's text and arrays take some 40 MB)."""

_MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The first bytes of an MCAP file (a CSV reader refuses one, an MCAP reader recognises it)."""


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


def _looks_like_text(raw: bytes) -> bool:
    head = raw[:4096]
    try:
        head.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return b"\x00" not in head
