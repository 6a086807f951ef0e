"""Options beyond the thesis, each shown to buy what it promises, on the listing's own chain
(``LISTING_EXACT``: the project's default deviations off, so each option is seen alone)."""

from __future__ import annotations

import numpy as np
import pytest

from cueing.batch import reset_batch, run_open_loop, step_batch
from cueing.config import G_FPS2, R2D
from cueing.core import compile_params
from cueing.layout import (N_INPUTS, N_OUTPUTS, N_STATE, O_PSI_CMD_DEG, O_THETA_CMD_DEG, S_IERR_FPS2S, U_ACCEL_MEAS_V, U_AY_FPS2, U_AZ_FPS2, U_QBAR_PSF,
                           U_THETA_MEAS_DEG)
from cueing.presets import LISTING_EXACT, load_config

DT = 1.0 / 60.0


def _run(cfg, u):
    out = np.zeros((1, u.shape[0], N_OUTPUTS))
    run_open_loop(compile_params(cfg, DT)[None, :], u, out)
    return out[0]


def _step_inputs(seconds: float, step_at_s: float = 1.0, daz=0.0, day=0.0) -> np.ndarray:
    n = int(seconds / DT)
    t = np.arange(n) * DT
    u = np.zeros((n, N_INPUTS))
    u[:, U_AZ_FPS2] = -G_FPS2 + daz * (t >= step_at_s)
    u[:, U_AY_FPS2] = day * (t >= step_at_s)
    u[:, U_QBAR_PSF] = 134.0
    u[:, U_ACCEL_MEAS_V] = 0.5
    return u


CW = ["heave.algorithm=CW", "heave.sc2=0.1", "heave.tau_il_s=1.0", "schedule.enabled=false", *LISTING_EXACT]


def test_first_order_washout_leaves_a_sustained_step_ramping():
    """Thesis behaviour: tau s/(tau s+1) then 1/s^2 turns a step into a constant rate."""
    out = _run(load_config("final", CW), _step_inputs(10.0, daz=-0.2 * G_FPS2))
    assert out[-1, O_THETA_CMD_DEG] < 40.0  # not yet in the clamp
    rate = (out[-1, O_THETA_CMD_DEG] - out[-121, O_THETA_CMD_DEG]) / 2.0
    expected = 1.0 * 0.1 * 0.2 * G_FPS2 * R2D / 12.0  # tau Sc2 da R2D / X_BEAM, deg/s
    assert rate == pytest.approx(expected, rel=0.03)


def test_second_order_washout_settles_at_an_offset():
    """s^2/(s^2+2 zeta w s+w^2) then 1/s^2: position settles at Sc2 da R2D/(X_BEAM w^2)."""
    out = _run(load_config("final", CW + ["heave.washout_order=2"]), _step_inputs(40.0, daz=-0.2 * G_FPS2))
    offset = 0.1 * 0.2 * G_FPS2 * R2D / 12.0 / 1.0**2
    assert out[-1, O_THETA_CMD_DEG] == pytest.approx(offset, rel=0.01)
    assert abs(out[-1, O_THETA_CMD_DEG] - out[-600, O_THETA_CMD_DEG]) < 0.01


@pytest.mark.parametrize("zeta,wb", [(1.0, 0.0), (0.7, 0.5)])
def test_third_order_washout_returns_the_cab_to_neutral(zeta, wb):
    cfg = load_config("final", CW + ["heave.washout_order=3", f"heave.washout_zeta={zeta}",
                                     f"heave.washout_wb_rad_s={wb}"])
    out = _run(cfg, _step_inputs(60.0, daz=-0.2 * G_FPS2))
    assert out[:, O_THETA_CMD_DEG].max() > 0.5  # the onset cue is there
    assert abs(out[-1, O_THETA_CMD_DEG]) < 0.02


def test_third_order_sway_washout_returns_yaw_to_neutral():
    u = _step_inputs(60.0, day=0.2 * G_FPS2)
    first = _run(load_config("final", CW), u)[:, O_PSI_CMD_DEG]
    third = _run(load_config("final", CW + ["sway.washout_order=3"]), u)[:, O_PSI_CMD_DEG]
    assert abs(first[-1]) == pytest.approx(10.0)  # order 1 ramps into the yaw clamp
    assert np.abs(third).max() > 0.3 and abs(third[-1]) < 0.02


