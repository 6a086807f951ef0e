"""Numba kernels of the motion-base plant: one frame step and the output map.

Everything the kernel needs is in ``pp`` (parameters, layout in ``cueing.plant.layout``); the state
``ps`` is updated in place; nothing is allocated. Noise comes from a
counter-based generator keyed by (seed, sample index), so a plant in row i of
a batch sees exactly the noise of a single run with the same seed.

Two drivers share every equation: ``plant_step``/``plant_output`` on one row
(stride 1) and ``plant_block_step`` on the lanes of a block workspace (stride
``LANES``, the plant's slots after the core's, one loop over the lanes per
stage, branch-free so it vectorises across configurations).
"""

import math

import numpy as np
import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
from numba import njit
from numba.np.unsafe.ndarray import to_fixed_tuple

from cueing import trig
from cueing.blocks import LANE, clamp
from cueing.constants import D2R, G_FPS2
from cueing.layout import LANES
from cueing.plant.layout import *  # noqa: F401,F403  (the layout, numba-free: building a plant loads no JIT)
from cueing.systems import Plant, register

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_SH30 = np.uint64(30)
_SH27 = np.uint64(27)
_SH31 = np.uint64(31)
_SH11 = np.uint64(11)
_TWO_M53 = 2.0 ** -53
_TWO_PI = 2.0 * math.pi
_ACC_NEXT = WT + T_ACC_NEXT * LANES  # scratch slots of a block workspace
_DYN_V = WT + T_DYN_V * LANES


@njit(**LANE)
def _mix64(z):
    """splitmix64 finaliser: a bijection of uint64 with full avalanche."""
    z = (z ^ (z >> _SH30)) * _M1
    z = (z ^ (z >> _SH27)) * _M2
    return z ^ (z >> _SH31)


@njit(**LANE)
def normal_pair(seed, index):
    """Two independent N(0, 1) samples keyed by (seed, index) only.

    Counter-based: c = mix(mix(seed) ^ index), uniforms
    u_j = (mix(c + j gamma) >> 11 + 1/2) 2^-53 in (0, 1) (splitmix64), then
    Box-Muller: r = sqrt(-2 ln u1), (r cos 2 pi u2, r sin 2 pi u2), with the
    branch-free log and sin/cos of ``cueing.trig`` (no rejection loop, so the
    plant's frame loop vectorises across configurations).
    """
    c = _mix64(_mix64(np.uint64(seed)) ^ np.uint64(index))
    u1 = (np.float64(_mix64(c + _GAMMA) >> _SH11) + 0.5) * _TWO_M53
    u2 = (np.float64(_mix64(c + _GAMMA + _GAMMA) >> _SH11) + 0.5) * _TWO_M53
    r = math.sqrt(-2.0 * trig.log_unit(u1))
    s, co = trig.sin_cos(_TWO_PI * u2)
    return r * co, r * s


@njit(**LANE)
def _limit(x_prev, x, xdot, lo, hi, rate, dt):
    """Rate and travel limits keeping (angle, rate) consistent.

    |rate| <= rate_max and |angle step| <= rate_max*dt; at a hard stop the
    angle sits on the stop and an outward rate is zeroed (selects, no branches).
    """
    xdot = clamp(xdot, -rate, rate)
    cap = rate * dt
    step = x - x_prev
    x = x_prev + cap if step > cap else (x_prev - cap if step < -cap else x)
    top = x >= hi
    bottom = (not top) & (x <= lo)
    xdot = 0.0 if (top & (xdot > 0.0)) | (bottom & (xdot < 0.0)) else xdot
    x = hi if top else (lo if bottom else x)
    return x, xdot


@njit(**LANE)
def _axis2(p, po, s, so, st, ia, ib, k, u, lo, hi, rate, dt):
    """One ZOH frame of a second-order servo wn^2/(s^2 + 2 zeta wn s + wn^2), then limits."""
    x = s[so + k * st]
    v = s[so + (k + 1) * st]
    xn = p[po + ia * st] * x + p[po + (ia + 1) * st] * v + p[po + ib * st] * u
    vn = p[po + (ia + 2) * st] * x + p[po + (ia + 3) * st] * v + p[po + (ib + 1) * st] * u
    s[so + k * st], s[so + (k + 1) * st] = _limit(x, xn, vn, lo, hi, rate, dt)


