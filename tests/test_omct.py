"""flightsim.fidelity.omct against configurations whose response is known analytically, and the omct command."""

import csv
import json
import math

import numpy as np
import pytest

from cueing.presets import load_config
from flightsim.fidelity import omct as O
from flightsim.cli import main

DT = O.DT_S


def servo2(w, wn, zeta):
    return wn * wn / (wn * wn - w * w + 2j * zeta * wn * w)


def test_frequencies_are_the_omct_twelve():
    f = np.array(O.OMCT_FREQUENCIES_RAD_S)
    assert len(f) == 12
    assert f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(15.85, abs=0.005)
    np.testing.assert_allclose(np.diff(np.log10(f)), 0.2)  # five per decade


def test_phasor_of_a_known_sine_with_offset_and_trend():
    w = 2.0
    t = np.arange(3000) * DT
    y = 1.5 * np.cos(w * t + 0.7) + 4.0 - 0.3 * t
    assert O.phasor(y, w, DT) == pytest.approx(1.5 * np.exp(0.7j), abs=1e-9)


@pytest.mark.parametrize("w", [0.398, 1.0, 2.512])
def test_roll_is_scale_washout_and_servo(w):
    """Cab roll / aircraft roll = PBSCALE tau s/(tau s + 1) x the roll servo wn^2/(s^2 + 2 zeta wn s + wn^2)."""
    cfg = O.quiet(load_config("final", ["roll.tau_hp_s=10"]))
    h, limited = O.response(cfg, O.TESTS[1], w, 134.0)
    s = 1j * w
    want = cfg.roll.scale * (10.0 * s / (10.0 * s + 1.0)) * servo2(w, cfg.plant.roll_wn_rad_s, cfg.plant.roll_zeta)
    assert abs(h) == pytest.approx(abs(want), rel=5e-3)
    # the discrete chain leads by about half a frame (AB2 integration less the zero-order hold)
    assert math.degrees(np.angle(h / want)) == pytest.approx(0.0, abs=0.2 + math.degrees(w * DT))
    assert not limited


@pytest.mark.parametrize("w", [0.631, 1.0, 2.512, 3.981])
def test_classical_washout_heave_is_sc2_washout_and_pitch_servo(w):
    """CW: cab a_z = a_zHF through the pitch servo (the beam's L theta'' with L = X_BEAM),
    a_zHF = Sc2 tau s/(tau s + 1) a_z, times the engage reference's re-centring
    tau_ref s/(tau_ref s + 1) and the neutral return s^2/(s^2 + 2 z w s + w^2)."""
    cfg = O.quiet(load_config("fc1/cw-1", ["heave.tau_il_s=3", "heave.sc2=0.3"]))
    h, limited = O.response(cfg, O.TESTS[0], w, 134.0)
    s = 1j * w
    servo = servo2(w, cfg.plant.pitch_wn_rad_s, cfg.plant.pitch_zeta) ** 2
    op = cfg.options
    wr, zr, tau_ref = op.neutral_return_rad_s, op.neutral_return_zeta, op.reference_tau_s
    ret = s**2 / (s**2 + 2.0 * zr * wr * s + wr**2) * (tau_ref * s / (tau_ref * s + 1.0))
    want = 0.3 * (3.0 * s / (3.0 * s + 1.0)) * servo * ret
    assert abs(h) == pytest.approx(abs(want), rel=0.01)
    assert math.degrees(np.angle(h / want)) == pytest.approx(0.0, abs=7.0)  # docs/metrics.md: the discrete lead
    assert not limited


@pytest.mark.parametrize("w", [0.1, 0.251])
def test_tilt_coordination_is_scale_and_low_pass(w):
    """With tilt on, g sin(theta) / a_x = AXSCALE/(tau s + 1) x the pitch servo, and
    |g sin(phi) / a_y| = AYSCALE/|tau s + 1| x the roll servo (tau = 5 s)."""
    cfg = O.quiet(load_config("fc1/cw-1", ["tilt.enabled=true"]))
    p = cfg.plant
    lp = 1.0 / (5.0j * w + 1.0)
    h, limited = O.response(cfg, O.TESTS[2], w, 134.0)
    assert h == pytest.approx(cfg.surge.scale * lp * servo2(w, p.pitch_wn_rad_s, p.pitch_zeta) ** 2, rel=3e-3)
    assert not limited
    h, limited = O.response(cfg, O.TESTS[3], w, 134.0)
    assert abs(h) == pytest.approx(cfg.sway.scale * abs(lp * servo2(w, p.roll_wn_rad_s, p.roll_zeta)), rel=3e-3)
    assert not limited


def test_tilt_off_gives_no_response():
    rows = O.run_omct(load_config("fc1/cw-1"), ("surge_pitch",), frequencies=(1.0,))
    assert rows[0]["gain"] == 0.0 and math.isnan(rows[0]["phase_deg"])


def test_cli_help_lists_the_tests():
    from flightsim.cli import omct as cli_omct

    assert cli_omct.TESTS_HELP == ", ".join(O.TEST_NAMES)


def test_omct_command_writes_table_and_plot(tmp_path, capsys):
    out = tmp_path / "omct"
    assert main(["omct", "--config", "fc1/cw-1", "--test", "roll", "--out", str(out), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["omega_rad_s"] for r in rows] == pytest.approx(list(O.OMCT_FREQUENCIES_RAD_S))
    with open(out / "omct.csv") as f:
        table = list(csv.DictReader(f))
    assert [float(r["gain"]) for r in table] == pytest.approx([r["gain"] for r in rows], rel=1e-12)
    assert (out / "omct.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("args, words", [
    (["--test", "pitch"], ("unknown test", "heave, roll, surge_pitch, sway_roll")),
    (["--plant", "none"], ("needs a plant", "rigid-beam")),
    (["--qbar", "-5"], ("--qbar",)),
    (["--config", "nosuch"], ("unknown preset",)),
])
def test_omct_user_errors_are_one_line(args, words, capsys):
    assert main(["omct", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for w in words:
        assert w in err
