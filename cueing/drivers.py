"""The one factory of frame drivers: open loop, closed loop and recording, serial and parallel.

``make_drivers(loop)`` returns the numba drivers of a ``cueing.systems.ClosedLoop``: each driver
below is a template whose free names (upper case: the systems' kernels, the wiring's workspace
offsets, the regions' bases and sizes) are bound per loop. The factory makes each template a
function of its own globals (the loop's bindings) and qualified name (``<template>__<loop key>``),
then compiles it with numba: the kernels and offsets are compile-time constants, as if written
out (the frame loops still vectorise across configurations), and numba's cache keeps each loop's
drivers apart (its cache files are named by qualified name) and finds them again in a later
process (a closure over the kernels would not: a numba dispatcher pickles with a random id, which
would enter the cache key). The AOT build (``cueing.aot_build``) exports the same functions.

Closed loop, frame k: the algorithm reads the aircraft inputs and the plant's sensors at t_k
(``SENSOR_AT``), is reset at k == 0, commands; the observer takes the frame; the plant holds the
commands (``COMMAND_AT``) over [t_k, t_k+1) and writes sample k + 1 (zero-order hold).
"""

from __future__ import annotations

import types

import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
import numba as nb
import numpy as np

from cueing.core import KERNEL, block_clear, new_block  # noqa: F401  (read by the templates)
from cueing.layout import LANES  # noqa: F401

RECORD_FRAMES = 8
"""Frames a recording block stages per configuration and column before writing them as one run
(8 float64: one cache line): writing one value per configuration per frame straight into
time-contiguous rows cost about as much as the frame itself (1.3 ms of 3.4 per configuration)."""


# ---------------------------------------------------------------- loop-independent helpers


@nb.njit(**KERNEL)
def record_stage(w, at, stage, j0, q, n):
    """Lanes 0 .. n - 1 of the workspace slots ``at`` into ``stage[j0 + j, q]`` (contiguous copies:
    slices, so the indices are plain and the copy vectorises)."""
    for j in range(at.shape[0]):
        src, dst = w[at[j]:at[j] + n], stage[j0 + j, q]
        for i in range(n):
            dst[i] = src[i]


@nb.njit(**KERNEL)
def record_flush(stage, out, fb, n_out, i0, n, k0, count):
    """Frames k0 .. k0 + count - 1 of ``stage`` (column, frame, lane) into rows i0 .. of out and fb:
    each configuration's run of ``count`` frames one contiguous write."""
    for j in range(stage.shape[0]):
        dest = out[j] if j < n_out else fb[j - n_out]
        for i in range(n):
            run = dest[i0 + i, k0:k0 + count]
            for q in range(count):
                run[q] = stage[j, q, i]


@nb.njit(**KERNEL)
def bounds_hit(w, at, lo, hi, b0, i0, n, hit):
    """hit[i] |= any workspace slot ``at[j]`` of lane i at or beyond [lo, hi][b0 + j, i0 + i]."""
    for j in range(at.shape[0]):
        v, low, high = w[at[j]:at[j] + n], lo[b0 + j, i0:i0 + n], hi[b0 + j, i0:i0 + n]
        for i in range(n):
            hit[i] |= (v[i] <= low[i]) | (v[i] >= high[i])


# ---------------------------------------------------------------- templates (bound per loop)
# Bound names: ALG_LOAD, ALG_STORE, ALG_RESET, ALG_FRAME (the algorithm's kernels), U0, N_IN, O0,
# N_OUT, P0, N_P (its inputs', outputs' and parameters' workspace bases and counts), AIRCRAFT_AT ((history column, input
# offset) pairs), PLANT_LOAD, PLANT_STEP, PLANT_STORE, PLANT_OUTPUT (the plant's), Y0, N_Y (its
# outputs), SENSOR_AT ((plant output, algorithm input) offsets), COMMAND_AT (the algorithm outputs
# the plant holds, in its input order), OBSERVE, OBSERVE_UNMEASURED, OBSERVER_AT, M0, N_SUMS (the
# observer's kernel, its kernel of a frame without a measured plant sample, the offsets it reads and
# its sums), and the sibling drivers by their template names.


def outputs_row(w, i, out):
    """Outputs of lane ``i`` into the row ``out`` (N_OUT)."""
    for c in range(N_OUT):
        out[c] = w[O0 + c * LANES + i]