@njit(**LANE)
def _servos(p, po, s, so, st, pitch_cmd_v, roll_cmd_v, yaw_cmd_v):
    """The servo frame of ``plant_step`` for one plant: parameter k at
    p[po + k st], state k at s[so + k st] (st = 1: a row; LANES: a block lane)."""
    dt = p[po + P_DT_S * st]
    u = pitch_cmd_v * p[po + P_PITCH_DEG_PER_V * st]
    x0 = s[so + S_PITCH_Y1_DEG * st]
    x1 = s[so + S_PITCH_Y1_DOT_DPS * st]
    x2 = s[so + S_THETA_DEG * st]
    x3 = s[so + S_THETA_DOT_DPS * st]
    r0 = po + P_PITCH_A * st
    r1 = r0 + 4 * st
    r2 = r0 + 8 * st
    r3 = r0 + 12 * st
    b = po + P_PITCH_B * st
    s[so + S_PITCH_Y1_DEG * st] = p[r0] * x0 + p[r0 + st] * x1 + p[r0 + 2 * st] * x2 + p[r0 + 3 * st] * x3 + p[b] * u
    s[so + S_PITCH_Y1_DOT_DPS * st] = (p[r1] * x0 + p[r1 + st] * x1 + p[r1 + 2 * st] * x2 + p[r1 + 3 * st] * x3
                                  + p[b + st] * u)
    th = p[r2] * x0 + p[r2 + st] * x1 + p[r2 + 2 * st] * x2 + p[r2 + 3 * st] * x3 + p[b + 2 * st] * u
    thd = p[r3] * x0 + p[r3 + st] * x1 + p[r3 + 2 * st] * x2 + p[r3 + 3 * st] * x3 + p[b + 3 * st] * u
    s[so + S_THETA_DEG * st], s[so + S_THETA_DOT_DPS * st] = _limit(
        x2, th, thd, p[po + P_PITCH_MIN_DEG * st], p[po + P_PITCH_MAX_DEG * st], p[po + P_PITCH_RATE_DPS * st], dt)
    _axis2(p, po, s, so, st, P_ROLL_A, P_ROLL_B, S_PHI_DEG, roll_cmd_v * p[po + P_ROLL_DEG_PER_V * st],
           p[po + P_ROLL_MIN_DEG * st], p[po + P_ROLL_MAX_DEG * st], p[po + P_ROLL_RATE_DPS * st], dt)
    _axis2(p, po, s, so, st, P_YAW_A, P_YAW_B, S_PSI_DEG, yaw_cmd_v * p[po + P_YAW_DEG_PER_V * st],
           p[po + P_YAW_MIN_DEG * st], p[po + P_YAW_MAX_DEG * st], p[po + P_YAW_RATE_DPS * st], dt)
    s[so + S_PITCH_CMD_V * st] = pitch_cmd_v


@njit(**LANE)
def _drift_and_noise(p, po, s, so, st, n1, n2):
    """Steps the drift random walk by drift sqrt(dt) n2 and returns the white
    noise sample noise_rms n1 (volts); (n1, n2) = normal_pair(seed, sample index)."""
    s[so + S_DRIFT_V * st] += p[po + P_DRIFT_STEP_V * st] * n2
    return p[po + P_NOISE_V * st] * n1


