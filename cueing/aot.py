"""The chunk drivers of ``cueing.batch``, run without loading numba when they can be.

A small run (at most ``LANES`` configurations: one block, which ``cueing.batch``
always runs serially), and a sweep's block that ``cueing.batch`` runs serially
(``run_closed_loop_recording``), go to the serial drivers compiled at install time
(``cueing.aot_build``: the same numba source, compiled ahead of time into
``cueing._aot_drivers``), which need numpy alone: a one-configuration replay
then skips numba's import and cache loading (about 1.3 s of a 2.6 s replay).
Everything else, and a small run whenever the compiled module is missing (no
C compiler at install), stale (a source edited since: its hash differs) or
refused (``FLIGHTSIM_JIT=1``), goes to ``cueing.batch`` and the JIT. Both
routes compute the same frames bit for bit.

Signatures as in ``cueing.batch``. A serial call runs on the calling thread's
block workspace (:func:`workspace`, made once and reused by both routes), so
a caller stepping frame by frame allocates nothing.
"""

from __future__ import annotations

import importlib
import os
import threading

import numpy as np

from cueing.layout import LANES, N_STATE
from cueing.plant.layout import BLOCK_LEN, N_OUT

_UNSET = object()
_compiled = _UNSET


def status() -> str:
    """'compiled', or why the JIT is used: 'missing', 'stale' or 'disabled' (``FLIGHTSIM_JIT=1``)."""
    if os.environ.get("FLIGHTSIM_JIT", "") not in ("", "0"):
        return "disabled"
    from cueing import source_digest
    from cueing.aot_build import MODULE, digest_int

    try:
        mod = importlib.import_module(f"cueing.{MODULE}")
    except ImportError:
        return "missing"
    return "compiled" if mod.source_digest() == digest_int(source_digest()) else "stale"


def compiled():
    """The compiled drivers' module when it is current, else None (decided once per process)."""
    global _compiled
    if _compiled is _UNSET:
        from cueing.aot_build import MODULE

        _compiled = importlib.import_module(f"cueing.{MODULE}") if status() == "compiled" else None
    return _compiled


_threads = threading.local()  # each thread's block workspace, made on first use


def workspace() -> np.ndarray:
    """The calling thread's block workspace (``cueing.plant.layout.BLOCK_LEN`` float64), reused by every serial call."""
    w = getattr(_threads, "w", None)
    if w is None:
        w = _threads.w = np.zeros(BLOCK_LEN)
    return w


def _fits(*arrays) -> bool:
    return all(a.dtype == np.float64 and a.flags.c_contiguous for a in arrays)


def run_open_loop_chunk(P, S, inputs, out, k0):
    """``cueing.batch.run_open_loop_chunk``, compiled ahead of time for up to ``LANES`` rows."""
    mod = compiled() if P.shape[0] <= LANES else None
    if mod is not None and _fits(P, S, inputs, out):
        mod.open_loop(P, S, inputs, out, int(k0), workspace())
    else:
        from cueing.batch import run_open_loop_chunk as jit

        jit(P, S, inputs, out, k0)


def run_closed_loop_chunk(P, PP, S, PS, Y, inputs, out, fb, metrics, k0):
    """``cueing.batch.run_closed_loop_chunk``, compiled ahead of time for up to ``LANES`` rows."""
    mod = compiled() if P.shape[0] <= LANES else None
    if mod is not None and _fits(P, PP, S, PS, Y, inputs, out, fb, metrics):
        mod.closed_loop(P, PP, S, PS, Y, inputs, out, fb, metrics, int(k0), workspace())
    else:
        from cueing.batch import run_closed_loop_chunk as jit

        jit(P, PP, S, PS, Y, inputs, out, fb, metrics, k0)


def run_closed_loop_record(P, PP, S, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
                           frames_at_bounds) -> bool:
    """``cueing.batch``'s serial recording driver (a sweep's block), compiled ahead of time; True when it ran.

    A numba.pycc export holds the GIL, so it runs on the main thread only: other threads (a Dask
    worker's, running tasks side by side) keep the JIT's, which releases it. False also when the
    module is missing or stale or an array is not C-contiguous of the driver's dtype."""
    mod = compiled()
    if mod is None or threading.current_thread() is not threading.main_thread():
        return False
    offsets = (out_at, fb_at, lim_out_at, lim_fb_at)
    if not (_fits(P, PP, S, PS, Y, inputs, out, fb, lo, hi, frames_at_bounds)
            and all(a.dtype == np.int64 and a.flags.c_contiguous for a in offsets)):
        return False
    mod.closed_loop_record(P, PP, S, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
                           frames_at_bounds)
    return True


def closed_loop_state(n: int, PS0: np.ndarray, n_state: int = N_STATE):
    """(S, PS, Y) for ``n`` rows starting a closed-loop replay at k0 == 0 (``cueing.batch`` re-exports
    it); ``n_state``: the algorithm's state slots (the thesis core's by default)."""
    return np.zeros((n, n_state)), np.tile(np.asarray(PS0, dtype=np.float64), (n, 1)), np.zeros((n, N_OUT))
