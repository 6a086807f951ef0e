"""Engage at the flight condition, neutral return and braking at the command envelope (issue 18 item 1).

Each check is against an analytic response of the chain the frame spec writes
(cueing-frame-spec "Deviations"), open loop on still feedback (accelerometer at
rest, cab at neutral) so that nothing but the heave input moves the command.
"""

import numpy as np
import pytest
from scipy import signal

from cueing.batch import run_open_loop
from cueing.constants import G_FPS2, R2D
from cueing.core import compile_params
from cueing.layout import (N_INPUTS, N_OUTPUTS, O_AZHF_FPS2, O_THETA_CMD_DEG, U_ACCEL_MEAS_V, U_AZ_FPS2,
                           U_QBAR_PSF)
from cueing.presets import load_config, preset_names

DT = 1.0 / 60.0
HZ = 60
XMP_FT = 12.0
TRIM_AZ_FC1_FPS2 = -31.832  # `flightsim trim`: FC I, alpha 8.27 deg, -g cos(alpha)
LISTING_ENVELOPE = ["limits.envelope=listing", "options.neutral_return_rad_s=0"]


def still(n, az_fps2, qbar_psf=134.0):
    """Inputs of a still cab: a_z as given, the accelerometer at its at-rest 0.5 V (1 g at 0.5 V/g)."""
    u = np.zeros((n, N_INPUTS))
    u[:, U_AZ_FPS2] = az_fps2
    u[:, U_QBAR_PSF] = qbar_psf
    u[:, U_ACCEL_MEAS_V] = 0.5
    return u


def run(cfg, u):
    out = np.zeros((1, u.shape[0], N_OUTPUTS))
    run_open_loop(compile_params(cfg, DT)[None, :], u, out)
    return out[0]


def test_listing_reference_ramps_at_the_predicted_rate_on_trimmed_input():
    """The listing's AZP/g + 1 on FC I's trimmed a_z: ERR = a_z + g = 0.342 ft/s^2, a constant pitch
    rate -R2D/XMP tau_IL Sc2 KP ERR = -0.1225 deg/s (the loop sees no pitch position); the Euler
    washout's step response passes the area (tau_IL - dt) of the continuous tau_IL."""
    cfg = load_config("fc1/af1-1", ["options.reference=listing", *LISTING_ENVELOPE])
    theta = run(cfg, still(60 * HZ, TRIM_AZ_FC1_FPS2))[:, O_THETA_CMD_DEG]
    tau_il, k = 0.3, -R2D / XMP_FT * 0.1 * 2.5 * (TRIM_AZ_FC1_FPS2 + G_FPS2)
    assert k * tau_il == pytest.approx(-0.1225, abs=5e-4)
    rate_dps = (theta[-1] - theta[-HZ - 1]) / 1.0
    assert rate_dps == pytest.approx(k * (tau_il - DT), rel=1e-3)


@pytest.mark.parametrize("name", preset_names())
def test_engaged_reference_holds_every_preset_still_at_trim(name):
    """Engaged at the trimmed a_z, a still input is no cue at all: exactly zero command for 180 s."""
    theta = run(load_config(name), still(180 * HZ, TRIM_AZ_FC1_FPS2))[:, O_THETA_CMD_DEG]
    assert np.max(np.abs(theta)) == 0.0


def test_reference_recentres_a_sustained_step_to_the_analytic_offset():
    """CW, no neutral return: a step of 1 ft/s^2 reaches the washout as e^(-t/tau_ref) and leaves the
    final offset of (1/s^2) tau_IL s/(tau_IL s + 1) Sc2 tau_ref/(tau_ref s + 1): -R2D/XMP Sc2 tau_IL tau_ref."""
    tau_ref = 20.0
    cfg = load_config("fc1/cw-3", [*LISTING_ENVELOPE, f"options.reference_tau_s={tau_ref}"])
    u = still(400 * HZ, TRIM_AZ_FC1_FPS2)
    u[10 * HZ:, U_AZ_FPS2] += 1.0
    theta = run(cfg, u)[:, O_THETA_CMD_DEG]
    want_deg = -R2D / XMP_FT * 0.025 * 2.0 * tau_ref * 1.0
    assert theta[-1] == pytest.approx(want_deg, rel=0.02)
    assert abs(theta[-1] - theta[-10 * HZ]) < 1e-3 * abs(want_deg)  # settled: no ramp


