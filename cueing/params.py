"""A configuration's parameter row for the frame kernel, and its design helpers.

Numba-free (numpy only; scipy.signal only for the higher-order washouts), so
the compiled replay path (``cueing.aot``) builds its rows without loading the
JIT. ``compile_params`` fills every slot of ``cueing.layout.CORE_PARAMS`` by
name; ``washout_sos`` and ``table_params`` pack the coefficients that
``cueing.blocks.sos_step`` and ``cueing.blocks.table_factor`` read.
"""

from __future__ import annotations

import math

import numpy as np

from cueing.config import CueingConfig
from cueing.errors import ConfigError
from cueing.layout import (CORE_PARAMS, N_PARAMS, N_SOS_COEFS, SOS_BQ_A1, SOS_BQ_A2, SOS_BQ_B0, SOS_BQ_B1, SOS_BQ_B2,
                           SOS_FO_A1, SOS_FO_B0, SOS_FO_B1, TABLE_F, TABLE_N, TABLE_SLOTS, TABLE_X, TILT_MODE)


def compile_params(cfg: CueingConfig, dt_s: float) -> np.ndarray:
    """The kernel's parameter row (layout ``CORE_PARAMS``) for ``cfg`` at frame time ``dt_s``."""
    if not (dt_s > 0.0 and math.isfinite(dt_s)):
        raise ValueError(f"frame time must be positive and finite, got {dt_s!r}")
    h, lim, sch, ac, sf = cfg.heave, cfg.limits, cfg.schedule, cfg.accel, cfg.safety
    floor = lim.tau_floor_s
    pitch_min, pitch_max, roll_max, yaw_max = cfg.command_limits()
    den = sch.qbar_hi_psf - sch.qbar_lo_psf
    a, b = sch.qbar_hi_psf / den, sch.qbar_lo_psf / den
    if sch.listing_constants:
        a, b = round(a, 3), round(b, 3)
    v = dict(
        dt_s=dt_s, xmp_ft=lim.xmp_ft, ax_scale=cfg.surge.scale, ay_scale=cfg.sway.scale, p_scale=cfg.roll.scale,
        tau_lp_x_s=max(floor, cfg.surge.tau_lp_s), tau_lp_y_s=max(floor, cfg.sway.tau_lp_s),
        tau_hp_y_s=max(floor, cfg.sway.tau_hp_s), tau_il_s=max(floor, h.tau_il_s), tau_ol_s=h.tau_ol_s,
        tau_hp_p_s=max(floor, cfg.roll.tau_hp_s),
        tilt_on=float(cfg.tilt.enabled), tilt_mode=TILT_MODE.code(cfg.tilt.mode),
        tilt_rate_theta_dps=cfg.tilt.pitch_rate_limit_dps, tilt_rate_phi_dps=cfg.tilt.roll_rate_limit_dps,
        qdot_lim_dps2=lim.qdot_limit_dps2, rdot_lim_dps2=lim.rdot_limit_dps2,
        feedback_on=float(h.feedback), olhp_on=float(h.algorithm == "AF2"), lpbf_rad_s=h.accel_lp_rad_s,
        sc1=h.sc1, sc2=h.sc2, kp=h.kp, ki_per_s=h.ki_per_s,
        schedule_on=float(sch.enabled), sched_den_psf=den, sched_qhi_psf=sch.qbar_hi_psf, sched_a=a, sched_b=b,
        sched_lo=sch.kp_lo if h.feedback else sch.sc2_lo, sched_hi=sch.kp_hi if h.feedback else sch.sc2_hi,
        cos_correction=float(ac.cos_correction), g_per_v=ac.g_per_v, bias_j0=ac.bias_first_frame,
        bias_stride=ac.bias_stride_frames, bias_n=ac.bias_samples,
        bias_jlast=ac.bias_first_frame + ac.bias_stride_frames * (ac.bias_samples - 1),
        pitch_min_deg=pitch_min, pitch_max_deg=pitch_max, roll_max_deg=roll_max, yaw_max_deg=yaw_max, pitch_v_per_deg=lim.pitch_v_per_deg, roll_v_per_deg=lim.roll_v_per_deg,
        yaw_v_per_deg=lim.yaw_v_per_deg, volt_limit_v=lim.volt_limit_v,
        z_washout_order=h.washout_order, y_washout_order=cfg.sway.washout_order,
        startup_listing=float(cfg.options.startup == "listing"), anti_windup=float(cfg.options.anti_windup),
        hold_timeout_s=cfg.safety.hold_timeout_s, fade_rate_dps=cfg.safety.fade_rate_dps,
        fade_accel_dps2=cfg.safety.fade_accel_dps2,
        reference_engage=float(cfg.options.reference == "engage"), tau_ref_s=cfg.options.reference_tau_s,
        return_w_rad_s=cfg.options.neutral_return_rad_s, return_zeta=cfg.options.neutral_return_zeta,
        brake_dps2=lim.brake_accel_dps2 if lim.envelope == "travel" else 0.0,
        u_min=np.array([-sf.accel_max_fps2] * 3 + [-sf.roll_rate_max_dps, sf.qbar_min_psf] + [-sf.angle_max_deg] * 3
                       + [-sf.accel_v_max]),
        u_max=np.array([sf.accel_max_fps2] * 3 + [sf.roll_rate_max_dps, sf.qbar_max_psf] + [sf.angle_max_deg] * 3
                       + [sf.accel_v_max]),
        u_jump=np.array([sf.accel_jump_fps2] * 3 + [sf.roll_rate_jump_dps, sf.qbar_jump_psf] + [sf.angle_jump_deg] * 3
                        + [sf.accel_v_jump_v]),
        z_sos=np.zeros(N_SOS_COEFS), y_sos=np.zeros(N_SOS_COEFS),
    )
    if h.washout_order > 1:
        v["z_sos"] = washout_sos(h.washout_order, v["tau_il_s"], h.washout_zeta, h.washout_wb_rad_s, dt_s)
    if cfg.sway.washout_order > 1:
        sw = cfg.sway
        v["y_sos"] = washout_sos(sw.washout_order, v["tau_hp_y_s"], sw.washout_zeta, sw.washout_wb_rad_s, dt_s)
    sl = cfg.softlimit
    v.update(tab_pitch_up=table_params(sl.pitch_up), tab_pitch_down=table_params(sl.pitch_down),
             tab_roll=table_params(sl.roll), tab_yaw=table_params(sl.yaw))
    assert v.keys() == _SLOT_NAMES, f"compile_params and the layout differ in {sorted(v.keys() ^ _SLOT_NAMES)}"
    p = np.zeros(N_PARAMS)
    p[_SCALAR_ROWS] = [v[name] for name in _SCALAR_NAMES]  # one assignment: ~1 us each saved on 60 slots
    for name, r, size in _ARRAY_SLOTS:
        p[r:r + size] = v[name]
    return p


