"""Configurations: thesis presets as data, validation, TOML round trip, overrides, schedule."""

from __future__ import annotations

import numpy as np
import pytest

from cueing.batch import run_open_loop
from cueing.config import CueingConfig
from cueing.core import compile_params
from cueing.errors import ConfigError
from cueing.layout import N_INPUTS, N_OUTPUTS, O_KP, O_SC2, U_ACCEL_MEAS_V, U_AZ_FPS2, U_QBAR_PSF
from cueing.presets import load_config, preset_rating, thesis_preset_names
from cueing.typedconfig import assignments_to_mapping, from_mapping
from flightsim.configio import to_toml

# Gutridge Tables 5.1-5.6: (algorithm, KP or Sc2, tau_IL, tau_OL)
THESIS = {
    "fc1/af1-1": ("AF1", 2.5, 0.3), "fc1/af1-2": ("AF1", 1.5, 1.0), "fc1/af1-3": ("AF1", 1.2, 0.8),
    "fc1/af1-4": ("AF1", 7.0, 0.06),
    "fc1/af2-1": ("AF2", 1.0, 4.0, 2.0), "fc1/af2-2": ("AF2", 5.5, 1.0, 0.02),
    "fc1/cw-1": ("CW", 0.6, 0.15), "fc1/cw-2": ("CW", 0.08, 1.0), "fc1/cw-3": ("CW", 0.025, 2.0),
    "fc1/cw-4": ("CW", 1.4, 0.05),
    "fc2/af1-1": ("AF1", 25.0, 0.02), "fc2/af1-2": ("AF1", 0.6, 0.5), "fc2/af1-3": ("AF1", 0.3, 1.0),
    "fc2/af1-4": ("AF1", 0.5, 0.3),
    "fc2/af2-1": ("AF2", 0.5, 2.0, 1.0), "fc2/af2-2": ("AF2", 4.0, 1.0, 0.1), "fc2/af2-3": ("AF2", 0.5, 6.0, 1.0),
    "fc2/cw-1": ("CW", 0.1, 0.3), "fc2/cw-2": ("CW", 0.25, 0.1), "fc2/cw-3": ("CW", 0.1, 0.2),
    "fc2/cw-4": ("CW", 0.025, 1.0), "fc2/cw-5": ("CW", 0.075, 0.4),
}
# overall pilot ratings, Tables 5.7 and 5.9
RATINGS = {"fc1/af1-1": 1, "fc1/af1-2": 1, "fc1/cw-1": 1, "fc1/cw-2": 2, "fc1/af2-1": 3, "fc1/af2-2": 2,
           "fc1/af1-3": 2, "fc1/af1-4": 1, "fc1/cw-3": 1, "fc1/cw-4": 1, "fc2/af1-1": 2, "fc2/af1-2": 3,
           "fc2/cw-1": 3, "fc2/cw-2": 2, "fc2/af2-1": 1, "fc2/af2-2": 2, "fc2/af1-3": 1, "fc2/af1-4": 1,
           "fc2/cw-3": 1, "fc2/cw-4": 1, "fc2/cw-5": 2, "fc2/af2-3": 3}


def test_all_thesis_presets_are_shipped_with_their_table_values():
    assert sorted(thesis_preset_names()) == sorted(list(THESIS) + ["final"])
    for name, row in THESIS.items():
        cfg = load_config(name)
        h = cfg.heave
        assert h.algorithm == row[0] and h.tau_il_s == row[2], name
        if row[0] == "CW":
            assert h.sc2 == row[1]
        else:
            assert (h.kp, h.sc2) == (row[1], 0.1)
        if row[0] == "AF2":
            assert h.tau_ol_s == row[3]
        assert not cfg.schedule.enabled, name
        assert preset_rating(name) == RATINGS[name]


def test_final_is_af1_scheduled_from_2_5_to_0_6():
    cfg = load_config("final")
    assert (cfg.heave.algorithm, cfg.heave.tau_il_s) == ("AF1", 0.3)
    s = cfg.schedule
    assert s.enabled and (s.qbar_lo_psf, s.kp_lo, s.qbar_hi_psf, s.kp_hi) == (134.0, 2.5, 411.0, 0.6)


def _scheduled(cfg, qbar: np.ndarray) -> np.ndarray:
    u = np.zeros((qbar.size, N_INPUTS))
    u[:, U_AZ_FPS2] = -32.174
    u[:, U_QBAR_PSF] = qbar
    u[:, U_ACCEL_MEAS_V] = 0.5
    out = np.zeros((1, qbar.size, N_OUTPUTS))
    run_open_loop(compile_params(cfg, 1 / 60)[None, :], u, out)
    return out[0]