@njit(**LANE)
def _outputs(p, po, s, so, st, white_v, lti_dyn_v, y, yo, yst):
    """Sensor and truth outputs of the current state into y[yo + k yst];
    ``white_v`` is the noise sample, ``lti_dyn_v`` the accelerometer-path output
    C_a x_a + D_a u of the "identified"/"lti" models (unused for rigid-beam).

    Pitch angular acceleration (rigid-beam) alpha = C x, the servo cascade's
    theta'' = wn^2 (y1 - theta) - 2 zeta wn theta', set to 0 where a stop or the
    rate limit holds it. Specific force along the cab up axis at height h above
    the beam, arm L in front of the gimbal:
        f_up = L alpha - h (theta'^2 + phi'^2) + g cos(theta) cos(phi)
    Accelerometer: accel_v = Q(offset + bias + drift + S f_up / g + noise), Q the
    A/D converter: mid-tread rounding to the step q, clipped to its range,
        Q(v) = clip(q floor(v/q + 1/2), -max, max - q)      (identity when q = 0).
    identified / lti: the dynamic part S (L alpha - h ...) / g is replaced by the
    accelerometer-path state space y = C_a x_a + D_a u (volts); the pilot's
    truth uses g y / S. Truth az_cab_fps2 = -f_up at the pilot (z down).
    """
    theta = s[so + S_THETA_DEG * st]
    phi = s[so + S_PHI_DEG * st]
    g_up = G_FPS2 * trig.cos(theta * D2R) * trig.cos(phi * D2R)
    sens = p[po + P_SENS_V_PER_FPS2 * st]
    c = po + P_PITCH_C_ALPHA * st
    x = so + S_PITCH_Y1_DEG * st
    alpha = p[c] * s[x] + p[c + st] * s[x + st] + p[c + 2 * st] * s[x + 2 * st] + p[c + 3 * st] * s[x + 3 * st]
    thetadot = s[so + S_THETA_DOT_DPS * st]
    rate = p[po + P_PITCH_RATE_DPS * st]
    held = (((alpha > 0.0) & ((theta >= p[po + P_PITCH_MAX_DEG * st]) | (thetadot >= rate)))
            | ((alpha < 0.0) & ((theta <= p[po + P_PITCH_MIN_DEG * st]) | (thetadot <= -rate))))
    alpha = 0.0 if held else alpha
    phidot = s[so + S_PHI_DOT_DPS * st]
    w2 = (thetadot * thetadot + phidot * phidot) * (D2R * D2R)
    tangential = p[po + P_ARM_FT * st] * alpha * D2R
    a_sensor = tangential - p[po + P_SENSOR_HEIGHT_FT * st] * w2
    a_pilot = tangential - p[po + P_PILOT_HEIGHT_FT * st] * w2
    rigid = p[po + P_MODEL * st] == MODEL_RIGID_BEAM
    dyn_v = sens * a_sensor if rigid else lti_dyn_v
    a_pilot = a_pilot if rigid else lti_dyn_v / sens
    y[yo + OUT_THETA_MEAS_DEG * yst] = theta
    y[yo + OUT_PHI_MEAS_DEG * yst] = phi
    y[yo + OUT_PSI_MEAS_DEG * yst] = s[so + S_PSI_DEG * st]
    accel_v = p[po + P_OFFSET_V * st] + s[so + S_DRIFT_V * st] + dyn_v + sens * g_up + white_v
    q = p[po + P_ADC_LSB_V * st]
    top = p[po + P_ADC_MAX_V * st]
    coded = clamp(q * np.floor(accel_v / q + 0.5), -top, top - q)
    y[yo + OUT_ACCEL_MEAS_V * yst] = coded if q > 0.0 else accel_v
    y[yo + OUT_AZ_CAB_FPS2 * yst] = -(a_pilot + g_up)


@njit(**LANE)
def _lti_step(pp, ps, pitch_cmd_v):
    """identified / lti: x_a' = A_a x_a + B_a u_pitch_v (ZOH) of one plant row (x_a read
    first into a fixed tuple: the update in place needs no scratch in the state)."""
    n = np.int64(pp[P_ACC_N])
    x = to_fixed_tuple(ps[S_ACC:S_ACC + LTI_MAX_ORDER], LTI_MAX_ORDER)
    for i in range(n):
        acc = pp[P_ACC_B + i] * pitch_cmd_v
        row = P_ACC_A + i * LTI_MAX_ORDER
        for j in range(n):
            acc += pp[row + j] * x[j]
        ps[S_ACC + i] = acc


