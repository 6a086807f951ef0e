"""Frame-table files: CSV and MCAP readers and writers, whole or in chunks.

By format: :mod:`.csv`, :mod:`.mcap`; :mod:`.spool` the stream and the checks both share;
:mod:`.files` the reader and writer that choose the format by suffix.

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

from maneuvers.io.csv import _csv_bytes
from maneuvers.io.files import ENCODE_FRAMES, FrameWriter, open_history, read_history, write_frames
from maneuvers.io.mcap import (COLUMN_DOCS, LEGACY_TOPICS, PROFILE, TABLE_RECORD, TOPIC_DOCS, TOPICS, ZSTD_LEVEL,
                               _McapFile, describe)
from maneuvers.io.spool import CHUNK_FRAMES, REL_TOL_DT, HistoryStream

__all__ = ["CHUNK_FRAMES", "COLUMN_DOCS", "ENCODE_FRAMES", "LEGACY_TOPICS", "PROFILE", "REL_TOL_DT", "TABLE_RECORD",
           "TOPICS", "TOPIC_DOCS", "ZSTD_LEVEL", "FrameWriter", "HistoryStream", "describe", "open_history",
           "read_history", "write_frames", "_McapFile", "_csv_bytes"]
