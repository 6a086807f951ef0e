"""N configurations in lockstep: the thesis core's frame drivers, from the one factory.

The drivers cut the N configurations into blocks of ``LANES`` and run each
block's frames in order on one block workspace (``cueing.layout``: structure
of arrays, the loop over configurations innermost and contiguous), blocks in
parallel (numba prange), each on a workspace of its own; a serial call reuses
the calling thread's (``cueing.aot.workspace``), so a caller stepping frame by
frame (the fly loop under ``--realtime``) allocates nothing. Every
configuration computes the same operations whatever block or lane it lands
in, so configuration i of a batch computes exactly what a single run of it
computes (tests assert equality to the bit).

Closed loop, frame k (``closed_loop_frame``, shared with ``cueing.analysis``):
the core reads the plant's sensors at t_k, commands, and the plant holds the
command over [t_k, t_k+1) (zero-order hold). The drivers are those of
``THESIS_LOOP`` (``cueing.systems``), made by ``cueing.drivers.make_drivers``.
"""

from __future__ import annotations

import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
import numba as nb
import numpy as np

from cueing.aot import closed_loop_state, run_closed_loop_record, workspace  # noqa: F401  (closed_loop_state: re-exported)
from cueing.core import THESIS
from cueing.drivers import RECORD_FRAMES  # noqa: F401  (re-exported)
from cueing.layout import LANES, METRIC_NAMES, N_METRICS, N_STATE  # noqa: F401  (METRIC_NAMES, N_METRICS re-exported)
from cueing.observers import FIDELITY  # noqa: F401  (registers the fidelity sums)
from cueing.plant.kernel import MOTION_BASE, WY
from cueing.systems import ClosedLoop, drivers


THESIS_LOOP = ClosedLoop(THESIS, MOTION_BASE)
"""The thesis core flying the motion base, observed by the fidelity sums: the loop of every replay
of the thesis core (and the default ``loop`` of the drivers below)."""
_LOOPS = {THESIS.name: THESIS_LOOP}


def kernel_loop(alg) -> ClosedLoop:
    """The loop of kernel algorithm ``alg`` (``cueing.systems.Algorithm``) with the motion base and the
    fidelity sums, made once per algorithm: ``THESIS_LOOP`` for the thesis core."""
    loop = _LOOPS.get(alg.name)
    if loop is None:
        loop = _LOOPS[alg.name] = ClosedLoop(alg, MOTION_BASE)
    return loop
_D = drivers(THESIS_LOOP)
closed_loop_frame = _D.closed_loop_frame  # (w, n, PP, PS, Y, i0, a_in, k), shared with cueing.analysis
_open_loop_par, _open_loop_ser = _D.open_loop_par, _D.open_loop_ser
_closed_loop_ser, _closed_loop_record_ser = _D.closed_loop_ser, _D.record_ser  # what cueing.aot_build exports
_step_rows = _D.step_rows


# below this many config-frames a call runs serially (no thread hand-off: measured
# 8 ms against 1.1 ms for one configuration on a busy two-core machine)
PARALLEL_MIN_CONFIG_FRAMES = 200_000


def _parallel(n: int, t: int) -> bool:
    return n > LANES and n * t >= PARALLEL_MIN_CONFIG_FRAMES


def run_open_loop_chunk(P, S, inputs, out, k0):
    """Frames k0 .. k0 + T - 1 of an open-loop replay: ``inputs`` (T, 9: the five
    aircraft inputs and the four measured feedback signals, layout ``INPUTS``)
    through every row of P (N, N_PARAMS), state S (N, N_STATE) updated in
    place (reset from the chunk's first frame at k0 == 0); ``out`` (N, T,
    N_OUTPUTS) is written when its T matches."""
    if _parallel(P.shape[0], inputs.shape[0]):
        _open_loop_par(P, S, inputs, out, k0)
    else:
        _open_loop_ser(P, S, inputs, out, k0, workspace())


def run_closed_loop_chunk(P, PP, S, PS, Y, inputs, out, fb, metrics, k0, loop=THESIS_LOOP):
    """Frames k0 .. k0 + T - 1 of a closed-loop replay of aircraft inputs (T, 5).

    PP (N or 1, plant params); S (N, N_STATE) core state; PS (N, plant state);
    Y (N, plant outputs) the plant's last output (the sensors the next frame
    reads); ``metrics`` (N, N_METRICS) fidelity sums. At k0 == 0 PS must hold
    the plant's initial state: Y is written from it, the metrics are zeroed and
    S is reset from the first frame; later chunks continue from S, PS, Y and
    accumulate into ``metrics``. ``out`` (N, T, N_OUTPUTS) and ``fb`` (N, T,
    plant outputs) are written when their T matches, else (T = 0) only the metrics.
    """
    d = _D if loop is THESIS_LOOP else drivers(loop)
    if _parallel(P.shape[0], inputs.shape[0]):
        d.closed_loop_par(P, PP, S, PS, Y, inputs, out, fb, metrics, k0)
    else:
        d.closed_loop_ser(P, PP, S, PS, Y, inputs, out, fb, metrics, k0, workspace())


