"""Reading and writing a frame-table file of either format, chosen by its suffix
(:mod:`.csv`, :mod:`.mcap`): whole or in chunks, validated, written atomically."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from maneuvers.atomic import AtomicFile
from maneuvers.errors import HistoryError
from maneuvers.frames import INPUT_COLUMNS, FrameTable, _check_metadata
from maneuvers.io.csv import _csv_body, _scan_csv
from maneuvers.io.mcap import LEGACY_TOPICS, TABLE_RECORD, TOPICS, _McapChunks, _parse_mcap
from maneuvers.io.spool import CHUNK_FRAMES, REL_TOL_DT, HistoryStream, _check_increasing, _check_time, _kind

ENCODE_FRAMES = 4096
"""Frames encoded per orjson call when writing (bounds the text held at once)."""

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