def _time_to_leave_clamp(anti_windup: bool) -> float:
    """Pull for 20 s (into the +40 deg clamp), then push as hard: seconds until the command leaves it."""
    n = int(50 / DT)
    t = np.arange(n) * DT
    u = _step_inputs(50.0)
    u[:, U_AZ_FPS2] = -G_FPS2 - 0.3 * G_FPS2 * ((t >= 1.0) & (t < 21.0)) + 0.3 * G_FPS2 * (t >= 21.0)
    cfg = load_config("final", CW + [f"options.anti_windup={str(anti_windup).lower()}"])
    th = _run(cfg, u)[:, O_THETA_CMD_DEG]
    assert th[int(20.5 / DT)] == 40.0
    left = np.flatnonzero((t > 21.0) & (th < 40.0))
    return float(t[left[0]] - 21.0) if left.size else float("inf")


def test_anti_windup_lets_the_command_leave_the_clamp_promptly():
    without, with_aw = _time_to_leave_clamp(False), _time_to_leave_clamp(True)
    assert without > 5.0  # the wound-up integrators hold the cab at the clamp
    assert with_aw < 1.5 and with_aw < 0.2 * without


def test_anti_windup_stops_the_error_integral_behind_the_clamp():
    """AF with KI > 0 and a steady accelerometer offset (Section 4.4.2's drift)."""
    def ierr_after(aw: bool) -> tuple[float, float]:
        cfg = load_config("fc1/af1-1", [*LISTING_EXACT, "heave.ki_per_s=2.5", f"options.anti_windup={str(aw).lower()}"])
        p = compile_params(cfg, DT)[None, :]
        s = np.zeros((1, N_STATE))
        u = _step_inputs(1.0)[:1].copy()
        out = np.zeros((1, N_OUTPUTS))
        reset_batch(p, s, u)
        history = []
        for k in range(int(60 / DT)):
            u[0, U_ACCEL_MEAS_V] = 0.5 if k < 100 else 0.49  # 10 mV drift after calibration
            step_batch(p, s, u, out)
            history.append(s[0, S_IERR_FPS2S])
        return history[int(30 / DT)], history[-1]

    mid, end = ierr_after(False)
    assert abs(end) > 1.8 * abs(mid)  # winds up linearly
    mid_aw, end_aw = ierr_after(True)
    assert abs(end_aw - mid_aw) < 0.1 * abs(end - mid)  # (nearly) frozen while clamped
    assert abs(end_aw) < 0.5 * abs(end)


def test_soft_limit_table_stops_upward_cues_near_travel():
    """A pitch-up table reaching 0 at 10 deg measured stops further upward acceleration cues."""
    u = _step_inputs(6.0, daz=-0.3 * G_FPS2)
    u[:, U_THETA_MEAS_DEG] = 12.0
    free = _run(load_config("final", CW), u)[:, O_THETA_CMD_DEG]
    soft = _run(load_config("final", CW + ["softlimit.pitch_up=[[0.0, 1.0], [10.0, 0.0]]"]), u)[:, O_THETA_CMD_DEG]
    assert free.max() > 1.0
    assert soft.max() <= 0.0
    # downward cues still pass with a pitch-up table
    u[:, U_AZ_FPS2] = -G_FPS2 + 0.3 * G_FPS2 * (np.arange(u.shape[0]) * DT >= 1.0)
    assert _run(load_config("final", CW + ["softlimit.pitch_up=[[0.0, 1.0], [10.0, 0.0]]"]), u)[:, O_THETA_CMD_DEG].min() < -1.0


def test_listing_startup_kick_versus_settled_default():
    """Spec 'Deviations': with the listing's reset FC1/CW-1 at a steady trimmed a_z drifts to the 40 deg clamp."""
    u = _step_inputs(30.0)
    listing = _run(load_config("fc1/cw-1", [*LISTING_EXACT, "options.startup=listing"]), u)[:, O_THETA_CMD_DEG]
    settled = _run(load_config("fc1/cw-1", LISTING_EXACT), u)[:, O_THETA_CMD_DEG]
    assert listing[-1] == 40.0
    assert np.all(settled == 0.0)
