"""The cueing frame: Gutridge's VPI_MOTION, all three axes, one numba kernel.

``core_frame`` runs one frame of every configuration of a block workspace
(``cueing.layout``: structure of arrays, ``LANES`` configurations) exactly in
the order of ``cueing-frame-spec.md`` (steps 1-17), then the always-on safety
envelope. ``compile_params`` turns a ``CueingConfig`` into a parameter row for
a given frame time. Each channel of the thesis's signal flow (Fig. 4.13) is a
function of one configuration (lane ``i``) that numba inlines into the frame's
loop over lanes (units as in the listing: ft/s^2, deg, deg/s, s):

  heave   a_z -> [CW: Sc2 | AF: Sc2 (KP e + KI int e)] -> washout H_hp(s) = a_zHF
          qdot_HF = -R2D a_zHF / (X_BEAM cos phi_MOT)            (eq. 2.1)
          theta_HI = (1/s^2) qdot_HF                               (AB2 twice)
  AF loop e = g Sc1 (a_zOL - a_accelLF),  a_zOL = LP (a_z/g + 1)/Sc1 [AF2: then
          tau_OL s/(tau_OL s+1)],  a_accelLF = LP(accelerometer g) + 1,
          LP(s) = w/(s + w), w = LPBF = 3 rad/s                     (eqs. 4.2-4.5)
  surge   theta_LF = asin(LP(AXSCALE a_x)/g), rate limited          (eq. 2.2)
  sway    rdot_HF = -R2D HP(AYSCALE a_y)/X_BEAM + qdot_HF sin phi   (eq. 2.3)
          phi_LF = asin(LP(AYSCALE a_y)/(g cos theta_LF))           (eq. 2.4)
  roll    phi_HI = (1/s) HP(PBSCALE p)
  gain schedule on qbar (KP for AF, Sc2 for CW), Section 5.5.2.

Safety envelope (beyond the thesis, inert on plausible input): an input sample
that is non-finite, outside its range or further than its per-frame jump bound
from the last good value (``SafetyConfig``; defaults in ``cueing.constants``)
is replaced by that last good value (output ``input_held``); after
``hold_timeout_s`` of held frames the fault latches and every axis fades to
neutral, where its ``S.parked`` flag holds it.

Vectorised across configurations: ``core_frame`` runs one loop over the
lanes per channel (a single fused loop is too large for the compiler's
dependence analysis), each channel passing what the next needs through the
workspace (state, outputs ``O``, scratch ``T``). Inside a lane everything is
straight-line arithmetic: both sides of a choice computed, then a select;
every store unconditional (a select keeps the old value); clamps as selects;
sin, cos and asin from ``cueing.trig`` (polynomials; a C library call stops
the vectoriser). A lane whose fault path runs this frame (``T.to_fade``)
keeps no state of the normal path, and the fault path (latch, fade) then
runs lane by lane.
"""

from __future__ import annotations

import math

import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
import numba as nb
import numpy as np

from cueing import trig
from cueing.blocks import (LANE, ab2, ab2_lag, brake, clamp, euler_lag, rate_limit_toward, sos_settle, sos_step,
                           stop_speed, table_factor)
from cueing.constants import D2R, G_FPS2, R2D, RAD2DEG
from cueing.config import THESIS_ALGORITHM
from cueing.layout import (CORE_PARAMS, CORE_STATE, INPUTS, LANES, N_AXES, N_INPUTS, N_PARAMS, N_STATE, OUTPUTS,
                           SCRATCH, SOS_STATE_Z0, SOS_STATE_Z1, SOS_STATE_Z2, TILT_MODE_COMMAND, TILT_MODE_OFF,
                           U_ACCEL_MEAS_V, U_AX_FPS2, U_AY_FPS2, U_AZ_FPS2, U_P_DPS, U_PHI_MEAS_DEG, U_PSI_MEAS_DEG,
                           U_QBAR_PSF, U_THETA_MEAS_DEG, O, P, S, T, U)
from cueing.params import compile_params  # noqa: F401  (re-exported; numba-free, for the compiled replay path)
from cueing.plant.layout import BLOCK_LEN
from cueing.systems import Algorithm, register

KERNEL = dict(cache=True, error_model="numpy")  # numpy error model: no zero-division branch blocks vectorisation


# ---------------------------------------------------------------- small helpers


@nb.njit(**LANE)
def _write_commands(w, i, pitch_deg, roll_deg, yaw_deg):
    """Step 17: the commanded angles and their servo volts, each clamped to the volt limit."""
    vl = w[P.volt_limit_v + i]
    w[O.theta_cmd_deg + i] = pitch_deg
    w[O.phi_cmd_deg + i] = roll_deg
    w[O.psi_cmd_deg + i] = yaw_deg
    w[O.pitch_cmd_v + i] = clamp(pitch_deg * w[P.pitch_v_per_deg + i], -vl, vl)
    w[O.roll_cmd_v + i] = clamp(roll_deg * w[P.roll_v_per_deg + i], -vl, vl)
    w[O.yaw_cmd_v + i] = clamp(yaw_deg * w[P.yaw_v_per_deg + i], -vl, vl)


@nb.njit(**LANE)
def _keep(w, off, value, write):
    """Store ``value`` at ``off`` when ``write``, else keep what is there (a select
    and an unconditional store: a conditional store would stop the vectoriser)."""
    w[off] = value if write else w[off]