def loop_frame(w, n, a_in, k, ctx):
    """Frame k of lanes 0 .. n-1 with their plants in the block workspace (one loop over the lanes
    per stage); ``ctx``: what ``PLANT_LOAD`` returned for the block."""
    for c, at in AIRCRAFT_AT:
        v = a_in[c]
        for i in range(n):
            w[at + i] = v
    for src, dst in SENSOR_AT:
        for i in range(n):
            w[dst + i] = w[src + i]
    if k == 0:
        ALG_RESET(w, n)
    ALG_FRAME(w, n)
    OBSERVE(w, n, OBSERVER_AT)
    PLANT_STEP(w, n, COMMAND_AT, k, ctx)


def plant_outputs_load(w, Y, i0, n):
    for i in range(n):
        for c in range(N_Y):
            w[Y0 + c * LANES + i] = Y[i0 + i, c]


def plant_outputs_store(w, Y, i0, n):
    for i in range(n):
        for c in range(N_Y):
            Y[i0 + i, c] = w[Y0 + c * LANES + i]


def closed_loop_frame(w, n, PP, PS, Y, i0, a_in, k):
    """Frame k of lanes 0 .. n-1 (configurations i0 ..) with their plants in the loop: the
    algorithm's lanes already loaded; each plant (params ``PP`` row i0 + i, or row 0 for all when
    PP has one row; state ``PS[i0 + i]``) loaded from and stored to its rows around the frame, its
    outputs ``Y[i0 + i]`` the sensors the frame reads, overwritten with sample k + 1."""
    ctx = PLANT_LOAD(w, PP, PS, i0, n)
    plant_outputs_load(w, Y, i0, n)
    loop_frame(w, n, a_in, k, ctx)
    PLANT_STORE(w, PS, i0, n)
    plant_outputs_store(w, Y, i0, n)


def open_loop_block(P_rows, S_rows, inputs, out, k0, i0, n, w):
    block_clear(w, n)
    ALG_LOAD(w, P_rows, S_rows, i0, n)
    record = out.shape[1] == inputs.shape[0]
    for kk in range(inputs.shape[0]):
        for c in range(N_IN):
            v = inputs[kk, c]
            for i in range(n):
                w[U0 + c * LANES + i] = v
        if k0 + kk == 0:
            ALG_RESET(w, n)
        ALG_FRAME(w, n)
        if record:
            for i in range(n):
                outputs_row(w, i, out[i0 + i, kk])
    ALG_STORE(w, S_rows, i0, n)


def closed_loop_block(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, i0, n, w):
    block_clear(w, n)
    ALG_LOAD(w, P_rows, S_rows, i0, n)
    for i in range(n):
        if k0 == 0:
            metrics[i0 + i, :] = 0.0
            PLANT_OUTPUT(PP[i0 + i] if PP.shape[0] > 1 else PP[0], PS[i0 + i], 0, Y[i0 + i])
        for c in range(N_SUMS):
            w[M0 + c * LANES + i] = metrics[i0 + i, c]
    ctx = PLANT_LOAD(w, PP, PS, i0, n)
    plant_outputs_load(w, Y, i0, n)
    record = out.shape[1] == inputs.shape[0]
    for kk in range(inputs.shape[0]):
        if record:
            for i in range(n):
                for c in range(N_Y):
                    fb[i0 + i, kk, c] = w[Y0 + c * LANES + i]
        loop_frame(w, n, inputs[kk], k0 + kk, ctx)
        if record:
            for i in range(n):
                outputs_row(w, i, out[i0 + i, kk])
    ALG_STORE(w, S_rows, i0, n)
    PLANT_STORE(w, PS, i0, n)
    plant_outputs_store(w, Y, i0, n)
    for i in range(n):
        for c in range(N_SUMS):
            metrics[i0 + i, c] = w[M0 + c * LANES + i]