def test_neutral_return_matches_the_continuous_third_order_chain():
    """CW, reference held: theta(s)/a_z(s) = -R2D/XMP Sc2 tau s/(tau s + 1) / (s^2 + 2 z w s + w^2),
    simulated continuously (scipy.signal) against the frame kernel; the cab comes back to neutral."""
    w, z, sc2, tau = 0.15, 0.7, 0.025, 2.0
    cfg = load_config("fc1/cw-3", ["options.reference_tau_s=1e12", f"options.neutral_return_rad_s={w}",
                                   f"options.neutral_return_zeta={z}"])
    n = 120 * HZ
    u = still(n, TRIM_AZ_FC1_FPS2)
    u[HZ:, U_AZ_FPS2] += 2.0
    theta = run(cfg, u)[:, O_THETA_CMD_DEG]
    k = -R2D / XMP_FT * sc2
    sys = signal.lti([k * tau, 0.0], np.polymul([tau, 1.0], [1.0, 2.0 * z * w, w * w]))
    t = np.arange(n) * DT
    _, want, _ = signal.lsim(sys, u[:, U_AZ_FPS2] - TRIM_AZ_FC1_FPS2, t)
    peak = np.max(np.abs(want))
    assert peak > 1.0
    assert np.max(np.abs(theta - want)) < 0.02 * peak
    assert abs(theta[-1]) < 0.05 * peak  # back toward neutral (the listing's 1/s^2 would hold the peak)


def _pushed_to_the_stop(extra):
    """CW at a high gain, no neutral return: a long +a_z push drives pitch down onto the limit, then
    a long pull lifts it off again."""
    cfg = load_config("fc1/cw-1", ["options.neutral_return_rad_s=0", "options.reference_tau_s=1e12", *extra])
    u = still(40 * HZ, TRIM_AZ_FC1_FPS2)
    u[2 * HZ:12 * HZ, U_AZ_FPS2] += 6.0
    u[20 * HZ:30 * HZ, U_AZ_FPS2] -= 6.0
    out = run(cfg, u)
    return cfg, out[:, O_THETA_CMD_DEG], out[:, O_AZHF_FPS2]


def test_braking_keeps_the_command_inside_the_travel_and_never_jolts():
    cfg, theta, azhf = _pushed_to_the_stop([])
    lo, hi, _, _ = cfg.command_limits()
    assert (lo, hi) == (cfg.plant.pitch_min_deg + 1.0, cfg.plant.pitch_max_deg - 1.0)
    assert theta.min() >= lo and theta.min() == pytest.approx(lo, abs=1e-9)  # it reaches the limit and rests
    assert np.count_nonzero(np.abs(theta - lo) < 1e-9) > 2 * HZ
    acc_dps2 = np.diff(theta, 2) / DT**2
    # no more than the cue's own angular acceleration (eq. 2.1) plus the braking's
    cue_dps2 = np.abs(R2D * azhf / XMP_FT).max()
    assert np.abs(acc_dps2).max() <= cue_dps2 + cfg.limits.brake_accel_dps2 + 1e-6
    # the listing's hard clamp at the same place steps the rate: one frame of v/dt
    _, theta_c, _ = _pushed_to_the_stop(["limits.envelope=listing", f"limits.pitch_min_deg={lo}"])
    assert theta_c.min() == lo
    assert np.abs(np.diff(theta_c, 2) / DT**2).max() > 1.5 * (cue_dps2 + cfg.limits.brake_accel_dps2)


def test_every_preset_commands_inside_the_plant_travel():
    for name in preset_names():
        cfg = load_config(name)
        p_lo, p_hi, r, y = cfg.command_limits()
        pl = cfg.plant
        assert pl.pitch_min_deg < p_lo < 0.0 < p_hi < pl.pitch_max_deg
        assert r < min(-pl.roll_min_deg, pl.roll_max_deg) and y < min(-pl.yaw_min_deg, pl.yaw_max_deg)