@nb.njit(**LANE)
def _running(w, i):
    """True when lane ``i`` takes the normal path this frame (not the fault path)."""
    return w[T.to_fade + i] == 0.0


@nb.njit(**LANE)
def _washout(w, i, a, order_p, sos_p, z_s, lag_s, z0, z1, z2, u, lag, general):
    """A washout's output for input ``u``, its state kept where lane ``i`` runs (``a``):
    order 1, u - ``lag`` with ``lag`` the Euler low-pass already stepped (kept at slot
    ``lag_s``); in a block with order-2/3 lanes (``general``) those lanes (order at
    ``order_p``) take the Tustin sections of coefficients ``sos_p`` from states
    z0, z1, z2 (kept at ``z_s``)."""
    if not general:
        _keep(w, lag_s + i, lag, a)
        return u - lag
    sos = w[order_p + i] > 1.0
    y_sos, n0, n1, n2 = sos_step(w, sos_p + i, LANES, z0, z1, z2, u)
    _keep(w, z_s + SOS_STATE_Z0 * LANES + i, n0, a & sos)
    _keep(w, z_s + SOS_STATE_Z1 * LANES + i, n1, a & sos)
    _keep(w, z_s + SOS_STATE_Z2 * LANES + i, n2, a & sos)
    _keep(w, lag_s + i, lag, a & (not sos))
    return y_sos if sos else u - lag


# ---------------------------------------------------------------- channels of one lane
# Each channel is one loop over the lanes in ``core_frame``; what a later channel
# needs travels in the workspace (state, outputs ``O``, scratch ``T``).


@nb.njit(**LANE)
def _af_loop(w, i, calibrating):
    """Heave, acceleration-feedback loop (steps 1-5, eqs. 4.2-4.5).

    Accelerometer bias: the mean of the samples at J = J0, J0 + stride, ...,
    JLAST. Once calibrated (J > JLAST): a_accel = -(ACCV - bias cos PPOS) g/V - 1,
    ACC_FILT = LPBF/(s + LPBF) a_accel and the reference
    AZP_GS_FILT = LPBF/(s + LPBF) (a_z - a_ref)/(g Sc1) (both AB2; the listing:
    a_ref = -g, and a_ref = 1/(tau_ref s + 1) a_z from the engage value by
    default, see ``OptionsConfig``), AF2 then
    tau_OL s/(tau_OL s + 1) (Euler). Error ERR = g Sc1 (AZPOUTHIOL -
    ACC_FILT_SCALE), IERR = (1/s) ERR (AB2; with anti-windup not while it
    pushes the pitch command into its clamp).
    ``calibrating`` False (every lane of the block past its last bias sample,
    J > JLAST) leaves out the bias window's arithmetic, which then changes nothing.
    """
    a = _running(w, i)
    azp = w[S.good_az_fps2 + i]
    ppos = w[S.good_theta_meas_deg + i]
    accv = w[S.good_accel_meas_v + i]
    dt = w[P.dt_s + i]
    # engage reference: a_z less a_ref, a_ref = 1/(tau_ref s + 1) a_z from the engage value (listing: -g)
    engage = w[P.reference_engage + i] != 0.0
    az_ref = w[S.az_ref_fps2 + i]
    az_dev = azp - az_ref if engage else azp + G_FPS2
    w[T.az_dev_fps2 + i] = az_dev
    _keep(w, S.az_ref_fps2 + i, euler_lag(az_ref, azp, w[P.tau_ref_s + i], dt), a & engage)
    j = w[S.frame_j + i]
    jlast = w[P.bias_jlast + i]
    # 1. bias samples (summed left to right), their mean at the last one
    if calibrating:
        j0 = w[P.bias_j0 + i]
        stride = w[P.bias_stride + i]
        k = j - j0
        sample = (j >= j0) & (j <= jlast) & (np.floor(k / stride) * stride == k)
        bias_sum_prev = w[S.bias_sum_v + i]
        bias_sum = bias_sum_prev + accv if sample else bias_sum_prev
        _keep(w, S.bias_sum_v + i, bias_sum, a)
        bias_prev = w[S.acc_bias_v + i]
        bias = bias_sum / w[P.bias_n + i] if a & (j == jlast) else bias_prev
        w[S.acc_bias_v + i] = bias
    else:
        bias = w[S.acc_bias_v + i]
    # 2. low-pass derivative with the previous frame's ACCZ
    lpbf = w[P.lpbf_rad_s + i]
    acc_filt_prev = w[S.acc_filt_g + i]
    afdot = (w[S.accz_g + i] - acc_filt_prev) * lpbf
    # 3. accelerometer and reference filters once calibrated (J == JLAST keeps them)
    run = a & (j > jlast)
    cos_ppos = trig.cos(ppos * D2R)
    bias = bias * cos_ppos if w[P.cos_correction + i] != 0.0 else bias
    _keep(w, S.accz_g + i, -(accv - bias) * w[P.g_per_v + i] - 1.0, run)
    acc_filt = ab2(acc_filt_prev, afdot, w[S.afdot_prev_gps + i], dt)
    _keep(w, S.acc_filt_g + i, acc_filt, run)
    _keep(w, S.afdot_prev_gps + i, afdot, run)
    acc_scale_prev = w[S.acc_filt_scale_g + i]
    if calibrating:
        acc_scale = 0.0 if j < jlast else (acc_filt + 1.0 if j > jlast else acc_scale_prev)
    else:
        acc_scale = acc_filt + 1.0
    acc_scale = acc_scale if a else acc_scale_prev
    w[S.acc_filt_scale_g + i] = acc_scale
    azp_gs = az_dev / G_FPS2 / w[P.sc1 + i] if engage else (azp / G_FPS2 + 1.0) / w[P.sc1 + i]
    ref, ref_dot = ab2_lag(w[S.azp_gs_filt + i], azp_gs, lpbf, w[S.azp_gs_dot_prev + i], dt)
    _keep(w, S.azp_gs_filt + i, ref, run)
    _keep(w, S.azp_gs_dot_prev + i, ref_dot, run)
    olhp = w[P.olhp_on + i] != 0.0
    ref_lp = euler_lag(w[S.zhifiltol + i], ref, w[P.tau_ol_s + i], dt)
    _keep(w, S.zhifiltol + i, ref_lp, run & olhp)
    azol_prev = w[S.azpouthiol + i]
    azol = (ref - ref_lp if olhp else ref) if run else azol_prev
    w[S.azpouthiol + i] = azol
    # 4.
    _keep(w, S.frame_j + i, j + 1.0, a)
    # 5. error and its integral; positive error drives pitch down (QDOTMOT = -R2D AZPOUTHI / XMP)
    fb = a & (w[P.feedback_on + i] != 0.0)
    err = (azol - acc_scale) * G_FPS2 * w[P.sc1 + i]
    pc = w[S.pitch_clamp + i]
    windup = (w[P.anti_windup + i] != 0.0) & (((pc < 0.0) & (err > 0.0)) | ((pc > 0.0) & (err < 0.0)))
    _keep(w, S.err_fps2 + i, err, fb)
    _keep(w, S.ierr_fps2s + i, ab2(w[S.ierr_fps2s + i], err, w[S.err_prev_fps2 + i], dt), fb & (not windup))
    _keep(w, S.err_prev_fps2 + i, err, fb)


