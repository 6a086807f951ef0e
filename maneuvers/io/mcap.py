"""MCAP frame tables: the topics and their documented schemas, the bulk writer and the reader."""

from __future__ import annotations

import io
import json
import math
import struct
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import orjson

from maneuvers.errors import HistoryError
from maneuvers.frames import COMMAND_COLUMNS, FEEDBACK_COLUMNS, INPUT_COLUMNS, TRUTH_COLUMNS
from maneuvers.io.spool import _MCAP_MAGIC, _check_required, _looks_like_text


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
        "title": schema_name(topic),
        "description": text,
        "type": "object",
        "properties": props,
        "required": names,
    }).encode()


def channels(names, extra: Mapping[str, tuple[str, ...]], docs: Mapping) -> list[tuple[str, list[str], bytes]]:
    """The channels of a frame table of columns ``names`` with the further topics ``extra`` (topic: fields),
    in the file's order: (topic, its fields, ``t_s`` first, its JSON Schema). The one layout the writer
    registers and a live view (``flightsim.live``) advertises."""
    groups: dict[str, list[str]] = {topic: [] for topic in TOPICS}
    for name in names:
        if name != "t_s":
            groups[_topic_of(name)].append(name)
    table = [(t, c) for t, c in groups.items() if c or t == "/aircraft/pilot_station"]
    return [(t, ["t_s", *c], _schema(t, ["t_s", *c], docs.get(t))) for t, c in (*table, *extra.items())]


def schema_name(topic: str) -> str:
    """A topic's schema name: ``/cueing/command`` -> ``flightsim.cueing.command``."""
    return f"flightsim{topic.replace('/', '.')}"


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

        self.writer = _McapFile(file, library="flightsim maneuvers")
        for name, record in metadata.items():
            self.writer.add_metadata(name, record)
        self.writer.add_metadata(TABLE_RECORD, {"columns": json.dumps(list(names)), "version": "1",
                                                "start_ns": str(start_ns)})
        self.it = names.index("t_s")
        self.start_ns = start_ns
        # every channel's columns, as indexes into the table's columns followed by the extra topics'
        at = len(names)
        chans, order = [], []
        for topic, chan, schema in channels(names, extra, docs):
            chans.append((self._channel(topic, schema), chan))
            if topic not in extra:
                order += [names.index(c) for c in chan]
            else:
                order += [self.it, *range(at, at + len(chan) - 1)]
                at += len(chan) - 1
        self.messages: _Messages = messages_of(chans)
        self.order = np.array(order, dtype=np.intp)
        # a topic at its own rate: a channel with its own message layout and count
        self.own_rate = [messages_of([(self._channel(topic, schema), chan)])
                         for topic, chan, schema in channels((), own_rate, docs) if topic in own_rate]
        self.own_count = [0] * len(self.own_rate)

    def _channel(self, topic: str, schema: bytes) -> int:
        from mcap.well_known import MessageEncoding, SchemaEncoding

        sid = self.writer.register_schema(schema_name(topic), SchemaEncoding.JSONSchema, schema)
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
    nine topics at 60 Hz cost more than the flight that makes them (measured in
    the recorder's own process, ``bench/recorder_writer.py``: for fc1's 120 s,
    flown in 0.53 s, the writer process takes 0.54 s of CPU with ``Writer``,
    0.14 s with this; the recorded flight 1.40 s against 0.71 s).  Here a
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

    @classmethod
    def resumed(cls, stream, summary) -> _McapFile:
        """A file whose data section (everything before its DataEnd) ``stream`` holds already, its
        ``summary`` (mcap's) carried on, to add records to and :meth:`finish` again."""
        from mcap.data_stream import RecordBuilder

        self = cls.__new__(cls)
        self.stream, self.rb = stream, RecordBuilder()
        self.schemas = [summary.schemas[i] for i in sorted(summary.schemas)]
        self.channels = [summary.channels[i] for i in sorted(summary.channels)]
        self.chunk_indexes, self.metadata_indexes = list(summary.chunk_indexes), list(summary.metadata_indexes)
        st = summary.statistics
        self.counts = dict(st.channel_message_counts)
        self.start_ns, self.end_ns, self.n_messages = st.message_start_time, st.message_end_time, st.message_count
        return self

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


def append_metadata(raw: bytes, stream, records: Mapping[str, Mapping[str, str]]) -> None:
    """Write to ``stream`` the MCAP file ``raw`` (one this module wrote) with the metadata ``records``
    (name: record) added: its data section copied byte for byte, the records after it, the summary
    made anew. A record of the same name already there stays; readers take the last."""
    from mcap.opcode import Opcode
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(raw)).get_summary()
    footer = len(raw) - 8 - 29                          # the Footer record: opcode, length, three fields, magic
    data_end = struct.unpack_from("<Q", raw, footer + 9)[0] - 13    # summary_start less the DataEnd record
    if summary is None or summary.statistics is None or data_end < 8 or raw[data_end] != Opcode.DATA_END:
        raise ValueError("has no summary section to add to (not written by flightsim)")
    stream.write(raw[:data_end])
    f = _McapFile.resumed(stream, summary)
    for name, record in records.items():
        f.add_metadata(name, dict(record))
    f.finish()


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
