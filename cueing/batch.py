"""N configurations in lockstep: frame drivers around ``core_frame``.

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
command over [t_k, t_k+1) (zero-order hold).
"""

from __future__ import annotations

import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
import numba as nb
import numpy as np

from cueing.aot import closed_loop_state, run_closed_loop_record, workspace  # noqa: F401  (closed_loop_state: re-exported)
from cueing.constants import G_FPS2
from cueing.core import KERNEL, block_clear, core_frame, core_load, core_outputs, core_reset, core_store, new_block
from cueing.layout import LANES, METRIC_NAMES, N_AIRCRAFT_INPUTS, N_INPUTS, N_METRICS, N_STATE, M, O, P, U  # noqa: F401
from cueing.plant import N_OUT as N_PLANT_OUT
from cueing.plant import (OUT_ACCEL_MEAS_V, OUT_AZ_CAB_FPS2, OUT_PHI_MEAS_DEG, OUT_PSI_MEAS_DEG,
                          OUT_THETA_MEAS_DEG, plant_output)
from cueing.plant.kernel import WY, plant_block_load, plant_block_step, plant_block_store


@nb.njit(**KERNEL)
def _loop_frame(w, n, a_in, k, nmax, noise):
    """Frame k of lanes 0 .. n-1 with their plants in the block workspace: the
    core reads the aircraft inputs ``a_in`` (5) and the plants' sensors
    (``WY``), is reset at k == 0, commands; the fidelity sums ``M`` take the
    frame; each plant then holds the command for one frame and writes sample
    k + 1 to ``WY``. One loop over the lanes per stage."""
    for c in range(N_AIRCRAFT_INPUTS):
        v = a_in[c]
        for i in range(n):
            w[U[0] + c * LANES + i] = v
    for i in range(n):
        w[U.theta_meas_deg + i] = w[WY + OUT_THETA_MEAS_DEG * LANES + i]
        w[U.phi_meas_deg + i] = w[WY + OUT_PHI_MEAS_DEG * LANES + i]
        w[U.psi_meas_deg + i] = w[WY + OUT_PSI_MEAS_DEG * LANES + i]
        w[U.accel_meas_v + i] = w[WY + OUT_ACCEL_MEAS_V * LANES + i]
    if k == 0:
        core_reset(w, n)
    core_frame(w, n)
    for i in range(n):
        xa = w[U.az_fps2 + i] + G_FPS2
        ya = w[WY + OUT_AZ_CAB_FPS2 * LANES + i] + G_FPS2
        th = w[O.theta_cmd_deg + i]
        w[M.n + i] += 1.0
        w[M.sum_x + i] += xa
        w[M.sum_y + i] += ya
        w[M.sum_xx + i] += xa * xa
        w[M.sum_yy + i] += ya * ya
        w[M.sum_xy + i] += xa * ya
        big = w[M.max_abs_theta_cmd_deg + i]
        w[M.max_abs_theta_cmd_deg + i] = abs(th) if abs(th) > big else big
        w[M.sum_theta_cmd_sq + i] += th * th
        clamped = (th <= w[P.pitch_min_deg + i]) | (th >= w[P.pitch_max_deg + i])
        w[M.frames_pitch_clamped + i] += 1.0 if clamped else 0.0
        w[M.frames_fault + i] += w[O.fault + i]
    plant_block_step(w, n, O.pitch_cmd_v, O.roll_cmd_v, O.yaw_cmd_v, k, nmax, noise)


@nb.njit(**KERNEL)
def _plant_outputs_load(w, Y, i0, n):
    for i in range(n):
        for c in range(N_PLANT_OUT):
            w[WY + c * LANES + i] = Y[i0 + i, c]


@nb.njit(**KERNEL)
def _plant_outputs_store(w, Y, i0, n):
    for i in range(n):
        for c in range(N_PLANT_OUT):
            Y[i0 + i, c] = w[WY + c * LANES + i]


