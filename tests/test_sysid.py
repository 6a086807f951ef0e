"""flightsim sysid (issue 9 item 1): H1 and coherence, the rational fit, the plants' known transfer functions,
incoherent data, and the fitted model as a plant configuration.

Tolerances of the plant tests (60 s of 0.01 V RMS noise at 500 Hz, 10 s Welch segments, 11 averages): the
pitch servo's double pole pair is ill-conditioned (a coefficient error e moves a double root by ~sqrt(e)),
so each fitted pair may split from the other by a few per cent while the double mode they form,
(s^2 + 2 zeta wn s + wn^2)^2 = s^4 + 4 zeta wn s^3 + ... + wn^4, is sharp: wn = c0^(1/4) within 1 %,
zeta = c3 / (4 wn) within 3 %; each pair within 4 % (wn) and 8 % (zeta).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from cueing.plant import PLANT_MODELS, build_plant
from cueing.presets import load_config
from flightsim.design import sysid
from flightsim.cli import main
from flightsim.cli.sysid import MODELS
from flightsim.errors import FlightsimError

RATE_HZ = 500.0
DURATION_S = 60.0
ARGS = ["--rate-hz", str(RATE_HZ), "--duration-s", str(DURATION_S)]


def _run(model: str, seed: int = 0, settings=()):
    cfg = load_config("final", [f"plant.model={model}", *settings]).plant
    dt = 1.0 / RATE_HZ
    u = sysid.band_noise(int(DURATION_S * RATE_HZ), dt, sysid.BAND_HZ, 0.01, seed)
    run = sysid.excite_plant(cfg, u, dt)
    return cfg, u, run


@pytest.fixture(scope="module")
def rigid():
    cfg, u, run = _run("rigid-beam")
    return cfg, u, run, sysid.identify(u, run.accel_meas_v, 1.0 / RATE_HZ, delay_frames=0.5)


def _double_mode(den):
    wn = den[-1] ** 0.25
    return wn, den[1] / (4.0 * wn)


def test_models_listed_for_help_are_the_plants():
    assert MODELS == PLANT_MODELS


def test_band_noise_is_in_band_with_the_rms_asked():
    dt = 1e-3
    x = sysid.band_noise(20000, dt, (2.0, 5.0), 0.3, 7)
    assert np.sqrt(np.mean(x * x)) == pytest.approx(0.3, rel=1e-12)
    spec = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(x.size, dt)
    assert spec[(f < 2.0) | (f > 5.0)].max() < 1e-20 * spec.max()
    assert np.array_equal(x, sysid.band_noise(20000, dt, (2.0, 5.0), 0.3, 7))


def test_h1_of_a_delayed_gain_is_exact():
    """y[k] = -2 u[k-3]: H1 = -2 exp(-j w 3 dt) and coherence 1 (checks the conj(X) Y convention of eq. 3.1)."""
    dt = 0.01
    u = np.random.default_rng(1).standard_normal(40000)
    y = np.zeros_like(u)
    y[3:] = -2.0 * u[:-3]
    fr = sysid.frequency_response(u, y, dt, 5.0)
    sel = (fr.f_hz > 0.5) & (fr.f_hz < 40.0)
    want = -2.0 * np.exp(-1j * 2 * np.pi * fr.f_hz[sel] * 3 * dt)
    assert np.max(np.abs(fr.h[sel] - want)) < 0.02
    assert fr.coherence[sel].min() > 0.99


def test_fit_recovers_exact_data_and_the_criterion_its_order():
    """Noise-free samples of a known third-order H(s) with a zero: the fit is exact, the criterion picks (1, 3)."""
    num = np.array([40.0, 120.0])
    den = np.array([1.0, 14.0, 265.0, 1250.0])  # (s + 5)(s^2 + 9 s + 250)
    w = np.geomspace(0.5, 150.0, 200)
    h = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    weights = sysid.coherence_weights(h, np.full(w.size, 0.999), 20)
    fit = sysid.fit_rational(w, h, weights, 1, 3)
    assert np.allclose(fit.num, num, rtol=1e-8) and np.allclose(fit.den, den, rtol=1e-8)
    best, table = sysid.choose_order(w, h, weights)
    assert (len(best.num) - 1, len(best.den) - 1) == (1, 3)
    assert len(table) == sum(n + 1 for n in range(1, sysid.MAX_DEN_ORDER + 1))


def test_rigid_beam_fit_recovers_the_pitch_mode(rigid):
    cfg, _, run, ident = rigid
    assert run.rate_limited_frames == 0 and run.travel_limited_frames == 0
    fit = ident.fit
    assert (len(fit.num) - 1, len(fit.den) - 1) == (2, 4)  # s^2 wn^4 k / (s^2 + 2 zeta wn s + wn^2)^2
    wn, zeta = _double_mode(fit.den)
    assert wn == pytest.approx(cfg.pitch_wn_rad_s, rel=0.01)
    assert zeta == pytest.approx(cfg.pitch_zeta, rel=0.03)
    pairs = sysid.modes(fit.poles)
    assert len(pairs) == 2
    for p in pairs:
        assert p["wn_rad_s"] == pytest.approx(45.0, rel=0.04) and p["zeta"] == pytest.approx(0.55, rel=0.08)
    k_true = build_plant(cfg, 1.0 / RATE_HZ).pitch_accel_tf()[0][0]
    assert fit.num[0] == pytest.approx(k_true, rel=0.02)


def test_origin_zeros_are_held_exactly(rigid):
    _, u, run, _ = rigid
    ident = sysid.identify(u, run.accel_meas_v, 1.0 / RATE_HZ, delay_frames=0.5, origin_zeros=2)
    fit = ident.fit
    assert (len(fit.num) - 1, len(fit.den) - 1) == (2, 4) and fit.num[1] == 0.0 and fit.num[2] == 0.0
    wn, zeta = _double_mode(fit.den)
    assert wn == pytest.approx(45.0, rel=0.01) and zeta == pytest.approx(0.55, rel=0.03)


def test_identified_plant_fit_recovers_eq_3_4():
    """H_id = K s / (s^4 + 99 s^3 + 6500 s^2 + 200500 s + 4101000) (eq. 3.4 / App. B tf4, K calibrated): the
    identified plant without its low-frequency extension (crossover 0)."""
    cfg, u, run = _run("identified", seed=3, settings=["plant.identified_crossover_rad_s=0"])
    ident = sysid.identify(u, run.accel_meas_v, 1.0 / RATE_HZ, delay_frames=0.5)
    fit = ident.fit
    assert (len(fit.num) - 1, len(fit.den) - 1) == (1, 4)
    num, den = build_plant(cfg, 1.0 / RATE_HZ).pitch_accel_tf()
    assert fit.num[0] == pytest.approx(num[0], rel=0.02)
    assert abs(fit.num[1]) < 0.05 * abs(fit.num[0]) * 2 * np.pi * sysid.BAND_HZ[0]  # the zero stays near s = 0
    want = sysid.modes(np.roots(den))  # -25.10 +- 37.22j and -24.40 +- 37.94j
    got = sysid.modes(fit.poles)
    for g, t in zip(sorted(got, key=lambda m: m["zeta"]), sorted(want, key=lambda m: m["zeta"])):
        assert g["wn_rad_s"] == pytest.approx(t["wn_rad_s"], rel=0.04)
        assert g["zeta"] == pytest.approx(t["zeta"], rel=0.08)
    w = np.geomspace(2.0, 150.0, 50)
    h_true = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    assert np.max(np.abs(fit.response(w) / h_true - 1.0)) < 0.03


def test_the_default_identified_plant_is_fitted_as_it_is_in_the_band():
    """With its second origin zero below the band (pole at 0.0628 rad/s, 10 % of H_id at the band's edge) the
    fit follows the plant's full response, not eq. 3.4 alone: within 3 % over the band."""
    cfg, u, run = _run("identified", seed=3)
    fit = sysid.identify(u, run.accel_meas_v, 1.0 / RATE_HZ, delay_frames=0.5).fit
    w = np.geomspace(2.0 * np.pi * sysid.BAND_HZ[0], 150.0, 60)
    num, den = build_plant(cfg, 1.0 / RATE_HZ).pitch_accel_tf()
    h_true = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    assert np.max(np.abs(fit.response(w) / h_true - 1.0)) < 0.03


def test_incoherent_data_is_an_error_not_a_fit():
    rng = np.random.default_rng(0)
    u, y = rng.standard_normal(20000), rng.standard_normal(20000)
    with pytest.raises(FlightsimError, match="incoherent data"):
        sysid.identify(u, y, 0.01, (0.1, 25.0), 10.0)


def test_noisy_sensor_leaves_no_usable_band(capsys, tmp_path):
    out = tmp_path / "fit.toml"
    code = main(["sysid", "rigid-beam", *ARGS, "--duration-s", "30", "--band", "0.1,1",
                 "--set", "plant.sensor.noise_v_rms=1.0",
                 "--out", str(out), "--record", str(tmp_path / "run.csv"), "--plot", str(tmp_path / "b.png")])
    cap = capsys.readouterr()
    assert code == 2 and "Traceback" not in cap.err
    assert cap.err.count("\n") == 1 and "incoherent data" in cap.err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_saturating_amplitude_is_refused(capsys):
    code = main(["sysid", "rigid-beam", "--rate-hz", "200", "--duration-s", "25", "--amplitude-v", "1"])
    cap = capsys.readouterr()
    assert code == 2 and "rate limit" in cap.err and cap.err.count("\n") == 1


@pytest.mark.parametrize("argv, words", [
    (["sysid", "nosuch"], "not a plant model"),
    (["sysid", "rigid-beam", "--band", "25,0.1"], "need 0 < low < high"),
    (["sysid", "rigid-beam", "--band", "0.1"], "LOW,HIGH"),
    (["sysid", "rigid-beam", "--rate-hz", "40"], "Nyquist"),
    (["sysid", "rigid-beam", "--order", "9"], "1 to 8"),
    (["sysid", "rigid-beam", "--out", "x.json"], "*.toml"),
    (["sysid", "missing.csv"], "file not found"),
])
def test_bad_arguments_are_one_line(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1


def test_out_is_a_plant_configuration_and_the_record_reidentifies(capsys, tmp_path):
    """--out loads through --config's reader as an 'lti' plant equal to the fit; --set lines give the same plant;
    the --record table, identified as a recording, gives the same model."""
    out, rec = tmp_path / "fit.toml", tmp_path / "run.csv"
    assert main(["sysid", "identified", *ARGS, "--json", "--out", str(out), "--record", str(rec)]) == 0
    r = json.loads(capsys.readouterr().out)
    cfg = load_config(str(out))
    assert cfg.plant.model == "lti"
    assert cfg.plant.lti_num == tuple(r["num"]) and cfg.plant.lti_den == tuple(r["den"])
    assert load_config("final", r["set"]).plant == cfg.plant
    build_plant(cfg.plant, 1.0 / 60.0)
    assert main(["sysid", str(rec), "--json", "--delay-frames", "0.5"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert np.allclose(again["den"], r["den"], rtol=1e-6) and np.allclose(again["num"], r["num"], rtol=1e-6)


def test_plot_is_written(tmp_path, rigid, capsys):
    ident = rigid[3]
    path = tmp_path / "bode.png"
    with open(path, "wb") as f:
        sysid.bode_plot(ident, f, "test")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_overridden_plant_is_what_is_identified(capsys):
    """--set moves the servo mode (30 rad/s, zeta 0.4): the fit follows it, not the 45 rad/s default."""
    assert main(["sysid", "rigid-beam", *ARGS, "--set", "plant.pitch_wn_rad_s=30", "--set", "plant.pitch_zeta=0.4",
                 "--origin-zeros", "2", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    wn, zeta = _double_mode(r["den"])
    assert wn == pytest.approx(30.0, rel=0.01) and zeta == pytest.approx(0.4, rel=0.03)
    assert [p["wn_rad_s"] for p in r["model"]["poles"]] == pytest.approx([30.0, 30.0], rel=1e-6)