def test_gain_schedule_section_5_5_2():
    q = np.array([134.0, 272.5, 411.0, 500.0, 100.0, 411.0, 300.0])
    kp = _scheduled(load_config("final"), q)[:, O_KP]
    assert kp[0] == pytest.approx(2.5, abs=1e-3)
    assert kp[1] == pytest.approx(1.55, abs=1e-3)
    assert kp[3] == pytest.approx(0.6, abs=1e-3)  # held above 411 psf
    assert kp[4] == pytest.approx(2.5 + 34 / 277 * 1.9, abs=1e-3)  # no floor below 134 psf
    assert kp[5] == kp[4]  # unchanged at exactly 411 psf
    # the listing's rounded constants against the exact line
    exact = _scheduled(load_config("final", ["schedule.listing_constants=false"]), q)[:, O_KP]
    assert exact[0] == pytest.approx(2.5, abs=1e-12) and exact[3] == pytest.approx(0.6, abs=1e-12)
    assert abs(kp[0] - exact[0]) > 1e-4


def test_cw_schedules_sc2_not_kp():
    out = _scheduled(load_config("fc1/cw-2", ["schedule.enabled=true", "schedule.sc2_lo=0.08",
                                              "schedule.sc2_hi=0.025"]), np.array([134.0, 411.5]))
    assert out[0, O_SC2] == pytest.approx(0.08, abs=1e-4) and out[1, O_SC2] == pytest.approx(0.025, abs=1e-4)
    assert out[0, O_KP] == out[1, O_KP] == 1.5


@pytest.mark.parametrize("setting,field", [
    ("heave.tau_il_s=0", "heave.tau_il_s"),
    ("heave.tau_ol_s=-2", "heave.tau_ol_s"),
    ("surge.tau_lp_s=0", "surge.tau_lp_s"),
    ("heave.algorithm=PID", "heave.algorithm"),
    ("heave.kp=fast", "heave.kp"),
    ("heave.washout_order=4", "heave.washout_order"),
    ("heave.kpp=1", "heave.kpp"),
    ("bogus=1", "bogus"),
    ("tilt.enabled=1", "tilt.enabled"),
    ("limits.pitch_min_deg=5", "limits.pitch_min_deg"),
    ("schedule.qbar_hi_psf=100", "schedule.qbar_hi_psf"),
    ("softlimit.roll=[[10.0, 1.0], [5.0, 0.5]]", "softlimit.roll"),
    ("plant.pitch_zeta=0", "plant.pitch_zeta"),
    ("plant.sensor.noise_v_rms=-1", "plant.sensor.noise_v_rms"),
])
def test_invalid_values_are_rejected_naming_the_field(setting, field):
    with pytest.raises(ConfigError) as exc:
        load_config("final", [setting])
    assert exc.value.field == field
    assert field in str(exc.value)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(ConfigError, match="fc2/cw-5"):
        load_config("fc3/af1-1")


def test_toml_round_trip_and_base(tmp_path):
    cfg = load_config("fc2/af2-3", ["heave.washout_order=3", "softlimit.pitch_up=[[10.0, 1.0], [20.0, 0.0]]"])
    f = tmp_path / "full.toml"
    f.write_text(to_toml(cfg))
    assert load_config(str(f)) == cfg
    g = tmp_path / "mine.toml"
    g.write_text('base = "fc1/cw-3"\nname = "mine"\n[heave]\nsc2 = 0.05\n')
    mine = load_config(str(g))
    assert mine.name == "mine" and mine.heave.sc2 == 0.05 and mine.heave.tau_il_s == 2.0


def test_bad_toml_file_errors_name_the_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[heave\nkp = 1")
    with pytest.raises(ConfigError, match="bad.toml"):
        load_config(str(f))
    f.write_text("[heave]\nkp = true\n")
    with pytest.raises(ConfigError, match="heave.kp"):
        load_config(str(f))
    with pytest.raises(ConfigError, match="not found"):
        load_config(str(tmp_path / "missing.toml"))


def test_assignment_values_are_read_as_toml():
    m = assignments_to_mapping(["heave.kp=3", "tilt.enabled=true", "heave.algorithm=CW", "a.b=[1, 2]"])
    assert m == {"heave": {"kp": 3, "algorithm": "CW"}, "tilt": {"enabled": True}, "a": {"b": [1, 2]}}
    with pytest.raises(ConfigError):
        assignments_to_mapping(["heave.kp"])


def test_defaults_are_the_listing_values():
    cfg = from_mapping(CueingConfig, {})
    assert (cfg.limits.xmp_ft, cfg.surge.scale, cfg.sway.scale, cfg.heave.sc2, cfg.roll.scale) == (12, 0.4, 0.1, 0.1, 0.15)
    assert (cfg.surge.tau_lp_s, cfg.sway.tau_hp_s, cfg.heave.tau_il_s, cfg.heave.tau_ol_s) == (5, 1, 0.3, 4)
    assert (cfg.heave.sc1, cfg.heave.accel_lp_rad_s, cfg.heave.kp) == (50, 3, 1.5)
    assert (cfg.limits.pitch_min_deg, cfg.limits.pitch_max_deg, cfg.limits.yaw_max_deg) == (-25, 40, 10)
    assert (cfg.limits.pitch_v_per_deg, cfg.limits.roll_v_per_deg, cfg.limits.yaw_v_per_deg) == (-0.04, -0.015, 0.03)