@nb.njit(**LANE)
def _heave(w, i, washout_sos):
    """Gain schedule (step 7, Section 5.5.2), heave command and in-loop washout
    (steps 8, 11). Schedule: the line through (qbar_lo, LO) and (qbar_hi, HI),
    held above qbar_hi, unchanged at exactly qbar_hi; KP for AF, AZSCALE for CW.
    AMOTZ = Sc2 (a_z - a_ref) (CW; the listing: Sc2 a_z) or Sc2 (KP ERR + KI IERR) (AF);
    a_zHF = tau_IL s/(tau_IL s + 1) AMOTZ (order 1, Euler) or the order-2/3
    washout (Tustin). The state starts at the first input unless the listing's
    start-up is chosen. Writes KP, AZSCALE, AMOTZ, a_zHF and ERR to the outputs.
    ``washout_sos`` False (no lane of the block has an order-2/3 washout) runs the
    order-1 washout only."""
    a = _running(w, i)
    azp = w[S.good_az_fps2 + i]
    qbar = w[S.good_qbar_psf + i]
    # 7. schedule
    lo = w[P.sched_lo + i]
    hi = w[P.sched_hi + i]
    qhi = w[P.sched_qhi_psf + i]
    q = qhi if qbar > qhi else qbar
    val = (hi - lo) / w[P.sched_den_psf + i] * q + w[P.sched_a + i] * lo - w[P.sched_b + i] * hi
    on = a & (w[P.schedule_on + i] != 0.0) & (qbar != qhi)
    feedback = w[P.feedback_on + i] != 0.0
    _keep(w, S.kp + i, val, on & feedback)
    _keep(w, S.sc2 + i, val, on & (not feedback))
    kp = w[S.kp + i]
    sc2 = w[S.sc2 + i]
    # 8, 11. command and washout
    err = w[S.err_fps2 + i]
    dt = w[P.dt_s + i]
    cw_in = w[T.az_dev_fps2 + i] if w[P.reference_engage + i] != 0.0 else azp
    amotz = sc2 * (err * kp + w[S.ierr_fps2s + i] * w[P.ki_per_s + i]) if feedback else sc2 * cw_in
    pending = w[S.zhp_pending + i] != 0.0
    zf = euler_lag(amotz if pending else w[S.zhifilt_fps2 + i], amotz, w[P.tau_il_s + i], dt)
    z0, z1, z2 = 0.0, 0.0, 0.0
    if washout_sos:
        s0, s1, s2 = sos_settle(w, P.z_sos + i, LANES, amotz)
        z0 = s0 if pending else w[S.z_wash_z0 + i]
        z1 = s1 if pending else w[S.z_wash_z1 + i]
        z2 = s2 if pending else w[S.z_wash_z2 + i]
    w[O.azhf_fps2 + i] = _washout(w, i, a, P.z_washout_order, P.z_sos, S.z_wash, S.zhifilt_fps2, z0, z1, z2,
                                  amotz, zf, washout_sos)
    _keep(w, S.zhp_pending + i, 0.0, a)
    w[O.kp + i] = kp
    w[O.sc2 + i] = sc2
    w[O.err_fps2 + i] = err
    w[O.amotz_fps2 + i] = amotz


