"""flightsim design (issue 9 item 2) against the thesis's own numbers (Section 4.2, App. B ClassicalPI.m).

Thesis beside this design (``flightsim design --thesis --json``, zeta 0.707, PI zero -3.1):

| quantity                        | thesis            | here      | why they differ                                    |
|---------------------------------|-------------------|-----------|----------------------------------------------------|
| final value (eq. 4.8)           | 23.96/4.101e6     | 5.8436e-6 | = 23.965/4.101e6: the thesis rounds the numerator  |
| P gain K_p (Fig. 4.6)           | 0.91              | 0.9004    | rlocfind: the thesis clicked a point on the locus; |
|                                 |                   |           | 0.91 has zeta 0.704, here the exact 0.707 crossing |
| PI gain K_p                     | 0.82              | 0.8165    | same: a click, rounded to two figures              |
| PI gain K_i = 3.1 K_p           | 2.5               | 2.531     | 3.1 x 0.82 = 2.54, printed to two figures          |
| P closed-loop steady state      | "nearly half"     | 0.4738    | K_p/(1 + K_p) of a unit-DC loop                    |
| PI closed-loop steady state     | 1 (zero error)    | 1         |                                                    |
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from cueing.presets import load_config
from flightsim.design import root_locus as D
from flightsim.cli import main
from flightsim.errors import FlightsimError

THESIS = {"final_value": 23.96 / 4.101e6, "kp_p": 0.91, "kp_pi": 0.82, "ki_pi": 2.5}


@pytest.fixture(scope="module")
def thesis():
    return D.design(D.thesis_loop(), 0.707, -3.1)


def test_thesis_numbers(thesis):
    d = thesis
    assert d.loop.final_value == pytest.approx(THESIS["final_value"], rel=5e-4)
    assert d.kp_p == pytest.approx(THESIS["kp_p"], abs=0.015)
    assert d.kp_pi == pytest.approx(THESIS["kp_pi"], abs=0.01)
    assert d.ki_pi == pytest.approx(THESIS["ki_pi"], abs=0.05)
    assert d.ki_pi == pytest.approx(3.1 * d.kp_pi, rel=1e-12)
    assert 0.45 < d.closed_loop_dc < 0.5  # Fig. 4.7: "nearly half the commanded value"
    assert d.closed_loop_dc == pytest.approx(d.kp_p / (1.0 + d.kp_p), rel=1e-9)
    assert d.closed_loop_dc_pi == pytest.approx(1.0, abs=1e-9)


def test_thesis_loop_reduces_to_eq_4_9(thesis):
    """Two exact cancellations leave 6th order with poles at the filters and H_xy's (eq. 4.9), unit DC gain."""
    import control

    ol = thesis.loop.normalised
    poles = sorted(control.poles(ol), key=lambda p: (abs(p), p.imag))
    assert len(poles) == 6 and len(control.zeros(ol)) == 0
    assert poles[0] == pytest.approx(-1 / 0.333, rel=1e-9)
    assert poles[1] == pytest.approx(-1 / 0.15, rel=1e-9)  # eq. 4.9: s + 6.66
    assert np.allclose(sorted(p.imag for p in poles[2:]), sorted(np.roots(D.THESIS_HXY[1]).imag), rtol=1e-9)
    assert float(np.real(ol(0))) == pytest.approx(1.0, rel=1e-12)
    assert min(abs(p - complex(-24.4, 37.93)) for p in poles) < 0.02  # eq. 4.9 prints -24.4 +- j37.93


def _dominant_zeta(num, den, k):
    roots = np.roots(np.polyadd(den, k * num))
    pair = min((r for r in roots if r.imag > 1e-9), key=abs, default=None)
    return -pair.real / abs(pair) if pair is not None else 1.0