@nb.njit(**KERNEL)
def closed_loop_frame(w, n, PP, PS, Y, i0, a_in, k):
    """Frame k of lanes 0 .. n-1 (configurations i0 ..) with their plants in the loop.

    The core reads the aircraft inputs ``a_in`` (5) and each plant's sensors
    ``Y[i0 + i]``, is reset at k == 0, commands; the fidelity sums ``M`` take
    the frame; each plant (params ``PP`` row i0 + i, or row 0 for all when
    PP has one row; state ``PS[i0 + i]``) then holds the command for one
    frame and overwrites ``Y[i0 + i]`` with sample k + 1. The frame the block
    drivers run (``_loop_frame``), with the plants loaded from and stored to
    their rows around it.
    """
    nmax, noise = plant_block_load(w, PP, PS, i0, n)
    _plant_outputs_load(w, Y, i0, n)
    _loop_frame(w, n, a_in, k, nmax, noise)
    plant_block_store(w, PS, i0, n)
    _plant_outputs_store(w, Y, i0, n)


@nb.njit(**KERNEL)
def _open_loop_block(P_rows, S_rows, inputs, out, k0, i0, n, w):
    block_clear(w, n)
    core_load(w, P_rows, S_rows, i0, n)
    record = out.shape[1] == inputs.shape[0]
    for kk in range(inputs.shape[0]):
        for c in range(N_INPUTS):
            v = inputs[kk, c]
            for i in range(n):
                w[U[0] + c * LANES + i] = v
        if k0 + kk == 0:
            core_reset(w, n)
        core_frame(w, n)
        if record:
            for i in range(n):
                core_outputs(w, i, out[i0 + i, kk])
    core_store(w, S_rows, i0, n)


@nb.njit(**KERNEL)
def _closed_loop_block(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, i0, n, w):
    block_clear(w, n)
    core_load(w, P_rows, S_rows, i0, n)
    for i in range(n):
        if k0 == 0:
            metrics[i0 + i, :] = 0.0
            plant_output(PP[i0 + i] if PP.shape[0] > 1 else PP[0], PS[i0 + i], 0, Y[i0 + i])
        for c in range(N_METRICS):
            w[M[0] + c * LANES + i] = metrics[i0 + i, c]
    nmax, noise = plant_block_load(w, PP, PS, i0, n)
    _plant_outputs_load(w, Y, i0, n)
    record = out.shape[1] == inputs.shape[0]
    for kk in range(inputs.shape[0]):
        if record:
            for i in range(n):
                for c in range(N_PLANT_OUT):
                    fb[i0 + i, kk, c] = w[WY + c * LANES + i]
        _loop_frame(w, n, inputs[kk], k0 + kk, nmax, noise)
        if record:
            for i in range(n):
                core_outputs(w, i, out[i0 + i, kk])
    core_store(w, S_rows, i0, n)
    plant_block_store(w, PS, i0, n)
    _plant_outputs_store(w, Y, i0, n)
    for i in range(n):
        for c in range(N_METRICS):
            metrics[i0 + i, c] = w[M[0] + c * LANES + i]


# below this many config-frames a call runs serially (no thread hand-off: measured
# 8 ms against 1.1 ms for one configuration on a busy two-core machine)
PARALLEL_MIN_CONFIG_FRAMES = 200_000


def _parallel(n: int, t: int) -> bool:
    return n > LANES and n * t >= PARALLEL_MIN_CONFIG_FRAMES