@nb.njit(**LANE)
def _tilt(w, i, coordinate):
    """Tilt coordination (steps 9, 10, eqs. 2.2, 2.4): AXPOUT = 1/(tau s + 1)
    AMOTX, AYPOUT likewise (Euler); THETMOTC = asin(AXPOUT/g),
    PHIMOTC = asin(AYPOUT/(g cos THETMOT)) (deg, arguments clamped to +-1);
    THETMOT, PHIMOT follow at TLTLIM deg/s (``TILT_MODE`` "output": the output;
    "command": the command's rate; "off": THETMOT = 0). Writes the tilt added to pitch and
    roll (0 without tilt coordination) to the outputs. ``coordinate`` False
    (no lane of the block has tilt coordination) runs the low-passes only."""
    a = _running(w, i)
    dt = w[P.dt_s + i]
    axpout = euler_lag(w[S.axpout_fps2 + i], w[P.ax_scale + i] * w[S.good_ax_fps2 + i], w[P.tau_lp_x_s + i], dt)
    aypout = euler_lag(w[S.aypout_fps2 + i], w[P.ay_scale + i] * w[S.good_ay_fps2 + i], w[P.tau_lp_y_s + i], dt)
    _keep(w, S.axpout_fps2 + i, axpout, a)
    _keep(w, S.aypout_fps2 + i, aypout, a)
    if not coordinate:
        w[O.theta_tilt_deg + i] = 0.0
        w[O.phi_tilt_deg + i] = 0.0
        return
    on = w[P.tilt_on + i] != 0.0
    th_prev = w[S.theta_tilt_cmd_deg + i]
    ph_prev = w[S.phi_tilt_cmd_deg + i]
    th = w[S.theta_tilt_deg + i]
    ph = w[S.phi_tilt_deg + i]
    th_c = trig.asin(clamp(axpout / G_FPS2, -1.0, 1.0)) * RAD2DEG
    ph_c = trig.asin(clamp(aypout / (G_FPS2 * trig.cos(th * D2R)), -1.0, 1.0)) * RAD2DEG
    lim_th = w[P.tilt_rate_theta_dps + i]
    lim_ph = w[P.tilt_rate_phi_dps + i]
    mode = w[P.tilt_mode + i]
    th_cmd_rate = th + clamp((th_c - th_prev) / dt, -lim_th, lim_th) * dt
    ph_cmd_rate = ph + clamp((ph_c - ph_prev) / dt, -lim_ph, lim_ph) * dt
    th_out_rate = rate_limit_toward(th, th_c, lim_th, dt)
    ph_out_rate = rate_limit_toward(ph, ph_c, lim_ph, dt)
    by_command = mode == TILT_MODE_COMMAND
    off = mode == TILT_MODE_OFF
    th = th_cmd_rate if by_command else (0.0 if off else th_out_rate)
    ph = ph_cmd_rate if by_command else (ph if off else ph_out_rate)
    _keep(w, S.theta_tilt_cmd_deg + i, th_c, a & on)
    _keep(w, S.phi_tilt_cmd_deg + i, ph_c, a & on)
    _keep(w, S.theta_tilt_deg + i, th, a & on)
    _keep(w, S.phi_tilt_deg + i, ph, a & on)
    w[O.theta_tilt_deg + i] = th if on else 0.0
    w[O.phi_tilt_deg + i] = ph if on else 0.0


@nb.njit(**LANE)
def _sway_roll(w, i, washout_sos):
    """Sway washout (step 11): AYPOUTHI = tau s/(tau s + 1) AMOTY (order 1,
    Euler) or the order-2/3 washout (Tustin). Roll rate cue (steps 11, 12):
    PMOTCUE = tau s/(tau s + 1) PBMOT (Euler) times the roll soft-limit factor.
    ``washout_sos`` as in ``_heave``."""
    a = _running(w, i)
    dt = w[P.dt_s + i]
    amoty = w[P.ay_scale + i] * w[S.good_ay_fps2 + i]
    yf = euler_lag(w[S.yhifilt_fps2 + i], amoty, w[P.tau_hp_y_s + i], dt)
    w[T.ayhf_fps2 + i] = _washout(w, i, a, P.y_washout_order, P.y_sos, S.y_wash, S.yhifilt_fps2, w[S.y_wash_z0 + i],
                                  w[S.y_wash_z1 + i], w[S.y_wash_z2 + i], amoty, yf, washout_sos)
    pbmot = w[P.p_scale + i] * w[S.good_p_dps + i]
    pf = euler_lag(w[S.phifilt_dps + i], pbmot, w[P.tau_hp_p_s + i], dt)
    _keep(w, S.phifilt_dps + i, pf, a)
    w[T.pcue_dps + i] = (pbmot - pf) * w[T.f_roll + i]


@nb.njit(**LANE)
def _rates(w, i):
    """Cab angular accelerations (step 13, eqs. 2.1, 2.3) with the previous
    frame's commanded roll: QDOTMOT = -R2D a_zHF/(XMP cos ROLLPOS) times the
    pitch soft-limit factor (up or down), RDOTMOT = (-R2D AYPOUTHI/XMP +
    QDOTMOT sin ROLLPOS) times the yaw factor; each within its limit."""
    sin_roll, cos_roll = trig.sin_cos(w[S.cmd_deg_roll + i] * D2R)
    xmp = w[P.xmp_ft + i]
    qdot = -R2D * w[O.azhf_fps2 + i] / (xmp * cos_roll)
    up = 1.0 if qdot > 0.0 else 0.0  # a blend, not a select of two loads (the vectoriser takes no such
    # indirect load); factors are finite, so f_up + f_down 0 is f_up exactly
    qdot = qdot * (w[T.f_pitch_up + i] * up + w[T.f_pitch_down + i] * (1.0 - up))
    rdot = (-R2D * w[T.ayhf_fps2 + i] / xmp + qdot * sin_roll) * w[T.f_yaw + i]
    qlim = w[P.qdot_lim_dps2 + i]
    rlim = w[P.rdot_lim_dps2 + i]
    w[T.qdot_dps2 + i] = clamp(qdot, -qlim, qlim)
    w[T.rdot_dps2 + i] = clamp(rdot, -rlim, rlim)