def test_p_gain_matches_a_bisection_on_the_locus(thesis):
    """Second construction: bisect K until the slowest complex pair of D + K N has damping 0.707."""
    num, den = D.tf_coeffs(thesis.loop.normalised)
    lo, hi = 0.3, 3.0
    assert _dominant_zeta(num, den, lo) > 0.707 > _dominant_zeta(num, den, hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _dominant_zeta(num, den, mid) > 0.707 else (lo, mid)
    assert thesis.kp_p == pytest.approx(lo, rel=1e-9)
    assert _dominant_zeta(num, den, THESIS["kp_p"]) == pytest.approx(0.707, abs=0.005)


def test_thesis_json_has_the_keys(capsys):
    assert main(["design", "--thesis", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    for key in ("final_value", "kp_p", "kp_pi", "ki_pi", "closed_loop_dc"):
        assert isinstance(r[key], float)
    assert r["kp_p"] == pytest.approx(0.9004, abs=1e-4)
    assert r["poles_p"][0]["zeta"] == pytest.approx(0.707, abs=1e-9)


def test_configuration_gains_give_the_designed_pole_in_the_core():
    """Independent check of the assembled loop (signs, Sc1 Sc2, V/deg, g/V): the core's own closed-loop poles
    (cueing.analysis, discrete, frame delays included) with heave.kp = the designed configuration gain
    have the designed dominant pair, within what the 60 Hz frame's delays move it (5 %)."""
    from cueing.analysis import closed_loop_poles

    base = ["plant.model=identified", "schedule.enabled=false"]
    d = D.design(D.config_loop(load_config("final", base)))
    assert d.loop.final_value > 0.0  # negative-feedback sense
    want = D.pole_table(d.closed_p)[0]
    z = closed_loop_poles(load_config("final", base + [f"heave.kp={d.config_gains()['kp_p']}"]))
    z = z[np.abs(z) > 1e-6]
    s = np.log(z.astype(complex)) * 60.0
    got = min((p for p in s if p.imag > 0.5), key=lambda p: abs(p - complex(want["re"], want["im"])))
    assert abs(got) == pytest.approx(want["wn_rad_s"], rel=0.05)
    assert -got.real / abs(got) == pytest.approx(0.707, rel=0.06)


def test_identified_then_designed_equals_the_design_on_the_plant(tmp_path, capsys):
    """The chain of the thesis: sysid of the identified plant in its eq. 3.4 form (no low-frequency extension,
    crossover 0; its zero held at s = 0) written as a plant configuration, then the design on that
    configuration, gives the gains of the design on the plant's in-band model."""
    fitted = tmp_path / "fit.toml"
    assert main(["sysid", "identified", "--rate-hz", "500", "--duration-s", "60", "--origin-zeros", "1",
                 "--set", "plant.identified_crossover_rad_s=0", "--out", str(fitted)]) == 0
    capsys.readouterr()
    assert main(["design", "--config", str(fitted), "--json"]) == 0
    via_fit = json.loads(capsys.readouterr().out)
    assert via_fit["plant_model"] == "the plant's own lti model"
    direct = D.design(D.config_loop(load_config("final", ["plant.model=identified"])))
    assert via_fit["kp_p"] == pytest.approx(direct.kp_p, rel=0.01)
    assert via_fit["kp_pi"] == pytest.approx(direct.kp_pi, rel=0.01)
    assert via_fit["config_gains"]["kp_p"] == pytest.approx(direct.config_gains()["kp_p"], rel=0.01)
    # the default identified plant (its low-frequency pole-zero pair seen at the band's edge): the fit's final
    # value moves with the pair it finds there, the configuration's gain does not
    assert main(["sysid", "identified", "--rate-hz", "500", "--duration-s", "60", "--origin-zeros", "1",
                 "--out", str(fitted)]) == 0
    capsys.readouterr()
    assert main(["design", "--config", str(fitted), "--json"]) == 0
    default_fit = json.loads(capsys.readouterr().out)
    assert default_fit["config_gains"]["kp_p"] == pytest.approx(direct.config_gains()["kp_p"], rel=0.01)


def test_a_fit_without_its_origin_zeros_is_refused():
    loop_cfg = load_config("final", ["plant.model=lti", "plant.lti_num=[-6.7e4, 110.0, 7176.0]",
                                     "plant.lti_den=[1, 99, 6500, 200500, 4101000]"])
    with pytest.raises(FlightsimError, match="origin-zeros"):
        D.config_loop(loop_cfg)


def test_rigid_beams_own_loop_never_reaches_the_damping():
    """The rigid beam's s^2 cancels both integrators and leaves the washout's zero at s = 0: no final value,
    and the filter poles stay on the real axis (one runs into that zero), so no gain gives zeta 0.707. The
    identified model with its second origin zero below the band has that zero too."""
    loop = D.config_loop(load_config("final"), in_band=False)
    assert loop.final_value == 0.0 and "none" in loop.normalisation
    with pytest.raises(FlightsimError, match="never reaches damping ratio 0.707"):
        D.design(loop)
    assert D.config_loop(load_config("final", ["plant.model=identified"]), in_band=False).final_value == 0.0


def test_design_with_its_defaults_works_on_the_default_plant_and_names_its_model(capsys):
    """`flightsim design` (final, rigid beam) designs on the identified in-band model, prints it, and its gains
    are those of the identified plant; the model printed is tf4's shape with K = -6500 |G_beam(j2pi)|/|tf4(j2pi)|
    computed here from the beam's numbers (12 ft, 0.1 V/g, -0.04 V/deg, 45 rad/s, zeta 0.55)."""
    assert main(["design"]) == 0
    text = capsys.readouterr().out
    assert "plant 'rigid-beam'" in text and "plant model: the identified in-band model H_id" in text
    assert main(["design", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    w = 2j * np.pi
    beam = abs(0.1 / 32.174 * 12.0 * np.pi / 180.0 / 0.04 * w**2 * 45.0**4 / (w**2 + 2 * 0.55 * 45.0 * w + 45.0**2)**2)
    tf4 = abs(6500.0 * w / np.polyval([1.0, 99.0, 6500.0, 200500.0, 4101000.0], w))
    assert r["plant_tf"]["num"] == pytest.approx([-6500.0 * beam / tf4, 0.0], rel=1e-3)
    assert r["plant_tf"]["den"] == [1.0, 99.0, 6500.0, 200500.0, 4101000.0]
    ident = D.design(D.config_loop(load_config("final", ["plant.model=identified"])))
    assert r["kp_p"] == pytest.approx(ident.kp_p, rel=1e-12)
    assert r["poles_p"][0]["zeta"] == pytest.approx(0.707, abs=1e-9)


def test_the_plants_own_poles_at_the_designed_gain_are_the_cores():
    """The rigid beam's own continuous loop (with the core's neutral return) at the designed heave.kp, against
    the core's own discrete closed-loop poles (cueing.analysis) with that gain: every pole below 20 rad/s
    agrees within 8 % (the 60 Hz frame's delays and discretisation: the neutral-return pair -0.106 +- 0.109j
    against -0.107 +- 0.109j, the reals -1.61 against -1.66 and -6.48 against -6.12 rad/s)."""
    from cueing.analysis import closed_loop_poles

    base = ["schedule.enabled=false"]
    d = D.design(D.config_loop(load_config("final", base)))
    kp = d.config_gains()["kp_p"]
    want = [complex(p["re"], p["im"]) for p in D.plant_poles(load_config("final", base), kp) if p["wn_rad_s"] < 20.0]
    assert len(want) == 3 and all(p.real < 0.0 for p in want)
    assert sum(p.imag == 0.0 for p in want) == 2  # on the beam the designed pair does not form: two real poles
    z = closed_loop_poles(load_config("final", base + [f"heave.kp={kp}"]))
    s = np.log(z[np.abs(z) > 1e-6].astype(complex)) * 60.0
    for p in want:
        got = min(s, key=lambda q: abs(q - p))
        assert abs(got - p) < 0.08 * abs(p)


def test_the_plots_footer_lies_inside_the_figure(thesis):
    """Issue 19: the footer (normalisation, gains, configuration gains) was one line clipped on the right."""
    import matplotlib.pyplot as plt

    d = D.design(D.config_loop(load_config("final")))
    fig = D.figure(d, "design: test", config_units=True)
    fig.canvas.draw()
    box = fig.texts[-1].get_window_extent(fig.canvas.get_renderer())
    width, height = fig.bbox.width, fig.bbox.height
    plt.close(fig)
    assert 0.0 <= box.x0 and box.x1 <= width and 0.0 <= box.y0 and box.y1 <= height
    assert "heave.ki_per_s" in fig.texts[-1].get_text() and "plant model" in fig.texts[-1].get_text()


@pytest.mark.parametrize("argv, words", [
    (["design", "--thesis", "--zeta", "1.2"], "lies in (0, 1)"),
    (["design", "--thesis", "--pi-zero", "2"], "must be negative"),
    (["design", "--thesis", "--config", "fc1/af1-1"], "takes no --config"),
    (["design", "--thesis", "--config", "final"], "takes no --config"),
    (["design", "--thesis", "--set", "heave.kp=1"], "takes no --config or --set"),
    (["design", "--config", "fc1/cw-1"], "no acceleration feedback"),
    (["design", "--thesis", "--plot", "x.svg"], "*.png"),
])
def test_bad_arguments_are_one_line(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1


def test_negative_pi_zero_is_read_as_a_value(capsys):
    assert main(["design", "--thesis", "--json", "--pi-zero", "-10"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["pi_zero"] == -10.0 and r["ki_pi"] == pytest.approx(10.0 * r["kp_pi"])


def test_plot_is_written(tmp_path, capsys):
    path = tmp_path / "design.png"
    assert main(["design", "--thesis", "--plot", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_line_defaults_are_the_modules_constants():
    """The CLI modules import no numpy at start, so they repeat these defaults: they must agree."""
    import inspect

    from flightsim.design import sysid
    from flightsim.cli.design import design_cmd
    from flightsim.cli.sysid import _band, sysid_cmd

    p = inspect.signature(design_cmd).parameters
    assert (p["zeta"].default, p["pi_zero"].default) == (D.THESIS_ZETA, D.THESIS_PI_ZERO)
    assert _band(inspect.signature(sysid_cmd).parameters["band"].default) == sysid.BAND_HZ


def test_the_thesis_iterations_on_the_pi_zero(thesis):
    """Sec. 4.2.4: a zero at -10 gives "an extremely slow rise time", one at -2 "a faster rise time, but very
    slow convergence to steady state"; -3.1 the best of the three (Figs. 4.8-4.10). Here: rise (10-90 %)
    1.21, 0.52, 0.75 s and 2 % settling 3.40, 1.58, 2.23 s for the zeros -10, -3.1, -2."""
    import control

    info = {z: control.step_info(D.design(thesis.loop, 0.707, z).closed_pi, SettlingTimeThreshold=0.02)
            for z in (-10.0, -3.1, -2.0)}
    assert info[-10.0]["RiseTime"] > 2.0 * info[-3.1]["RiseTime"]
    assert info[-2.0]["RiseTime"] < info[-10.0]["RiseTime"]
    assert info[-2.0]["SettlingTime"] > 1.3 * info[-3.1]["SettlingTime"]