def run_open_loop(P, inputs, out):
    """Replay a whole history open loop: ``inputs`` (T, 9), ``out`` (N, T, N_OUTPUTS)."""
    run_open_loop_chunk(P, np.zeros((P.shape[0], N_STATE)), inputs, out, 0)


def run_closed_loop(P, PP, PS0, inputs, out, fb, metrics, loop=THESIS_LOOP):
    """Replay a whole history closed loop, every row's plant starting at PS0;
    ``out``/``fb`` of T = 0 record only ``metrics``; ``loop``: a kernel algorithm's (``kernel_loop``)."""
    S, PS, Y = closed_loop_state(P.shape[0], PS0, loop.algorithm.state.size)
    run_closed_loop_chunk(P, PP, S, PS, Y, inputs, out, fb, metrics, 0, loop)


def step_batch(P, S, U_rows, out):
    """The live driver: one frame of every row, inputs U (N, 9), outputs (N, N_OUTPUTS).
    Allocates nothing (the workspace is the calling thread's, reused)."""
    _step_rows(P, S, U_rows, out, False, workspace())


def reset_batch(P, S, U_rows):
    """Reset every row with its first frame's inputs U (N, 9)."""
    _step_rows(P, S, U_rows, np.zeros((P.shape[0], 0)), True, workspace())


# ---------------------------------------------------------------- recording chosen columns


def record_offsets(core_names, plant_names, loop=THESIS_LOOP) -> tuple[np.ndarray, np.ndarray]:
    """Block-workspace offsets (lane 0) of the algorithm's outputs ``core_names`` (``OUTPUT_NAMES``)
    and plant outputs ``plant_names`` (the plant's ``N_OUT``, in its order by index), for
    :func:`run_closed_loop_recording` of ``loop``."""
    core = [loop.algorithm.at("outputs", name) for name in core_names]
    plant = [WY + c * LANES for c in plant_names]
    return np.array(core, dtype=np.int64), np.array(plant, dtype=np.int64)


def run_closed_loop_recording(P, PP, PS0, inputs, out_at, out, fb_at, fb, parallel=None, bounds=None,
                              loop=THESIS_LOOP):
    """:func:`run_closed_loop` of a whole history recording chosen columns only, time-contiguous:
    ``out`` (len(out_at), N, T) the core outputs at workspace offsets ``out_at``, ``fb``
    (len(fb_at), N, T) the plant outputs at ``fb_at`` (:func:`record_offsets`), each
    bit-identical to that column of run_closed_loop's ``out``/``fb``: only the columns asked
    for are written, each configuration's column contiguous in time (what ``flightsim.metrics`` reads).

    ``bounds``: optionally ``(lim_out_at, lim_fb_at, lo, hi, frames_at_bounds)``, offsets of
    further core and plant outputs (not recorded), their bounds lo/hi (one row per offset,
    core ones first; one column per configuration) and an (N,) float64 array that receives
    each configuration's count of frames in which any of them is at or beyond a bound (the
    columns as ``out``/``fb`` would hold them; ``limit_time_frac`` without recording them).

    ``parallel``: None decides by size (as the other drivers) and runs serially when numba has
    one thread (a sweep's worker process), False runs on this thread alone. A serial run on the
    main thread takes the driver compiled at install (``cueing.aot``: no JIT compile on a first
    sweep; it holds the GIL); elsewhere both release the GIL: threads of one process run blocks
    side by side (serially each: numba's default threading layer takes one parallel call at a time)."""
    n, t = P.shape[0], inputs.shape[0]
    if out.shape != (out_at.shape[0], n, t) or fb.shape != (fb_at.shape[0], n, t):
        raise ValueError("run_closed_loop_recording: out/fb must be (columns, configurations, frames)")
    if bounds is None:
        none = np.zeros(0, dtype=np.int64)
        bounds = (none, none, np.zeros((0, n)), np.zeros((0, n)), np.zeros(n))
    lim_out_at, lim_fb_at, lo, hi, frames_at_bounds = bounds
    m = lim_out_at.shape[0] + lim_fb_at.shape[0]
    if lo.shape != (m, n) or hi.shape != (m, n) or frames_at_bounds.shape != (n,):
        raise ValueError("run_closed_loop_recording: bounds must be (offsets, offsets, lo, hi) with lo/hi "
                         "(offsets, configurations) and a count per configuration")
    frames_at_bounds[:] = 0.0
    S, PS, Y = closed_loop_state(n, PS0, loop.algorithm.state.size)
    par = (_parallel(n, t) and nb.get_num_threads() > 1) if parallel is None else parallel
    args = (P, PP, S, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi, frames_at_bounds)
    d = _D if loop is THESIS_LOOP else drivers(loop)
    if par:
        d.record_par(*args)
    elif loop is not THESIS_LOOP or not run_closed_loop_record(*args):  # the thesis core's compiled at install
        d.record_ser(*args)