@njit(**LANE)
def _lti_output(pp, ps):
    """identified / lti: accelerometer-path output C_a x_a + D_a u (volts) of one plant row."""
    dyn_v = pp[P_ACC_D] * ps[S_PITCH_CMD_V]
    for i in range(np.int64(pp[P_ACC_N])):
        dyn_v += pp[P_ACC_C + i] * ps[S_ACC + i]
    return dyn_v


@njit(cache=True, error_model="numpy")
def plant_output(pp, ps, frame_index, out):
    """Write the outputs of the current state as sample ``frame_index`` (no stepping).

    Equations in ``_outputs``; the white noise of sample n is the first of
    normal_pair(seed, n), so plant_output(ps, n + 1) after plant_step(..., n)
    writes exactly what that step wrote.
    """
    white_v = pp[P_NOISE_V] * normal_pair(pp[P_SEED], frame_index)[0]
    _outputs(pp, 0, ps, 0, 1, white_v, _lti_output(pp, ps), out, 0, 1)


@njit(cache=True, error_model="numpy")
def plant_step(pp, ps, pitch_cmd_v, roll_cmd_v, yaw_cmd_v, frame_index, out):
    """Advance one frame from sample ``frame_index`` to ``frame_index + 1``, holding the commands.

    Command angle (deg) = command volts / (V/deg of the wiring). Pitch servo:
    theta/theta_c = wn^4 / (s^2 + 2 zeta wn s + wn^2)^2 as the cascade
        y1'' = wn^2 (theta_c - y1) - 2 zeta wn y1',
        theta'' = wn^2 (y1 - theta) - 2 zeta wn theta';
    roll and yaw: wn^2 / (s^2 + 2 zeta wn s + wn^2). Each is discretised exactly
    for a zero-order-held input; rate and travel limits then act on (angle, rate).
    identified / lti: x_a' = A_a x_a + B_a u_pitch_v (ZOH). The accelerometer drift
    random walk steps by drift*sqrt(dt)*N(0,1). Outputs at the end of the frame
    go to ``out`` as sample ``frame_index + 1`` (see _outputs).
    """
    _servos(pp, 0, ps, 0, 1, pitch_cmd_v, roll_cmd_v, yaw_cmd_v)
    _lti_step(pp, ps, pitch_cmd_v)
    n1, n2 = normal_pair(pp[P_SEED], frame_index + 1)
    white_v = _drift_and_noise(pp, 0, ps, 0, 1, n1, n2)
    _outputs(pp, 0, ps, 0, 1, white_v, _lti_output(pp, ps), out, 0, 1)


# ---------------------------------------------------------------- block kernels (lanes of a workspace)


@njit(**LANE)
def _lti_block(w, n, nmax, step):
    """The accelerometer-path state space of lanes 0 .. n-1 (orders <= nmax),
    row by row with the lanes innermost, in the order of ``_lti_step`` /
    ``_lti_output`` (a lane adds the terms of its own order only). ``step``:
    x_a' = A_a x_a + B_a u first. Leaves C_a x_a + D_a u in ``_DYN_V``."""
    if step:
        for r in range(nmax):
            nxt = _ACC_NEXT + r * LANES
            for i in range(n):
                w[nxt + i] = w[WP + (P_ACC_B + r) * LANES + i] * w[WS + S_PITCH_CMD_V * LANES + i]
            for c in range(nmax):
                a = WP + (P_ACC_A + r * LTI_MAX_ORDER + c) * LANES
                for i in range(n):
                    inside = (r < w[WP + P_ACC_N * LANES + i]) & (c < w[WP + P_ACC_N * LANES + i])
                    acc = w[nxt + i]
                    w[nxt + i] = acc + w[a + i] * w[WS + (S_ACC + c) * LANES + i] if inside else acc
        for r in range(nmax):
            for i in range(n):
                inside = r < w[WP + P_ACC_N * LANES + i]
                x = w[WS + (S_ACC + r) * LANES + i]
                w[WS + (S_ACC + r) * LANES + i] = w[_ACC_NEXT + r * LANES + i] if inside else x
    for i in range(n):
        w[_DYN_V + i] = w[WP + P_ACC_D * LANES + i] * w[WS + S_PITCH_CMD_V * LANES + i]
    for c in range(nmax):
        for i in range(n):
            acc = w[_DYN_V + i]
            inside = c < w[WP + P_ACC_N * LANES + i]
            term = w[WP + (P_ACC_C + c) * LANES + i] * w[WS + (S_ACC + c) * LANES + i]
            w[_DYN_V + i] = acc + term if inside else acc