@nb.njit(**LANE)
def _positions(w, i):
    """Steps 14-17: Adams-Bashforth integration (pitch and yaw 1/s^2, or with the
    neutral return 1/(s^2 + 2 z_r w_r s + w_r^2); roll 1/s),
    with braking toward the command limits (``LimitsConfig.envelope`` "travel":
    ``cueing.blocks.brake``, the rate integrated by Euler while it acts),
    positions with the tilt, the clamps (with anti-windup the integrators are
    back-calculated onto a clamp and no rate pushes outward), past values,
    outputs. A non-finite command, or a diverged filter (e.g. tau below dt/2,
    seen in the internals), takes the fault path before any of it is kept."""
    a = _running(w, i)
    dt = w[P.dt_s + i]
    qdot = w[T.qdot_dps2 + i]
    rdot = w[T.rdot_dps2 + i]
    pcue = w[T.pcue_dps + i]
    th_tilt = w[O.theta_tilt_deg + i]
    ph_tilt = w[O.phi_tilt_deg + i]
    pmin = w[P.pitch_min_deg + i]
    pmax = w[P.pitch_max_deg + i]
    rmax = w[P.roll_max_deg + i]
    ymax = w[P.yaw_max_deg + i]
    # 14. (with braking: each rate within the speed that still stops inside the limits, the
    # position then stepped by that rate, the discrete profile ``stop_speed`` assumes)
    brakes = w[P.brake_dps2 + i] != 0.0
    delta = w[P.brake_dps2 + i] * dt
    theta_prev = w[S.theta_hi_prev_deg + i]
    psi_prev = w[S.psi_hi_prev_deg + i]
    phi_prev = w[S.phi_hi_prev_deg + i]
    # neutral return: theta_HI = 1/(s^2 + 2 z w s + w^2) qdot (w = 0: the listing's 1/s^2), yaw alike
    wr = w[P.return_w_rad_s + i]
    zr2 = 2.0 * w[P.return_zeta + i] * wr
    qdot = qdot - (wr * wr * theta_prev + zr2 * w[S.thetadot_hi_prev_dps + i])
    rdot = rdot - (wr * wr * psi_prev + zr2 * w[S.psidot_hi_prev_dps + i])
    thetadot_hi = ab2(w[S.thetadot_hi_prev_dps + i], qdot, w[S.qdot_prev_dps2 + i], dt)
    v_th, brake_th = brake(theta_prev, thetadot_hi, pmin - th_tilt, pmax - th_tilt, delta, dt)
    brake_th = brakes & brake_th
    thetadot_hi = v_th if brake_th else thetadot_hi
    theta_hi = theta_prev + v_th * dt if brake_th else ab2(theta_prev, thetadot_hi, w[S.thetadot_hi_prev_dps + i], dt)
    psidot_hi = ab2(w[S.psidot_hi_prev_dps + i], rdot, w[S.rdot_prev_dps2 + i], dt)
    v_ps, brake_ps = brake(psi_prev, psidot_hi, -ymax, ymax, delta, dt)
    brake_ps = brakes & brake_ps
    psidot_hi = v_ps if brake_ps else psidot_hi
    psi_hi = psi_prev + v_ps * dt if brake_ps else ab2(psi_prev, psidot_hi, w[S.psidot_hi_prev_dps + i], dt)
    v_ph, brake_ph = brake(phi_prev, pcue, -rmax - ph_tilt, rmax - ph_tilt, delta, dt)
    brake_ph = brakes & brake_ph
    pcue = v_ph if brake_ph else pcue
    phi_hi = phi_prev + v_ph * dt if brake_ph else ab2(phi_prev, pcue, w[S.pcue_prev_dps + i], dt)
    # 15.
    pitch = theta_hi + th_tilt
    roll = phi_hi + ph_tilt
    yaw = psi_hi
    finite = (pitch - pitch == 0.0) & (roll - roll == 0.0) & (yaw - yaw == 0.0)
    keep = a & finite
    pclamp = 1.0 if pitch > pmax else (-1.0 if pitch < pmin else 0.0)
    pitch_c = clamp(pitch, pmin, pmax)
    roll_c = clamp(roll, -rmax, rmax)
    yaw_c = clamp(yaw, -ymax, ymax)
    windup = w[P.anti_windup + i] != 0.0
    on_pitch = windup & (pclamp != 0.0)
    theta_hi = pitch_c - th_tilt if on_pitch else theta_hi
    thetadot_hi = 0.0 if on_pitch & (thetadot_hi * pclamp > 0.0) else thetadot_hi
    phi_hi = roll_c - ph_tilt if windup & (roll_c != roll) else phi_hi
    on_yaw = windup & (yaw_c != yaw)
    psi_hi = yaw_c if on_yaw else psi_hi
    psidot_hi = 0.0 if on_yaw & (psidot_hi * yaw_c > 0.0) else psidot_hi
    _keep(w, S.pitch_clamp + i, pclamp, keep)
    _keep(w, S.fade_dps_pitch + i, (pitch_c - w[S.cmd_deg_pitch + i]) / dt, keep)
    _keep(w, S.fade_dps_roll + i, (roll_c - w[S.cmd_deg_roll + i]) / dt, keep)
    _keep(w, S.fade_dps_yaw + i, (yaw_c - w[S.cmd_deg_yaw + i]) / dt, keep)
    _keep(w, S.cmd_deg_pitch + i, pitch_c, keep)
    _keep(w, S.cmd_deg_roll + i, roll_c, keep)
    _keep(w, S.cmd_deg_yaw + i, yaw_c, keep)
    # 16. past values
    _keep(w, S.qdot_prev_dps2 + i, qdot, keep)
    _keep(w, S.thetadot_hi_prev_dps + i, thetadot_hi, keep)
    _keep(w, S.theta_hi_prev_deg + i, theta_hi, keep)
    _keep(w, S.rdot_prev_dps2 + i, rdot, keep)
    _keep(w, S.psidot_hi_prev_dps + i, psidot_hi, keep)
    _keep(w, S.psi_hi_prev_deg + i, psi_hi, keep)
    _keep(w, S.phi_hi_prev_deg + i, phi_hi, keep)
    _keep(w, S.pcue_prev_dps + i, pcue, keep)
    # 17. outputs (KP, AZSCALE, AMOTZ, a_zHF, ERR and the tilt are written by their channels)
    _write_commands(w, i, pitch_c, roll_c, yaw_c)
    w[O.azol_g + i] = w[S.azpouthiol + i]
    w[O.accel_filt_g + i] = w[S.acc_filt_scale_g + i]
    w[O.input_held + i] = w[T.held + i]
    w[O.fault + i] = 0.0
    check = (w[O.azhf_fps2 + i] + w[O.amotz_fps2 + i] + w[O.err_fps2 + i] + w[S.azpouthiol + i]
             + w[S.acc_filt_scale_g + i] + w[O.kp + i] + w[O.sc2 + i])
    diverged = a & ((not finite) | (check - check != 0.0))  # x - x is 0 only for finite x
    w[T.to_latch + i] = 1.0 if diverged else w[T.to_latch + i]
    w[T.to_fade + i] = 1.0 if diverged else w[T.to_fade + i]