def open_loop_par(P_rows, S_rows, inputs, out, k0):
    n = P_rows.shape[0]
    for b in nb.prange((n + LANES - 1) // LANES):
        open_loop_block(P_rows, S_rows, inputs, out, k0, b * LANES, min(LANES, n - b * LANES), new_block())


def open_loop_ser(P_rows, S_rows, inputs, out, k0, w):
    n = P_rows.shape[0]
    for b in range((n + LANES - 1) // LANES):
        open_loop_block(P_rows, S_rows, inputs, out, k0, b * LANES, min(LANES, n - b * LANES), w)


def closed_loop_par(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0):
    n = P_rows.shape[0]
    for b in nb.prange((n + LANES - 1) // LANES):
        closed_loop_block(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, b * LANES,
                          min(LANES, n - b * LANES), new_block())


def closed_loop_ser(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, w):
    n = P_rows.shape[0]
    for b in range((n + LANES - 1) // LANES):
        closed_loop_block(P_rows, PP, S_rows, PS, Y, inputs, out, fb, metrics, k0, b * LANES,
                          min(LANES, n - b * LANES), w)


def record_block(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
                 frames_at_bounds, i0, n):
    """``closed_loop_block`` of a whole history (k0 = 0) recording only the workspace slots
    ``out_at`` (after each frame: algorithm outputs) into ``out[j, i0 + i, k]`` and ``fb_at``
    (before it: the sensors the frame reads) into ``fb[j, i0 + i, k]``, staged
    ``RECORD_FRAMES`` frames at a time, and counting into ``frames_at_bounds[i0 + i]`` the
    frames in which any slot of ``lim_out_at`` (after the frame) or ``lim_fb_at`` (before it)
    is at or beyond its bounds (rows of lo/hi: those of lim_out_at, then those of lim_fb_at);
    the observer's sums and final states stay in the workspace."""
    w = new_block()
    ALG_LOAD(w, P_rows, S_rows, i0, n)
    for i in range(n):
        PLANT_OUTPUT(PP[i0 + i] if PP.shape[0] > 1 else PP[0], PS[i0 + i], 0, Y[i0 + i])
    ctx = PLANT_LOAD(w, PP, PS, i0, n)
    plant_outputs_load(w, Y, i0, n)
    n_out, n_lim_out = out_at.shape[0], lim_out_at.shape[0]
    stage = np.empty((n_out + fb_at.shape[0], RECORD_FRAMES, LANES))
    hit = np.zeros(LANES, dtype=np.bool_)
    counts = frames_at_bounds[i0:i0 + n]
    bounded = n_lim_out + lim_fb_at.shape[0] > 0
    t = inputs.shape[0]
    for kk in range(t):
        q = kk % RECORD_FRAMES
        record_stage(w, fb_at, stage, n_out, q, n)
        if bounded:
            hit[:] = False
            bounds_hit(w, lim_fb_at, lo, hi, n_lim_out, i0, n, hit)
        loop_frame(w, n, inputs[kk], kk, ctx)
        record_stage(w, out_at, stage, 0, q, n)
        if bounded:
            bounds_hit(w, lim_out_at, lo, hi, 0, i0, n, hit)
            for i in range(n):
                counts[i] += 1.0 if hit[i] else 0.0
        if q == RECORD_FRAMES - 1 or kk == t - 1:
            record_flush(stage, out, fb, n_out, i0, n, kk - q, q + 1)


def record_par(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
               frames_at_bounds):
    n = P_rows.shape[0]
    for b in nb.prange((n + LANES - 1) // LANES):
        record_block(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
                     frames_at_bounds, b * LANES, min(LANES, n - b * LANES))


def record_ser(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
               frames_at_bounds):
    n = P_rows.shape[0]
    for b in range((n + LANES - 1) // LANES):
        record_block(P_rows, PP, S_rows, PS, Y, inputs, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi,
                     frames_at_bounds, b * LANES, min(LANES, n - b * LANES))


def host_frame(w, PP, PS, Y, metrics, p_row, a_in, o_row, i0, k):
    """Frame k of configuration i0 whose algorithm ran on the host (``cueing.host``): its parameter
    row ``p_row``, the aircraft inputs ``a_in`` and its outputs ``o_row`` into its workspace slots
    (lane 0), the observer takes the frame into ``metrics[i0]``, the plant (row i0 of PP/PS) holds
    the commands over the frame and ``Y[i0]`` becomes its sample k + 1."""
    for c in range(N_P):
        w[P0 + c * LANES] = p_row[c]
    for c, at in AIRCRAFT_AT:
        w[at] = a_in[c]
    for c in range(N_OUT):
        w[O0 + c * LANES] = o_row[c]
    for c in range(N_SUMS):
        w[M0 + c * LANES] = metrics[i0, c]
    ctx = PLANT_LOAD(w, PP, PS, i0, 1)
    plant_outputs_load(w, Y, i0, 1)
    OBSERVE(w, 1, OBSERVER_AT)
    PLANT_STEP(w, 1, COMMAND_AT, k, ctx)
    PLANT_STORE(w, PS, i0, 1)
    plant_outputs_store(w, Y, i0, 1)
    for c in range(N_SUMS):
        metrics[i0, c] = w[M0 + c * LANES]


def host_observe(w, metrics, p_row, u_row, o_row, y, measured):
    """The observer takes one frame of one configuration from rows (its algorithm's parameters,
    inputs and outputs, its host plant's outputs ``y``) into its sums ``metrics``; ``measured``
    False: a frame whose plant sample was not measured (``OBSERVE_UNMEASURED``)."""
    for c in range(N_P):
        w[P0 + c * LANES] = p_row[c]
    for c in range(N_IN):
        w[U0 + c * LANES] = u_row[c]
    for c in range(N_OUT):
        w[O0 + c * LANES] = o_row[c]
    for c in range(N_Y):
        w[Y0 + c * LANES] = y[c]
    for c in range(N_SUMS):
        w[M0 + c * LANES] = metrics[c]
    if measured:
        OBSERVE(w, 1, OBSERVER_AT)
    else:
        OBSERVE_UNMEASURED(w, 1, OBSERVER_AT)
    for c in range(N_SUMS):
        metrics[c] = w[M0 + c * LANES]


def step_rows(P_rows, S_rows, U_rows, out, reset, w):
    """One frame (or, ``reset``, the reset) of every row, inputs ``U_rows`` (N, N_IN), lanes of
    one block at a time on workspace ``w``."""
    n_all = P_rows.shape[0]
    for i0 in range(0, n_all, LANES):
        n = min(LANES, n_all - i0)
        ALG_LOAD(w, P_rows, S_rows, i0, n)
        for i in range(n):
            for c in range(N_IN):
                w[U0 + c * LANES + i] = U_rows[i0 + i, c]
        if reset:
            ALG_RESET(w, n)
        else:
            ALG_FRAME(w, n)
            for i in range(n):
                outputs_row(w, i, out[i0 + i])
        ALG_STORE(w, S_rows, i0, n)


# template -> numba options (``parallel``: a prange driver; ``nogil``: the recording drivers, which
# threads of one process run side by side)
_TEMPLATES = {
    outputs_row: {}, loop_frame: {}, plant_outputs_load: {}, plant_outputs_store: {}, closed_loop_frame: {},
    open_loop_block: {}, closed_loop_block: {}, open_loop_par: dict(parallel=True), open_loop_ser: {},
    closed_loop_par: dict(parallel=True), closed_loop_ser: {}, record_block: {},
    record_par: dict(parallel=True, nogil=True), record_ser: dict(nogil=True), step_rows: {}, host_frame: {},
    host_observe: {},
}
_HOST_ALGORITHM = {"host_frame", "plant_outputs_load", "plant_outputs_store", "host_observe"}
_HOST_PLANT = {"step_rows", "outputs_row", "host_observe"}
"""The templates made for a loop of a host algorithm, and of a host plant (the others need the kernels)."""


def make_drivers(loop) -> types.SimpleNamespace:
    """The drivers of ``loop`` (a ``cueing.systems.ClosedLoop``), by template name, each a numba
    dispatcher (its ``py_func`` what ``cueing.aot_build`` exports)."""
    bindings = loop.bindings()
    g = dict(globals())
    g.update(bindings)
    made = {}
    keep = {t.__name__ for t in _TEMPLATES}
    if bindings["ALG_FRAME"] is None:
        keep &= _HOST_ALGORITHM
    if bindings["PLANT_STEP"] is None:
        keep &= _HOST_PLANT
    for template, options in _TEMPLATES.items():
        if template.__name__ not in keep:
            continue
        f = types.FunctionType(template.__code__, g, template.__name__)
        f.__qualname__ = f"{template.__name__}__{loop.key}"
        f.__doc__ = template.__doc__
        made[template.__name__] = nb.njit(**KERNEL, **options)(f)
    g.update(made)  # the templates call each other by name: the loop's own versions
    return types.SimpleNamespace(loop=loop, **made)