@nb.njit(parallel=True, **KERNEL)
def _open_loop_par(P_rows, S_rows, inputs, out, k0):
    n = P_rows.shape[0]
    for b in nb.prange((n + LANES - 1) // LANES):
        _open_loop_block(P_rows, S_rows, inputs, out, k0, b * LANES, min(LANES, n - b * LANES), new_block())


@nb.njit(**KERNEL)
def _open_loop_ser(P_rows, S_rows, inputs, out, k0, w):
    n = P_rows.shape[0]
    for b in range((n + LANES - 1) // LANES):
        _open_loop_block(P_rows, S_rows, inputs, out, k0, b * LANES, min(LANES, n - b * LANES), w)


@nb.njit(parallel=True, **KERNEL)
def _closed_loop_par(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0):
    n = P_rows.shape[0]
    for b in nb.prange((n + LANES - 1) // LANES):
        _closed_loop_block(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, b * LANES,
                           min(LANES, n - b * LANES), new_block())


@nb.njit(**KERNEL)
def _closed_loop_ser(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, w):
    n = P_rows.shape[0]
    for b in range((n + LANES - 1) // LANES):
        _closed_loop_block(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, b * LANES,
                           min(LANES, n - b * LANES), w)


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


def run_closed_loop_chunk(P, PP, S, PS, Y, inputs, out, fb, metrics, k0):
    """Frames k0 .. k0 + T - 1 of a closed-loop replay of aircraft inputs (T, 5).

    PP (N or 1, plant params); S (N, N_STATE) core state; PS (N, plant state);
    Y (N, plant outputs) the plant's last output (the sensors the next frame
    reads); ``metrics`` (N, N_METRICS) fidelity sums. At k0 == 0 PS must hold
    the plant's initial state: Y is written from it, the metrics are zeroed and
    S is reset from the first frame; later chunks continue from S, PS, Y and
    accumulate into ``metrics``. ``out`` (N, T, N_OUTPUTS) and ``fb`` (N, T,
    plant outputs) are written when their T matches, else (T = 0) only the metrics.
    """
    if _parallel(P.shape[0], inputs.shape[0]):
        _closed_loop_par(P, PP, S, PS, Y, inputs, out, fb, metrics, k0)
    else:
        _closed_loop_ser(P, PP, S, PS, Y, inputs, out, fb, metrics, k0, workspace())


def run_open_loop(P, inputs, out):
    """Replay a whole history open loop: ``inputs`` (T, 9), ``out`` (N, T, N_OUTPUTS)."""
    run_open_loop_chunk(P, np.zeros((P.shape[0], N_STATE)), inputs, out, 0)


def run_closed_loop(P, PP, PS0, inputs, out, fb, metrics):
    """Replay a whole history closed loop, every row's plant starting at PS0;
    ``out``/``fb`` of T = 0 record only ``metrics``."""
    S, PS, Y = closed_loop_state(P.shape[0], PS0)
    run_closed_loop_chunk(P, PP, S, PS, Y, inputs, out, fb, metrics, 0)


@nb.njit(**KERNEL)
def _step_rows(P_rows, S_rows, U_rows, out, reset, w):
    n_all = P_rows.shape[0]
    for i0 in range(0, n_all, LANES):
        n = min(LANES, n_all - i0)
        core_load(w, P_rows, S_rows, i0, n)
        for i in range(n):
            for c in range(N_INPUTS):
                w[U[0] + c * LANES + i] = U_rows[i0 + i, c]
        if reset:
            core_reset(w, n)
        else:
            core_frame(w, n)
            for i in range(n):
                core_outputs(w, i, out[i0 + i])
        core_store(w, S_rows, i0, n)


def step_batch(P, S, U_rows, out):
    """The live driver: one frame of every row, inputs U (N, 9), outputs (N, N_OUTPUTS).
    Allocates nothing (the workspace is the calling thread's, reused)."""
    _step_rows(P, S, U_rows, out, False, workspace())


def reset_batch(P, S, U_rows):
    """Reset every row with its first frame's inputs U (N, 9)."""
    _step_rows(P, S, U_rows, np.zeros((P.shape[0], 0)), True, workspace())


# ---------------------------------------------------------------- recording chosen columns


def record_offsets(core_names, plant_names) -> tuple[np.ndarray, np.ndarray]:
    """Block-workspace offsets (lane 0) of core outputs ``core_names`` (``OUTPUT_NAMES``)
    and plant outputs ``plant_names`` (the plant's ``N_OUT``, in its order by index), for
    :func:`run_closed_loop_recording`."""
    from cueing.layout import OUTPUT_NAMES

    core = [O[0] + OUTPUT_NAMES.index(name) * LANES for name in core_names]
    plant = [WY + c * LANES for c in plant_names]
    return np.array(core, dtype=np.int64), np.array(plant, dtype=np.int64)


RECORD_FRAMES = 8
"""Frames a recording block stages per configuration and column before writing them as one run
(8 float64: one cache line): writing one value per configuration per frame straight into
time-contiguous rows cost about as much as the frame itself (1.3 ms of 3.4 per configuration)."""


@nb.njit(**KERNEL)
def _record_stage(w, at, stage, j0, q, n):
    """Lanes 0 .. n - 1 of the workspace slots ``at`` into ``stage[j0 + j, q]`` (contiguous copies:
    slices, so the indices are plain and the copy vectorises)."""
    for j in range(at.shape[0]):
        src, dst = w[at[j]:at[j] + n], stage[j0 + j, q]
        for i in range(n):
            dst[i] = src[i]


@nb.njit(**KERNEL)
def _record_flush(stage, out, fb, n_out, i0, n, k0, count):
    """Frames k0 .. k0 + count - 1 of ``stage`` (column, frame, lane) into rows i0 .. of out and fb:
    each configuration's run of ``count`` frames one contiguous write."""
    for j in range(stage.shape[0]):
        dest = out[j] if j < n_out else fb[j - n_out]
        for i in range(n):
            run = dest[i0 + i, k0:k0 + count]
            for q in range(count):
                run[q] = stage[j, q, i]


@nb.njit(**KERNEL)
def _bounds_hit(w, at, lo, hi, b0, i0, n, hit):
    """hit[i] |= any workspace slot ``at[j]`` of lane i at or beyond [lo, hi][b0 + j, i0 + i]."""
    for j in range(at.shape[0]):
        v, low, high = w[at[j]:at[j] + n], lo[b0 + j, i0:i0 + n], hi[b0 + j, i0:i0 + n]
        for i in range(n):
            hit[i] |= (v[i] <= low[i]) | (v[i] >= high[i])


@nb.njit(**KERNEL)
def _closed_loop_record_block(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at,
                              lo, hi, frames_at_bounds, i0, n):
    """``_closed_loop_block`` of a whole history (k0 = 0) recording only the workspace slots
    ``out_at`` (after each frame: core outputs) into ``out[j, i0 + i, k]`` and ``fb_at``
    (before it: the sensors the frame reads) into ``fb[j, i0 + i, k]``, staged
    ``RECORD_FRAMES`` frames at a time, and counting into ``frames_at_bounds[i0 + i]`` the
    frames in which any slot of ``lim_out_at`` (after the frame) or ``lim_fb_at`` (before it)
    is at or beyond its bounds (rows of lo/hi: those of lim_out_at, then those of lim_fb_at);
    the fidelity sums and final states stay in the workspace."""
    w = new_block()
    core_load(w, P_rows, S_rows, i0, n)
    for i in range(n):
        plant_output(PP[i0 + i] if PP.shape[0] > 1 else PP[0], PS[i0 + i], 0, Y[i0 + i])
    nmax, noise = plant_block_load(w, PP, PS, i0, n)
    _plant_outputs_load(w, Y, i0, n)
    n_out, n_lim_out = out_at.shape[0], lim_out_at.shape[0]
    stage = np.empty((n_out + fb_at.shape[0], RECORD_FRAMES, LANES))
    hit = np.zeros(LANES, dtype=np.bool_)
    counts = frames_at_bounds[i0:i0 + n]
    bounded = n_lim_out + lim_fb_at.shape[0] > 0
    t = inputs.shape[0]
    for kk in range(t):
        q = kk % RECORD_FRAMES
        _record_stage(w, fb_at, stage, n_out, q, n)
        if bounded:
            hit[:] = False
            _bounds_hit(w, lim_fb_at, lo, hi, n_lim_out, i0, n, hit)
        _loop_frame(w, n, inputs[kk], kk, nmax, noise)
        _record_stage(w, out_at, stage, 0, q, n)
        if bounded:
            _bounds_hit(w, lim_out_at, lo, hi, 0, i0, n, hit)
            for i in range(n):
                counts[i] += 1.0 if hit[i] else 0.0
        if q == RECORD_FRAMES - 1 or kk == t - 1:
            _record_flush(stage, out, fb, n_out, i0, n, kk - q, q + 1)


@nb.njit(parallel=True, nogil=True, **KERNEL)
def _closed_loop_record_par(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
                            frames_at_bounds):
    n = P_rows.shape[0]
    for b in nb.prange((n + LANES - 1) // LANES):
        _closed_loop_record_block(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at,
                                  lo, hi, frames_at_bounds, b * LANES, min(LANES, n - b * LANES))


@nb.njit(nogil=True, **KERNEL)
def _closed_loop_record_ser(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
                            frames_at_bounds):
    n = P_rows.shape[0]
    for b in range((n + LANES - 1) // LANES):
        _closed_loop_record_block(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at,
                                  lo, hi, frames_at_bounds, b * LANES, min(LANES, n - b * LANES))


def run_closed_loop_recording(P, PP, PS0, inputs, out_at, out, fb_at, fb, parallel=None, bounds=None):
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
    S, PS, Y = closed_loop_state(n, PS0)
    par = (_parallel(n, t) and nb.get_num_threads() > 1) if parallel is None else parallel
    args = (P, PP, S, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi, frames_at_bounds)
    if par:
        _closed_loop_record_par(*args)
    elif not run_closed_loop_record(*args):  # the serial driver compiled at install, else the JIT's
        _closed_loop_record_ser(*args)