# ---------------------------------------------------------------- safety envelope


@nb.njit(**LANE)
def _hold_input(w, i, c, b):
    """Input ``c`` of lane ``i``: a sample that is non-finite, outside its range or
    further than its per-frame jump bound (times the frames held in a row + 1)
    from its last good value is replaced by that last good value. The bounds are
    lane ``b``'s (``i``, or 0 when every lane of the block has the same). True if good."""
    x = w[U[0] + c * LANES + i]
    good = w[S.good + c * LANES + i]
    n_held = w[S.held_n + c * LANES + i]
    # every comparison with NaN is false: non-finite is implausible too
    ok = (x >= w[P.u_min + c * LANES + b]) & (x <= w[P.u_max + c * LANES + b]) & (
        abs(x - good) <= w[P.u_jump + c * LANES + b] * (n_held + 1.0))
    w[S.good + c * LANES + i] = x if ok else good
    w[S.held_n + c * LANES + i] = 0.0 if ok else n_held + 1.0
    return ok


@nb.njit(**LANE)
def _hold_inputs(w, i, shared):
    """Safety, inputs of lane ``i`` (``_hold_input`` for each, written out so that
    every access has a constant offset; ``shared``: the block's lanes share their
    bounds, read from lane 0). Held longer than hold_timeout_s, the fault latches
    (``T.to_latch``); ``T.to_fade`` marks the lanes whose fault path runs this frame."""
    b = 0 if shared else i
    ok = (_hold_input(w, i, U_AX_FPS2, b) & _hold_input(w, i, U_AY_FPS2, b) & _hold_input(w, i, U_AZ_FPS2, b)
          & _hold_input(w, i, U_P_DPS, b) & _hold_input(w, i, U_QBAR_PSF, b) & _hold_input(w, i, U_THETA_MEAS_DEG, b)
          & _hold_input(w, i, U_PHI_MEAS_DEG, b) & _hold_input(w, i, U_PSI_MEAS_DEG, b)
          & _hold_input(w, i, U_ACCEL_MEAS_V, b))
    held = not ok
    w[T.held + i] = 1.0 if held else 0.0
    bad_s = w[S.bad_input_s + i] + w[P.dt_s + i] if held else 0.0
    w[S.bad_input_s + i] = bad_s
    faulted = w[S.fault + i] != 0.0
    latch = held & (bad_s > w[P.hold_timeout_s + i]) & (not faulted)
    w[T.to_latch + i] = 1.0 if latch else 0.0
    w[T.to_fade + i] = 1.0 if latch | faulted else 0.0


assert INPUTS.names == ("ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf", "theta_meas_deg", "phi_meas_deg",
                        "psi_meas_deg", "accel_meas_v"), "_hold_inputs writes out one call per input"


@nb.njit(**LANE)
def _axis_limits(w, i, axis):
    if axis == 0:
        return w[P.pitch_min_deg + i], w[P.pitch_max_deg + i]
    if axis == 1:
        return -w[P.roll_max_deg + i], w[P.roll_max_deg + i]
    return -w[P.yaw_max_deg + i], w[P.yaw_max_deg + i]


