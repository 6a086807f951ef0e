"""MCAP Message records of :mod:`maneuvers.io` laid out in one compiled pass (numba).

The bytes are those of ``maneuvers.io.mcap._Messages.records`` (split orjson's
numbers into objects, fill a slot list, one ``%``; about 60 % of a flight
recording's formatting), in a third of its time: one pass over orjson's text
copies each number and the JSON fragment after it, leaving each record's header
to a numpy scatter once its message's length is known. A flight's recorder
uses it (``FrameWriter(..., compiled=True)``) so its writer keeps well ahead of
the flight; other writers keep the pure-Python records, so that a replay does
not import numba at start-up. Importing this module loads the kernel (from
numba's cache after the first time).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from maneuvers.io.mcap import _MESSAGE_HEADER, _Messages, _numbers

_COMMA, _CLOSE = ord(","), ord("]")


@nb.njit(cache=True, boundscheck=False)
def _put(out, at, rows):
    """Row ``k`` of ``rows`` into ``out`` at ``at[k]``."""
    for k in range(rows.shape[0]):
        o = at[k]
        for b in range(rows.shape[1]):
            out[o + b] = rows[k, b]


@nb.njit(cache=True, boundscheck=False)
def _lay_out(text, n_f, is_head, frag, frag_at, head_len, out, at, size):
    """``n_f`` frames of message records into ``out``: per slot of a frame its header gap
    (``is_head``, ``head_len`` bytes; its offset into ``at``) or the next number of
    ``text`` (orjson's ``[a,b,...]``), then the slot's fragment ``frag[frag_at[s]:frag_at[s + 1]]``;
    each message's bytes into ``size``. Returns the bytes written."""
    n_slots = is_head.shape[0]
    i, o, m, start = 1, 0, -1, 0
    for _ in range(n_f):
        for s in range(n_slots):
            if is_head[s]:
                if m >= 0:
                    size[m] = o - start
                m += 1
                at[m] = o
                o += head_len
                start = o
            else:
                c = text[i]
                while c != _COMMA and c != _CLOSE:
                    out[o] = c
                    o += 1
                    i += 1
                    c = text[i]
                i += 1
            for b in range(frag_at[s], frag_at[s + 1]):
                out[o] = frag[b]
                o += 1
    size[m] = o - start
    return o


class CompiledMessages(_Messages):
    """:class:`maneuvers.io._Messages` with :meth:`records` in one compiled pass, into a buffer
    reused from chunk to chunk (the records it returns hold until the next call)."""

    def __init__(self, channels: list[tuple[int, list[str]]]):
        super().__init__(channels)
        self._is_head = np.zeros(self.stride, dtype=np.uint8)
        self._is_head[self.head_slots] = 1
        self._frag = np.frombuffer(b"".join(self.fragments), dtype=np.uint8).copy()
        self._frag_at = np.cumsum([0, *map(len, self.fragments)]).astype(np.int64)
        self._out = np.empty(0, dtype=np.uint8)

    def records(self, log_ns: np.ndarray, first_seq: int, values: np.ndarray) -> tuple[memoryview, np.ndarray]:
        n_f, w = len(log_ns), _MESSAGE_HEADER.itemsize
        text = np.frombuffer(_numbers(values), dtype=np.uint8)
        bound = len(text) + n_f * (len(self._frag) + w * self.n)
        if len(self._out) < bound:
            self._out = np.empty(bound, dtype=np.uint8)
        at = np.empty(n_f * self.n, dtype=np.int64)
        size = np.empty(n_f * self.n, dtype=np.int64)
        end = _lay_out(text, n_f, self._is_head, self._frag, self._frag_at, w, self._out, at, size)
        _put(self._out, at, self.headers(log_ns, first_seq, size).view(np.uint8).reshape(-1, w))
        return memoryview(self._out[:end]), size


CompiledMessages([(1, ["t_s"])]).records(np.zeros(1, dtype=np.int64), 0, np.zeros((1, 1)))   # load the kernel now
