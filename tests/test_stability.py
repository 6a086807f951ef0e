"""Closed-loop calibration: with the default plant every configuration the pilot
flew (22 presets) and ``final`` runs stable; with a purely kinematic
accelerometer path (0.5 V/g, path gain 1) exactly the five presets that
docs/architecture.md names go unstable."""

from __future__ import annotations

import numpy as np
import pytest

from cueing.analysis import STABILITY_MARGIN, closed_loop_poles
from cueing.config import G_FPS2
from cueing.presets import load_config, thesis_preset_names
from flightsim.replay import replay
from maneuvers import histories
from maneuvers.frames import FrameTable, level_flight

ALL = thesis_preset_names()
UNSTABLE_WITH_KINEMATIC_PATH = {"fc1/af1-1", "fc1/af1-4", "fc1/af2-2", "fc2/af1-1", "fc2/af2-2"}


def _qbar(name: str) -> float:
    return 411.0 if name.startswith("fc2") else 134.0


def _radius(name: str, extra=(), qbar=None) -> float:
    return float(np.max(np.abs(closed_loop_poles(load_config(name, list(extra)),
                                                 qbar_psf=_qbar(name) if qbar is None else qbar))))


@pytest.mark.parametrize("name", ALL)
def test_every_configuration_is_stable_with_the_default_plant(name):
    assert _radius(name) <= 1.0 + STABILITY_MARGIN


@pytest.mark.parametrize("qbar", [100.0, 134.0, 272.5, 411.0, 500.0])
def test_final_is_stable_across_its_schedule(qbar):
    assert _radius("final", qbar=qbar) <= 1.0 + STABILITY_MARGIN


def test_kinematic_accelerometer_path_destabilises_exactly_five_presets():
    unstable = {n for n in ALL if n != "final"
                and _radius(n, ["plant.sensor.sensitivity_v_per_g=0.5"]) > 1.0 + STABILITY_MARGIN}
    assert unstable == UNSTABLE_WITH_KINEMATIC_PATH


def _excitation(qbar: float) -> FrameTable:
    """Steps of a_z, a chirp from 0.1 to 25 rad/s at 0.1 g, then 20 s of trimmed flight."""
    base = level_flight(60.0, 60.0, qbar)
    t = base["t_s"]
    az = base["az_fps2"] - 0.1 * G_FPS2 * ((t >= 2.0) & (t < 5.0))
    w0, w1, dur = 0.1, 25.0, 32.0
    tt = np.clip(t - 8.0, 0.0, dur)
    az = az + 0.1 * G_FPS2 * np.sin(w0 * tt + (w1 - w0) / (2 * dur) * tt**2) * ((t >= 8.0) & (t < 40.0))
    return base.with_columns({"az_fps2": az})


def _tail_accel_rms(tab: FrameTable) -> float:
    f_up = -tab["az_cab_fps2"] - G_FPS2 * np.cos(np.radians(tab["theta_meas_deg"])) * np.cos(
        np.radians(tab["phi_meas_deg"]))
    return float(np.sqrt(np.mean(f_up[-600:] ** 2)))


@pytest.mark.parametrize("fc", ["fc1", "fc2"])
def test_chirp_and_steps_run_stable_in_closed_loop(fc):
    names = [n for n in ALL if n.startswith(fc)] + ["final"]
    tabs, sums = replay(_excitation(_qbar(names[0])), [load_config(n) for n in names])
    for name, tab, s in zip(names, tabs, sums):
        assert s.frames_fault == 0 and s.frames_pitch_clamped == 0, name
        assert s.max_abs_theta_cmd_deg < 20.0, name  # inside the physical travel
        assert _tail_accel_rms(tab) < 0.1, name  # settled once the excitation stops


def test_the_simulation_criterion_sees_the_kinematic_instability():
    tabs, sums = replay(_excitation(134.0), [load_config("fc1/af1-4", ["plant.sensor.sensitivity_v_per_g=0.5"])])
    assert sums[0].max_abs_theta_cmd_deg >= 20.0 or _tail_accel_rms(tabs[0]) > 0.1


@pytest.mark.parametrize("fc", ["fc1", "fc2"])
def test_shipped_histories_run_without_fault_and_final_without_railing(fc):
    # The recorded flights hold a steady a_z of -g cos(theta) (about +0.4 ft/s^2 off -g at FC I's 8 deg
    # attitude): fc1/af1-2's first-order in-loop washout ramps on such an offset to the pitch clamp (the
    # long-run DC behaviour docs/cueing.md describes), so railing is asserted for final only.
    names = [n for n in ALL if n.startswith(fc)] + ["final"]
    _, sums = replay(histories.load(fc), [load_config(n) for n in names])
    for s in sums:
        assert s.frames_fault == 0, s.name
        assert np.isfinite(s.corr_az), s.name
    assert sums[-1].frames_pitch_clamped == 0


def test_every_configuration_is_stable_with_the_identified_plant():
    """H_xy (eq. 3.4) with its gain calibrated to the beam at 1 Hz closes the same loops stably."""
    radii = {n: _radius(n, ["plant.model=identified"]) for n in ALL}
    assert max(radii.values()) <= 1.0 + STABILITY_MARGIN, radii