@nb.njit(**LANE)
def _latch_fault(w, i):
    """Start the fade at the last commanded position, moving at the last
    command rate (``S.fade_dps``) within the fade rate limit and slow enough to
    stop at neutral without overshoot (moving toward it) or before the clamp
    (moving outward): the one rate step of the fade is at the latch."""
    w[S.fault + i] = 1.0
    dt = w[P.dt_s + i]
    vmax = w[P.fade_rate_dps + i]
    delta = w[P.fade_accel_dps2 + i] * dt
    for axis in range(N_AXES):
        x = w[S.cmd_deg + axis * LANES + i]
        v = clamp(w[S.fade_dps + axis * LANES + i], -vmax, vmax)
        if not math.isfinite(v):
            v = 0.0
        lo, hi = _axis_limits(w, i, axis)
        if v > 0.0:
            v = min(v, stop_speed(-x if x < 0.0 else hi - x, delta, dt))
        elif v < 0.0:
            v = -min(-v, stop_speed(x if x > 0.0 else x - lo, delta, dt))
        w[S.fade_deg + axis * LANES + i] = x
        w[S.fade_dps + axis * LANES + i] = v


@nb.njit(**LANE)
def _fade(w, i):
    """Latched fault: drive each axis to 0 with |rate| <= fade_rate_dps and
    |rate change| <= fade_accel_dps2 dt per frame (discrete time-optimal
    profile: the fastest speed toward 0 that can still stop exactly at 0),
    landing exactly on 0 and staying inside the clamps. Landing sets the axis's
    ``S.parked`` flag, which holds it on 0 for good (no float test decides it)."""
    dt = w[P.dt_s + i]
    vmax = w[P.fade_rate_dps + i]
    delta = w[P.fade_accel_dps2 + i] * dt
    for axis in range(N_AXES):
        xo = S.fade_deg + axis * LANES + i
        vo = S.fade_dps + axis * LANES + i
        po = S.parked + axis * LANES + i
        if w[po] != 0.0:
            continue
        x = w[xo]
        v = w[vo]
        if x == 0.0 and abs(v) <= delta:  # latched on neutral, slow enough to stop in one frame
            w[vo] = 0.0
            w[po] = 1.0
            continue
        v_des = -math.copysign(min(vmax, stop_speed(abs(x), delta, dt)), x)
        v_new = clamp(v_des, v - delta, v + delta)
        x_new = x + v_new * dt
        toward = v_new != 0.0 and (v_new < 0.0) != (x < 0.0)
        if toward and abs(v_new) * dt >= abs(x) * (1.0 - 1e-9):
            x_new = 0.0  # the landing step, exact; parked from here on
            v_new = 0.0
            w[po] = 1.0
        lo, hi = _axis_limits(w, i, axis)
        if x_new > hi or x_new < lo:
            x_new = clamp(x_new, lo, hi)
            v_new = 0.0
        w[xo] = x_new
        w[vo] = v_new
    _write_commands(w, i, w[S.fade_deg_pitch + i], w[S.fade_deg_roll + i], w[S.fade_deg_yaw + i])
    for off in (O.azhf_fps2, O.amotz_fps2, O.err_fps2, O.kp, O.sc2, O.azol_g, O.accel_filt_g,
                O.theta_tilt_deg, O.phi_tilt_deg):
        w[off + i] = 0.0
    w[O.input_held + i] = w[T.held + i]
    w[O.fault + i] = 1.0


@nb.njit(**LANE)
def _soft_limit_factors(w, i):
    """The soft-limit factors of this frame's measured positions (the listing's ``*_FTP``)."""
    ppos = w[S.good_theta_meas_deg + i]
    w[T.f_pitch_up + i] = table_factor(w, P.tab_pitch_up + i, LANES, ppos)
    w[T.f_pitch_down + i] = table_factor(w, P.tab_pitch_down + i, LANES, ppos)
    w[T.f_roll + i] = table_factor(w, P.tab_roll + i, LANES, w[S.good_phi_meas_deg + i])
    w[T.f_yaw + i] = table_factor(w, P.tab_yaw + i, LANES, w[S.good_psi_meas_deg + i])


# ---------------------------------------------------------------- block kernels


@nb.njit(**KERNEL)
def core_frame(w, n):
    """One RUN frame (cueing-frame-spec steps 1-17) plus the safety envelope
    for lanes 0 .. n-1 of block workspace ``w``: reads the inputs ``U``,
    writes the outputs ``O``. One loop over the lanes per channel (each
    vectorises across configurations), then the fault path lane by lane.
    A block flag is branched on outside its loop, each branch passing it as a
    literal, so that numba compiles each loop with the flag constant (the path
    no lane takes is left out and the loop still vectorises)."""
    if w[T.bounds_shared] != 0.0:
        for i in range(n):
            _hold_inputs(w, i, True)
    else:
        for i in range(n):
            _hold_inputs(w, i, False)
    if w[T.tables_on] != 0.0:
        for i in range(n):
            _soft_limit_factors(w, i)
    calibrating = False
    for i in range(n):
        calibrating |= w[S.frame_j + i] <= w[P.bias_jlast + i]
    if calibrating:
        for i in range(n):
            _af_loop(w, i, True)
    else:
        for i in range(n):
            _af_loop(w, i, False)
    sos = w[T.sos_any] != 0.0
    if sos:
        for i in range(n):
            _heave(w, i, True)
    else:
        for i in range(n):
            _heave(w, i, False)
    if w[T.tilt_any] != 0.0:
        for i in range(n):
            _tilt(w, i, True)
    else:
        for i in range(n):
            _tilt(w, i, False)
    if sos:
        for i in range(n):
            _sway_roll(w, i, True)
    else:
        for i in range(n):
            _sway_roll(w, i, False)
    for i in range(n):
        _rates(w, i)
    for i in range(n):
        _positions(w, i)
    for i in range(n):
        if w[T.to_fade + i] != 0.0:
            if w[T.to_latch + i] != 0.0:
                _latch_fault(w, i)
            _fade(w, i)


