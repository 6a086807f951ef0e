"""A flight's recording: one MCAP per cueing configuration, JSON messages on
JSON Schema channels (Foxglove opens and plots it), the scenario and the
resolved configuration in its metadata, written block by block as the flight
runs (``maneuvers.io.FrameWriter``: each block is one MCAP chunk, its messages
encoded in bulk) by a writer process, so memory does not grow with the flight
and however the flight ends the file holds every frame flown.

The recording is a frame table (``maneuvers.io``): the cueing inputs on
``/aircraft/pilot_station``, commands on ``/cueing/command``, internals on
``/cueing/internal``, the plant's sensors on ``/plant/feedback`` and its truth
on ``/plant/truth``, so ``flightsim replay`` reads it as a history; the rest of
the flight rides on extra topics that readers of histories ignore:
``/aircraft/state``, ``/tanker/state``, ``/formation/error``, ``/pilot/controls``.
``/aircraft/pilot_station`` holds what the cueing core received (after any
MANGEN override); replaying it reproduces the cueing outputs exactly.

Every topic has a message per frame but ``/tanker/state``, which has one per
tanker state the flight used, at the tanker's own rate (``rates.tanker_hz``,
15 Hz: each held for 4 frames at 60 Hz), its ``t_s`` the state's own time.
Messages are stamped ``log_time = start + t_s``, the start the scenario's
``start_utc`` or, under ``--realtime``, the wall clock as the flight starts
(:func:`start_ns`); every field's unit and meaning is in its schema
(``flightsim.fly.rows``, ``maneuvers.io.COLUMN_DOCS``).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import pickle
import select
import struct
import time
from datetime import datetime, timezone
from pathlib import Path

# mcap and zstandard: the writer's imports (maneuvers.io imports them on its first MCAP), loaded
# before it forks so that a flight does not pay for importing them again in every writer
import mcap.data_stream  # noqa: F401
import mcap.records  # noqa: F401
import mcap.well_known  # noqa: F401
import mcap.writer  # noqa: F401
import numpy as np
import tomli_w
import zstandard  # noqa: F401

import maneuvers.io_compiled  # noqa: F401  (the writer's compiled message layout, loaded before the fork too)
from cueing.config import CueingConfig
from cueing.layout import N_OUTPUTS
from cueing.plant import N_OUT as N_PLANT_OUT
from flightsim import interrupts
from flightsim.configio import to_toml
from flightsim.errors import FlightsimError
from flightsim.fly import processes
from flightsim.fly.loop import COMMAND, INTERNAL, N_ROW, PILOT_STATION, PLANT_FEEDBACK, PLANT_TRUTH, Block
from flightsim.fly.rows import OWN_RATE_TOPICS, ROW_SLICES, TOPIC_DOCS, TOPIC_FIELDS
from flightsim.fly.scenario import Scenario, scenario_mapping
from maneuvers.atomic import temp_path
from maneuvers.io import FrameWriter

EXTRA_TOPICS = tuple(TOPIC_FIELDS)  # the row's topics (flightsim.fly.rows), in its order
"""Extra topics with a message per state of their own (at the tanker's rate), not per frame."""
PARTIAL_SUFFIX = ".partial.mcap"
"""An interrupted flight's recording: ``fc1.mcap`` is kept as ``fc1.partial.mcap`` (:func:`partial_path`)."""


def start_ns(sc: Scenario, realtime: bool) -> int:
    """The log time of the flight's t_s = 0, ns since the Unix epoch: the wall clock now under
    ``--realtime``, else the scenario's ``start_utc``."""
    if realtime:
        return time.time_ns()
    when = datetime.fromisoformat(sc.start_utc)
    return int(round(when.timestamp() * 1e6)) * 1000


def partial_path(path: Path) -> Path:
    """Where an interrupted flight keeps its recording for ``path``: ``fc1.mcap`` -> ``fc1.partial.mcap``."""
    return path.with_name(path.name[:-len(path.suffix)] + PARTIAL_SUFFIX)


def tanker_samples(k0: int, m: int, n_sub: int, tk_every: int, tanker_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """The frames of k0..k0+m-1 that hold a tanker state the previous frame did not (their indexes
    in the block) and those states' own times (s): frame k holds the tanker's state after
    i = (k n_sub) // tk_every of its steps (n_sub receiver steps a frame, tk_every a tanker step),
    made at i / tanker_hz."""
    k = np.arange(k0, k0 + m, dtype=np.int64)
    state = k * n_sub // tk_every
    at = np.flatnonzero((k == 0) | (state != (k - 1) * n_sub // tk_every))
    return at, state[at] / tanker_hz
FRAME_TOPICS = ("/aircraft/pilot_station", "/cueing/command", "/cueing/internal", "/plant/feedback", "/plant/truth")
COLUMNS = ("t_s", *PILOT_STATION, *COMMAND, *INTERNAL, *PLANT_FEEDBACK, *PLANT_TRUTH)
"""The frame table's columns (their topics are FRAME_TOPICS'): a block's t_s, station, cueing outputs and
plant outputs side by side."""


EVERY_FRAME_EXTRA = {t: TOPIC_FIELDS[t] for t in EXTRA_TOPICS if t not in OWN_RATE_TOPICS}
OWN_RATE_EXTRA = {t: TOPIC_FIELDS[t] for t in OWN_RATE_TOPICS}


def recording_channels() -> list[tuple[str, list[str], bytes]]:
    """The recording's channels in its order: (topic, fields with ``t_s`` first, JSON Schema), as its
    writer registers them (``maneuvers.io.mcap.channels``)."""
    from maneuvers.io.mcap import channels

    return channels(COLUMNS, {**EVERY_FRAME_EXTRA, **OWN_RATE_EXTRA}, TOPIC_DOCS)


def _metadata(sc: Scenario, cfg: CueingConfig, start: int, realtime: bool) -> dict:
    when = datetime.fromtimestamp(start // 1000 / 1e6, timezone.utc).isoformat().replace("+00:00", "Z")
    return {"config": {"name": cfg.name, "toml": to_toml(cfg)},
            "run": {"plant": cfg.plant.model, "dt_s": repr(1.0 / sc.rates.cueing_hz), "start_utc": when,
                    "start_ns": str(start), "start_from": "the wall clock (--realtime)" if realtime
                    else "the scenario's start_utc"},
            "scenario": {"name": sc.name, "toml": tomli_w.dumps(scenario_mapping(sc))}}


_HEAD = struct.Struct("<4q")
"""A message to the writer: kind, first frame, frames, payload bytes; then the payload."""
_REPLY = struct.Struct("<q")
"""The writer's reply: its bytes, then (kind, value) pickled."""
BLOCK, COMMIT, DISCARD = range(3)
SYNC_FRAMES = 1200
"""The writer hands its files to the disk (fdatasync) once this many frames (20 s at 60 Hz, about 0.8 MB)
are written since it last did and no block waits, so that the fsync of the commit, which the flight's
end waits for, has little left to write."""


class Recorder:
    """The recordings of one flight, a block observer: ``Recorder(sc, configs, paths)``,
    ``flight.run([recorder])``, then :meth:`close`. Files are atomic (written beside
    the target, moved into place by ``close``); a flight of fewer than two frames
    (no frame time) leaves none.

    The files are opened here (so a bad path fails before the flight) and written by
    a writer process forked with them, block by block while the flight flies on (the
    JSON formatting holds the GIL, so a thread would take its time from the flight's).
    A block goes to it as its raw float64 arrays down a pipe (no pickling, no feeder
    thread), written whole with SIGINT and SIGTERM held back (``flightsim.interrupts.held``) so an
    interrupt never leaves half a block in it; the pipe holds at most ``PIPE_BYTES``
    (then the flight waits for the writer). The writer's one reply (the files committed,
    or its error) comes down a second pipe; after it the writer removes the second name
    it gave a file the commit replaced (so the flight does not wait for the old file's
    blocks to be freed) and exits on its own. The writer ignores SIGINT and SIGTERM (the
    flight ends it: the terminal's Ctrl-C reaches both) and, should the flight's
    process die, removes its temporaries and exits."""

    PIPE_BYTES = 1 << 20

    def __init__(self, sc: Scenario, configs: list[CueingConfig], paths: list[Path], realtime: bool = False,
                 start: int | None = None) -> None:
        if len(paths) > 1:
            paths[0].parent.mkdir(exist_ok=True)
        self.paths = paths
        self.n = 0
        self._fd = -1
        # the files are opened here (a bad path fails before the flight), then the writer takes them over;
        # this process keeps its copies only until the writer has them and never writes to them again
        writers: list[FrameWriter] = []
        start = start_ns(sc, realtime) if start is None else start
        try:
            for cfg, p in zip(configs, paths):
                writers.append(FrameWriter(p, COLUMNS, _metadata(sc, cfg, start, realtime), EVERY_FRAME_EXTRA,
                                           compiled=True, own_rate_topics=OWN_RATE_EXTRA, docs=TOPIC_DOCS,
                                           start_ns=start))
                writers[-1].flush()
        except Exception as exc:
            for wr in writers:
                wr.discard()
            raise FlightsimError(str(exc) or type(exc).__name__) from None
        rates = sc.rates
        tanker = (int(round(rates.fdm_hz / rates.cueing_hz)), int(round(rates.fdm_hz / rates.tanker_hz)),
                  rates.tanker_hz)
        self._inline = None
        if not processes.separate():        # one process: each block written as it comes
            self._inline = (len(configs), writers, tanker)
            return
        ctx = multiprocessing.get_context("fork")
        r, w = os.pipe()                    # blocks to the writer
        reply_r, reply_w = os.pipe()        # the writer's one reply
        processes.widen_pipe(w, self.PIPE_BYTES)
        self._proc = ctx.Process(target=_writer, args=(len(configs), writers, r, reply_w, (w, reply_r), tanker),
                                 name="flightsim-recorder", daemon=True)
        try:
            self._proc.start()
        except BaseException:
            os.close(w)
            os.close(reply_r)
            for wr in writers:
                wr.discard()
            raise
        finally:
            os.close(r)
            os.close(reply_w)
        self._fd, self._reply_fd = w, reply_r

    def _replied(self) -> bool:
        """Whether the writer has replied (before a commit: failed) or ended."""
        return bool(select.select([self._reply_fd], [], [], 0)[0])

    def _reply(self):
        """The writer's reply: its result, or its error raised."""
        head = _read(self._reply_fd, _REPLY.size)
        if len(head) < _REPLY.size:
            self._close_pipe()
            self._proc.join()
            raise FlightsimError(f"recording {self.paths[0]}: the writer process ended (exit {self._proc.exitcode})")
        kind, value = pickle.loads(_read(self._reply_fd, _REPLY.unpack(head)[0]))
        if kind == "error":
            self._close_pipe()
            self._proc.join()
            raise FlightsimError(value)
        return value

    def _close_pipe(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            os.close(self._reply_fd)
            self._fd = -1

    def _send(self, kind: int, k0: int, m: int, payload: list) -> None:
        """One message to the writer, written whole (an interrupt lands before or after it, never inside)."""
        try:
            with interrupts.held():
                parts = [memoryview(p).cast("B") for p in payload]
                parts.insert(0, memoryview(_HEAD.pack(kind, k0, m, sum(p.nbytes for p in parts))))
                while parts:                # gathered by the kernel (no joined copy); rarely in more than one go
                    sent = os.writev(self._fd, parts)
                    while parts and sent >= parts[0].nbytes:
                        sent -= parts.pop(0).nbytes
                    if parts:
                        parts[0] = parts[0][sent:]
                self.n += m
        except BrokenPipeError:
            self._reply()                   # the writer's error
            raise FlightsimError(f"recording {self.paths[0]}: the writer process ended") from None

    def __call__(self, block: Block) -> None:
        """Send a block (its arrays' bytes: the flight reuses them) to the writer."""
        if self._inline is not None:
            self._write_inline(block)
            return
        if self._fd < 0:
            return                          # the writer failed, its error raised already
        if self._replied():
            self._reply()                   # the writer failed: its error, now
        self._send(BLOCK, block.k0, len(block.t_s), [np.ascontiguousarray(a) for a in (
            block.t_s, block.station, block.rows, block.cueing, block.plant)])

    def _write_inline(self, block: Block) -> None:
        nc, writers, tanker = self._inline
        if not writers:
            return                          # failed, its error raised already
        try:
            with interrupts.held():         # a block whole, as the writer process takes it
                _write_block(writers, nc, tanker, block.k0, len(block.t_s), block.t_s, block.station, block.rows,
                             block.cueing, block.plant)
                self.n += len(block.t_s)
        except Exception as exc:
            for w in writers:
                w.discard()
            writers.clear()
            raise FlightsimError(str(exc) or type(exc).__name__) from None

    def _close_inline(self, stopped: str, partial: bool) -> list[Path]:
        _, writers, _ = self._inline
        try:
            if self.n < 2 or not writers:
                return []
            meta = {"flight": {"frames": str(self.n), "stopped": stopped, "partial": str(partial).lower()}}
            return [w.commit(meta, to=partial_path(w.path) if partial else w.path) for w in writers]
        finally:
            for w in writers:
                w.discard()             # those not committed (nothing left of those that were)
            writers.clear()

    def close(self, stopped: str = "", partial: bool = False) -> list[Path]:
        """Write what is queued and commit every recording, noting the frames flown and why
        the flight stopped early (none when fewer than two frames were flown); their paths.
        ``partial`` (an interrupted flight): each goes to its :func:`partial_path` instead, so
        that a complete recording of an earlier flight is never replaced by a partial one."""
        if self._inline is not None:
            return self._close_inline(stopped, partial)
        if self._fd < 0 or (not self._proc.is_alive() and not self._replied()):
            self._close_pipe()
            return []
        if self.n < 2:
            self._send(DISCARD, 0, 0, [])
        else:
            self._send(COMMIT, 0, 0, [pickle.dumps(({"flight": {"frames": str(self.n), "stopped": stopped,
                                                                 "partial": str(partial).lower()}}, partial))])
        try:
            paths = [Path(p) for p in self._reply()]
        except BaseException:
            self._close_pipe()
            self._proc.join()
            raise
        self._close_pipe()              # the writer exits on its own (reaped with the next one, or at exit)
        return paths


def _read(fd: int, n: int, parent: int = 0) -> bytes:
    """``n`` bytes from the pipe, fewer if it closes first; should the flight's process
    ``parent`` be gone (checked every second), exits leaving nothing behind."""
    parts = []
    while n:
        if parent and not select.select([fd], [], [], 1.0)[0]:
            if os.getppid() != parent:
                raise SystemExit(1)
            continue
        part = os.read(fd, n)
        if not part:
            break
        parts.append(part)
        n -= len(part)
    return b"".join(parts)


def _second_name(path: Path) -> Path | None:
    """A hard link to the file at ``path`` named as this process's temporary of it (so that, should
    this process die, the next writer to ``path`` removes it); None if there is no such file."""
    link = temp_path(path)
    try:
        os.link(path, link, follow_symlinks=False)
    except OSError:
        return None
    return link


def _answer(fd: int, kind: str, value) -> None:
    data = pickle.dumps((kind, value))
    data = memoryview(_REPLY.pack(len(data)) + data)
    while data:
        data = data[os.write(fd, data):]


def _writer(nc: int, writers: list[FrameWriter], fd: int, reply_fd: int, flight_fds: tuple[int, ...],
            tanker: tuple[int, int, float]) -> None:
    """The writer process: write each block to the files opened for it, commit or discard on request;
    ``tanker``: receiver steps a frame, receiver steps a tanker step, the tanker's rate (Hz)."""
    interrupts.ignore()
    # a batch process: woken by a block, it waits for a free core rather than preempting the flight on its own
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    for f in flight_fds:
        os.close(f)
    parent = os.getppid()
    unsynced = 0
    try:
        while True:
            if unsynced >= SYNC_FRAMES and not select.select([fd], [], [], 0)[0]:
                for w in writers:
                    w.sync()
                unsynced = 0
            head = _read(fd, _HEAD.size, parent)
            if len(head) < _HEAD.size:          # the flight's end of the pipe closed without a commit
                raise SystemExit(1)
            kind, k0, m, size = _HEAD.unpack(head)
            payload = _read(fd, size, parent)
            if len(payload) < size:
                raise SystemExit(1)
            if kind == BLOCK:
                flat = np.frombuffer(payload)
                parts, at = [], 0
                for shape in ((m, 1), (m, len(PILOT_STATION)), (m, N_ROW), (nc, m, N_OUTPUTS), (nc, m, N_PLANT_OUT)):
                    size = int(np.prod(shape))
                    parts.append(flat[at:at + size].reshape(shape))
                    at += size
                _write_block(writers, nc, tanker, k0, m, *parts)
                unsynced += m
            elif kind == COMMIT:
                meta, partial = pickle.loads(payload)
                targets = [partial_path(w.path) if partial else w.path for w in writers]
                # a file the commit replaces keeps a second name until the flight has its reply: the
                # replace then only drops a name, and freeing the old file's blocks is left to this process
                old = [_second_name(p) for p in targets]
                try:
                    _answer(reply_fd, "done", [str(w.commit(meta, to=p)) for w, p in zip(writers, targets)])
                finally:
                    for p in old:
                        if p is not None:
                            p.unlink(missing_ok=True)
                return
            else:
                for w in writers:
                    w.discard()
                _answer(reply_fd, "done", [])
                return
    except BaseException as exc:
        for w in writers:
            w.discard()
        if not isinstance(exc, SystemExit):         # else the flight is gone or has closed the pipe
            with contextlib.suppress(OSError):
                _answer(reply_fd, "error", str(exc) or type(exc).__name__)


def _write_block(writers: list[FrameWriter], nc: int, tanker: tuple[int, int, float], k0: int, m: int,
                 t, station, rows, cueing, plant) -> None:
    """One block of ``m`` frames from frame ``k0`` to each configuration's file."""
    n_sub, tk_every, tanker_hz = tanker
    t, station = np.reshape(t, (m, 1)), np.reshape(station, (m, len(PILOT_STATION)))
    extra = {topic: rows[:, ROW_SLICES[topic]] for topic in EXTRA_TOPICS if topic not in OWN_RATE_TOPICS}
    at, t_tanker = tanker_samples(k0, m, n_sub, tk_every, tanker_hz)
    own = {"/tanker/state": (t_tanker, rows[at, ROW_SLICES["/tanker/state"]])}
    for i, w in enumerate(writers):
        # COLUMNS: t_s, station, cueing outputs, plant outputs
        w.write_rows(np.concatenate([t, station, cueing[i], plant[i]], axis=1), extra, own)


def fly_recorded(flight, paths: list[Path], observers=(), start: int | None = None, **run) -> tuple:
    """Fly ``flight`` recording to ``paths`` (one per configuration): (record, files written).
    A flight that runs to its end or stops (diverges) is recorded at ``paths``; one that is
    interrupted, or fails, keeps what it flew at their :func:`partial_path`. ``observers`` get
    every block after the recorder; ``start``: the recording's :func:`start_ns` (default: its own)."""
    recorder = Recorder(flight.sc, flight.configs, paths, realtime=run.get("realtime", False), start=start)
    try:
        rec = flight.run([recorder, *observers], **run)
    except BaseException as exc:
        recorder.close(f"failed: {exc}", partial=True)
        raise
    return rec, recorder.close(rec.stopped, partial=rec.interrupt is not None)