_SLOT_NAMES = {name for name, _, _ in CORE_PARAMS.slots}
_SCALAR_NAMES = [name for name, size, _ in CORE_PARAMS.slots if size == 1]
_SCALAR_ROWS = np.array([CORE_PARAMS.row[name] for name in _SCALAR_NAMES], dtype=np.intp)
_ARRAY_SLOTS = [(name, CORE_PARAMS.row[name], size) for name, size, _ in CORE_PARAMS.slots if size > 1]


def washout_sos(order: int, tau_s: float, zeta: float, wb_rad_s: float, dt_s: float) -> np.ndarray:
    """Coefficients for ``sos_step`` of the order-2 or order-3 washout.

    Order 2:  H(s) = s^2 / (s^2 + 2 zeta w s + w^2)
    Order 3:  H(s) = s^2 / (s^2 + 2 zeta w s + w^2) * s / (s + w_b)
    with w = 1/tau_s and w_b = wb_rad_s (0 means w). Order 2 leaves a constant
    position offset after a sustained acceleration step (H/s^3 has one pole at
    0); order 3 returns the cab to neutral (Reid & Nahon's translational form).
    Discretised by the bilinear transform (scipy.signal.bilinear, no prewarp;
    imported here, so a run without these washouts never loads scipy.signal).
    """
    from scipy import signal

    if order not in (2, 3):
        raise ConfigError("washout_order", f"sos washout needs order 2 or 3, got {order}")
    w = 1.0 / tau_s
    b, a = signal.bilinear([1.0, 0.0, 0.0], [1.0, 2.0 * zeta * w, w * w], fs=1.0 / dt_s)
    b = b / a[0]
    a = a / a[0]
    out = np.zeros(N_SOS_COEFS)
    out[SOS_BQ_B0], out[SOS_BQ_B1], out[SOS_BQ_B2] = b
    out[SOS_BQ_A1], out[SOS_BQ_A2] = a[1:]
    if order == 3:
        wb = wb_rad_s if wb_rad_s > 0.0 else w
        b1, a1 = signal.bilinear([1.0, 0.0], [1.0, wb], fs=1.0 / dt_s)
        out[SOS_FO_B0], out[SOS_FO_B1] = b1 / a1[0]
        out[SOS_FO_A1] = a1[1] / a1[0]
    else:
        out[SOS_FO_B0] = 1.0  # pass-through first-order section
    return out


def table_params(table) -> np.ndarray:
    """Pack a soft-limit table of (deg, factor) points for ``table_factor``."""
    out = np.zeros(TABLE_SLOTS)
    out[TABLE_N] = len(table)
    for i, (x, y) in enumerate(table):
        out[TABLE_X + i] = x
        out[TABLE_F + i] = y
    return out