@nb.njit(**KERNEL)
def core_reset(w, n):
    """Reset (IMODE < 0) lanes 0 .. n-1: every state 0, then the spec's reset
    values from the first frame's inputs ``U`` (non-finite or out-of-range ones
    replaced by level-flight values)."""
    for i in range(n):
        for r in range(N_STATE):
            w[S[0] + r * LANES + i] = 0.0
        w[S.good_az_fps2 + i] = -G_FPS2
        w[S.good_accel_meas_v + i] = 1.0 / w[P.g_per_v + i]
        for c in range(N_INPUTS):
            x = w[U[0] + c * LANES + i]
            if x >= w[P.u_min + c * LANES + i] and x <= w[P.u_max + c * LANES + i]:
                w[S.good + c * LANES + i] = x
        w[S.az_ref_fps2 + i] = w[S.good_az_fps2 + i]
        w[S.axpout_fps2 + i] = w[P.ax_scale + i] * w[S.good_ax_fps2 + i]
        w[S.aypout_fps2 + i] = w[P.ay_scale + i] * w[S.good_ay_fps2 + i]
        w[S.yhifilt_fps2 + i] = w[S.aypout_fps2 + i]
        w[S.phifilt_dps + i] = w[S.good_p_dps + i] * w[P.p_scale + i]
        if w[P.y_washout_order + i] > 1.0:
            z0, z1, z2 = sos_settle(w, P.y_sos + i, LANES, w[S.aypout_fps2 + i])
            w[S.y_wash_z0 + i] = z0
            w[S.y_wash_z1 + i] = z1
            w[S.y_wash_z2 + i] = z2
        w[S.acc_filt_g + i] = -1.0
        if w[P.startup_listing + i] == 0.0:
            w[S.accz_g + i] = -1.0
            w[S.zhp_pending + i] = 1.0
        w[S.kp + i] = w[P.kp + i]
        w[S.sc2 + i] = w[P.sc2 + i]


@nb.njit(**KERNEL)
def core_load(w, P_rows, S_rows, i0, n):
    """Lanes 0 .. n-1 of ``w`` take configurations i0 .. i0+n-1: parameter rows
    ``P_rows`` (N, N_PARAMS) and state rows ``S_rows`` (N, N_STATE)."""
    tables = 0.0
    tilt = 0.0
    sos = 0.0
    shared = 1.0
    for i in range(n):
        for r in range(N_PARAMS):
            w[P[0] + r * LANES + i] = P_rows[i0 + i, r]
        tilt = tilt if w[P.tilt_on + i] == 0.0 else 1.0
        sos = sos if w[P.z_washout_order + i] <= 1.0 and w[P.y_washout_order + i] <= 1.0 else 1.0
        for r in range(N_INPUTS):
            for off in (P.u_min, P.u_max, P.u_jump):
                shared = shared if w[off + r * LANES + i] == w[off + r * LANES] else 0.0
        for r in range(N_STATE):
            w[S[0] + r * LANES + i] = S_rows[i0 + i, r]
        for off in (P.tab_pitch_up, P.tab_pitch_down, P.tab_roll, P.tab_yaw):
            tables = tables if w[off + i] == 0.0 else 1.0
        w[T.f_pitch_up + i] = 1.0
        w[T.f_pitch_down + i] = 1.0
        w[T.f_roll + i] = 1.0
        w[T.f_yaw + i] = 1.0
    w[T.tables_on] = tables
    w[T.tilt_any] = tilt
    w[T.sos_any] = sos
    w[T.bounds_shared] = shared


@nb.njit(**KERNEL)
def core_store(w, S_rows, i0, n):
    """State of lanes 0 .. n-1 back into rows i0 .. i0+n-1 of ``S_rows``."""
    for i in range(n):
        for r in range(N_STATE):
            S_rows[i0 + i, r] = w[S[0] + r * LANES + i]


@nb.njit(**KERNEL)
def new_block():
    """A zeroed block workspace: the core's ``CORE_SLOTS`` slots of ``LANES``
    values, then the plant's (``cueing.plant.layout.PLANT_SLOTS``, closed loop)."""
    return np.zeros(BLOCK_LEN)


@nb.njit(**KERNEL)
def block_clear(w, n):
    """Lanes 0 .. n-1 of every slot of a reused block workspace set to 0: to a
    block of n configurations it is then what ``new_block`` gives (no lane reads
    another, and the block-wide flags sit in lane 0), without allocating."""
    for slot in range(w.shape[0] // LANES):
        for i in range(n):
            w[slot * LANES + i] = 0.0


THESIS = register(Algorithm(
    THESIS_ALGORITHM, CORE_PARAMS, CORE_STATE, INPUTS, OUTPUTS,
    bases=dict(params=P[0] // LANES, state=S[0] // LANES, inputs=U[0] // LANES, outputs=O[0] // LANES,
               scratch=T[0] // LANES),
    load=core_load, store=core_store, reset=core_reset, frame=core_frame, compile_params=compile_params,
    scratch=dict(scratch=SCRATCH)))
"""Gutridge's VPI_MOTION (CW, AF1 and AF2: one system, the algorithm an option of its parameter row)."""