@njit(**LANE)
def plant_block_step(w, n, command_at, frame_index, ctx):
    """``plant_step`` for lanes 0 .. n-1 of block workspace ``w``: the commands
    (``PLANT_INPUTS``, in that order) at w[command_at[k] + i], outputs of sample
    ``frame_index + 1`` to ``WY``. ``ctx`` (``plant_block_load``): (nmax, noise),
    ``nmax``: the largest accelerometer-path order of the block's lanes;
    ``noise``: NOISE_OFF, NOISE_LANES or NOISE_SHARED (``plant_block_load``):
    with one seed for the block, one normal_pair serves every lane (the same
    bits as drawing it lane by lane)."""
    pitch_v, roll_v, yaw_v = command_at
    nmax, noise = ctx
    for i in range(n):
        _servos(w, WP + i, w, WS + i, LANES, w[pitch_v + i], w[roll_v + i], w[yaw_v + i])
    if nmax > 0:
        _lti_block(w, n, nmax, True)
    else:
        for i in range(n):
            w[_DYN_V + i] = 0.0
    if noise == NOISE_SHARED:
        n1, n2 = normal_pair(w[WP + P_SEED * LANES], frame_index + 1)
        for i in range(n):
            white_v = _drift_and_noise(w, WP + i, w, WS + i, LANES, n1, n2)
            _outputs(w, WP + i, w, WS + i, LANES, white_v, w[_DYN_V + i], w, WY + i, LANES)
    elif noise == NOISE_LANES:
        for i in range(n):
            n1, n2 = normal_pair(w[WP + P_SEED * LANES + i], frame_index + 1)
            white_v = _drift_and_noise(w, WP + i, w, WS + i, LANES, n1, n2)
            _outputs(w, WP + i, w, WS + i, LANES, white_v, w[_DYN_V + i], w, WY + i, LANES)
    else:
        for i in range(n):
            _outputs(w, WP + i, w, WS + i, LANES, 0.0, w[_DYN_V + i], w, WY + i, LANES)


@njit(**LANE)
def plant_block_load(w, PP, PS, i0, n):
    """Lanes 0 .. n-1 take plants i0 ..: parameters PP (row i0 + i, or row 0 for
    all when PP has one row) and state PS. Returns (nmax, noise) for
    ``plant_block_step``."""
    nmax = 0
    noisy = False
    shared = True
    for i in range(n):
        pp = PP[i0 + i] if PP.shape[0] > 1 else PP[0]
        for r in range(N_PARAMS):
            w[WP + r * LANES + i] = pp[r]
        for r in range(N_STATE):
            w[WS + r * LANES + i] = PS[i0 + i, r]
        nmax = max(nmax, np.int64(pp[P_ACC_N]))
        noisy = noisy | (pp[P_NOISE_V] != 0.0) | (pp[P_DRIFT_STEP_V] != 0.0)
        shared = shared & (pp[P_SEED] == w[WP + P_SEED * LANES])
    return nmax, (NOISE_SHARED if shared else NOISE_LANES) if noisy else NOISE_OFF


@njit(**LANE)
def plant_block_store(w, PS, i0, n):
    """State of lanes 0 .. n-1 back into rows i0 .. of PS."""
    for i in range(n):
        for r in range(N_STATE):
            PS[i0 + i, r] = w[WS + r * LANES + i]


MOTION_BASE = register(Plant(
    "motion-base", PLANT_PARAMS, PLANT_STATE, PLANT_INPUTS, PLANT_OUTPUTS, WY // LANES,
    load=plant_block_load, step=plant_block_step, store=plant_block_store, output=plant_output))
"""The motion base (``docs/plant.md``): one kernel for the rigid-beam, identified and lti models
(``P_MODEL``, a ``PLANT_MODEL`` code), so a block may mix them, row by row."""
