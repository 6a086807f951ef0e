"""The fast core against the independent literal reference, frame by frame.

The reference (tests/reference/vpi_ref.py) is a scalar transliteration of
cueing-frame-spec.md written apart from the core. Thesis-faithful mode must
reproduce it to round-off for every preset, in both start-up modes, with
every axis and the gain schedule exercised.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cueing.batch import run_open_loop
from cueing.core import compile_params
from cueing.layout import N_INPUTS, N_OUTPUTS, OUTPUT_NAMES, U_ACCEL_MEAS_V, U_AX_FPS2, U_AY_FPS2, U_AZ_FPS2, U_P_DPS, U_PHI_MEAS_DEG, U_PSI_MEAS_DEG, U_QBAR_PSF, U_THETA_MEAS_DEG
from cueing.presets import LISTING_EXACT, load_config, preset_names

try:
    from tests.reference import ALGORITHMS, run_reference
except ImportError:  # tests/ is not a package
    from reference import ALGORITHMS, run_reference

DT = 1.0 / 60.0
LISTING = list(LISTING_EXACT)  # the project's defaults deviate: cueing-frame-spec "Deviations"


def reference_params(cfg) -> dict:
    """The listing variables a configuration stands for (written from the spec, not from compile_params)."""
    h, s = cfg.heave, cfg.schedule
    p = dict(ALGORITHMS[h.algorithm])
    p.update(
        XMP=cfg.limits.xmp_ft, AXSCALE=cfg.surge.scale, AYSCALE=cfg.sway.scale, AZSCALE=h.sc2,
        PBSCALE=cfg.roll.scale, LOWRATEX=cfg.surge.tau_lp_s, LOWRATEY=cfg.sway.tau_lp_s,
        HIRATEY=cfg.sway.tau_hp_s, HIRATEZ=h.tau_il_s, HIRATEZOL=h.tau_ol_s, HIRATEPB=cfg.roll.tau_hp_s,
        TLTLIM_TH=cfg.tilt.pitch_rate_limit_dps, TLTLIM_PH=cfg.tilt.roll_rate_limit_dps,
        QDOTLIM=cfg.limits.qdot_limit_dps2, RDOTLIM=cfg.limits.rdot_limit_dps2, LPBF=h.accel_lp_rad_s,
        ACC_SCALE=h.sc1, KP=h.kp, KI=h.ki_per_s, KP_LO=s.kp_lo, KP_HI=s.kp_hi, AZSC_200=s.sc2_lo,
        AZSC_500=s.sc2_hi, ADAPT=int(s.enabled), TEST=int(cfg.accel.cos_correction), TILT=int(cfg.tilt.enabled),
        TLTLIMMODE={"output": 0, "command": 1, "off": 2}[cfg.tilt.mode],
        STARTUP=int(cfg.options.startup == "listing"),
    )
    return p


def exercise_inputs(n: int, qbar_sweep: bool) -> np.ndarray:
    """All nine inputs moving: a_z manoeuvres, a_x and a_y for tilt and yaw,
    roll rate, qbar through the schedule (hitting 411 psf exactly), and
    plausible feedback (cab angles, accelerometer volts with the cos term)."""
    t = np.arange(n) * DT
    u = np.zeros((n, N_INPUTS))
    u[:, U_AX_FPS2] = 4.0 * np.sin(0.3 * t) + 2.0 * (t > 5)
    u[:, U_AY_FPS2] = 3.0 * np.sin(0.7 * t + 0.4)
    u[:, U_AZ_FPS2] = -32.174 - 9.0 * np.sin(2.1 * t) * np.exp(-((t - 4.0) / 3.0) ** 2) + 2.5 * np.sin(5.3 * t)
    u[:, U_P_DPS] = 20.0 * np.sin(1.3 * t) * (t > 2)
    u[:, U_QBAR_PSF] = np.linspace(100.0, 450.0, n) if qbar_sweep else 134.0
    if qbar_sweep:
        u[n // 2, U_QBAR_PSF] = 411.0
    u[:, U_THETA_MEAS_DEG] = 6.0 * np.sin(0.9 * t)
    u[:, U_PHI_MEAS_DEG] = 4.0 * np.sin(0.5 * t)
    u[:, U_PSI_MEAS_DEG] = 2.0 * np.sin(0.4 * t)
    u[:, U_ACCEL_MEAS_V] = 0.5 * np.cos(np.radians(u[:, U_THETA_MEAS_DEG])) + 0.02 * np.sin(7.0 * t) + 0.01
    return u


COMPARED = {  # core output -> reference key
    "theta_cmd_deg": "PITCHPOS", "phi_cmd_deg": "ROLLPOS", "psi_cmd_deg": "YAWPOS",
    "pitch_cmd_v": "AO61", "roll_cmd_v": "AO62", "yaw_cmd_v": "AO63",
    "azhf_fps2": "AZPOUTHI", "amotz_fps2": "AMOTZ", "err_fps2": "ERR", "kp": "KP", "sc2": "AZSCALE",
    "azol_g": "AZPOUTHIOL", "accel_filt_g": "ACC_FILT_SCALE",
}


def compare(cfg, u: np.ndarray, rtol=1e-12, atol=1e-12) -> float:
    out = np.zeros((1, u.shape[0], N_OUTPUTS))
    run_open_loop(compile_params(cfg, DT)[None, :], u, out)
    keys = ("AXP", "AYP", "AZP", "PBDEG", "QBAR", "PPOS", "RPOS", "YPOS", "ACCV")
    ref = run_reference(reference_params(cfg), {k: u[:, i].tolist() for i, k in enumerate(keys)}, DT)
    worst = 0.0
    for name, key in COMPARED.items():
        got = out[0, :, OUTPUT_NAMES.index(name)]
        want = np.asarray(ref[key])
        np.testing.assert_allclose(got, want, rtol=rtol, atol=atol, err_msg=f"{cfg.name}: {name} vs {key}")
        worst = max(worst, float(np.max(np.abs(got - want))))
    return worst


@pytest.mark.parametrize("startup", ["settled", "listing"])
@pytest.mark.parametrize("name", preset_names())
def test_every_preset_matches_reference(name, startup):
    cfg = load_config(name, [*LISTING, f"options.startup={startup}"])
    u = exercise_inputs(1800, qbar_sweep=name == "final")
    assert compare(cfg, u) <= 1e-12


@pytest.mark.parametrize("mode", ["output", "command", "off"])
@pytest.mark.parametrize("algorithm", ["CW", "AF1", "AF2"])
def test_tilt_coordination_matches_reference(mode, algorithm):
    cfg = load_config("final", [*LISTING, "tilt.enabled=true", f"tilt.mode={mode}", f"heave.algorithm={algorithm}",
                                "heave.ki_per_s=0.7"])
    compare(cfg, exercise_inputs(1500, qbar_sweep=True))


def test_schedule_cw_and_rate_limits_match_reference():
    cfg = load_config("fc2/cw-4", [*LISTING, "schedule.enabled=true", "limits.qdot_limit_dps2=40",
                                   "limits.rdot_limit_dps2=15", "accel.cos_correction=false"])
    compare(cfg, exercise_inputs(1500, qbar_sweep=True))


def test_reference_comparison_can_fail():
    """A one-percent change of one parameter is seen: the comparison has teeth."""
    cfg = load_config("fc1/af1-1", LISTING)
    u = exercise_inputs(900, qbar_sweep=False)
    out = np.zeros((1, u.shape[0], N_OUTPUTS))
    run_open_loop(compile_params(load_config("fc1/af1-1", [*LISTING, "heave.kp=2.525"]), DT)[None, :], u, out)
    keys = ("AXP", "AYP", "AZP", "PBDEG", "QBAR", "PPOS", "RPOS", "YPOS", "ACCV")
    ref = run_reference(reference_params(cfg), {k: u[:, i].tolist() for i, k in enumerate(keys)}, DT)
    diff = np.abs(out[0, :, OUTPUT_NAMES.index("theta_cmd_deg")] - np.asarray(ref["PITCHPOS"]))
    assert diff.max() > 1e-3 and math.isfinite(diff.max())
