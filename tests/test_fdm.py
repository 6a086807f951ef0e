"""The JSBSim layer (flightsim.aero.fdm) against physics and JSBSim's own f16.

The bundled f16 is the reference aircraft here because it always exists;
the f18-specific ranges are in test_trim_f18.py.
"""

import math
import shutil

import numpy as np
import pytest

import aircraft
from flightsim.aero import fdm as fdm_mod
from flightsim.errors import FlightsimError
from cueing.constants import G_FPS2
from flightsim.aero.fdm import FDM, KTS_TO_FPS, PilotStation, find_aircraft, known_aircraft


def isa(alt_ft):
    """ISA troposphere: density [slug/ft^3] and speed of sound [ft/s]."""
    t_r = 518.67 - 0.00356616 * alt_ft
    rho = 0.0023769 * (t_r / 518.67) ** 4.2559
    return rho, math.sqrt(1.4 * 1716.49 * t_r)


@pytest.fixture(scope="module")
def f16_205():
    f = FDM("f16")
    return f, f.trim(205.0, 2000.0)


# -- finding aircraft -------------------------------------------------------

def test_bundled_aircraft_found_without_paths():
    src = find_aircraft("f16")
    assert src.origin == "jsbsim"
    assert src.xml_path.is_file() and src.xml_path.name == "f16.xml"


def test_our_aircraft_take_precedence(tmp_path, monkeypatch):
    # A copy of the f16 placed in flightsim's aircraft folder is found first.
    shutil.copytree(find_aircraft("f16").xml_path.parent, tmp_path / "f16")
    monkeypatch.setattr(aircraft, "ROOT", tmp_path)
    src = find_aircraft("f16")
    assert src.origin == "flightsim" and src.aircraft_dir == tmp_path
    assert FDM("f16").source.xml_path == tmp_path / "f16" / "f16.xml"


@pytest.mark.parametrize("name", ["no_such_plane", "../f16", "", ".hidden"])
def test_unknown_aircraft_is_a_clear_error(name):
    with pytest.raises(FlightsimError) as e:
        FDM(name)
    msg = str(e.value)
    assert repr(name) in msg
    assert "\n" not in msg


def test_unknown_aircraft_message_lists_where_and_what():
    with pytest.raises(FlightsimError) as e:
        find_aircraft("no_such_plane")
    msg = str(e.value)
    assert str(aircraft.ROOT) in msg and "jsbsim" in msg
    names = known_aircraft()
    assert "f16" in names and "c172p" in names
    assert "known: " + names[0] in msg


# -- properties, time, pilot station ---------------------------------------

def test_nodes_are_cached_and_unknown_properties_rejected():
    f = FDM("f16")
    assert f.node("aero/qbar-psf") is f.node("aero/qbar-psf")
    with pytest.raises(FlightsimError, match="no/such-prop"):
        f["no/such-prop"]
    with pytest.raises(FlightsimError, match="no/such-prop"):
        f["no/such-prop"] = 1.0


def test_step_advances_time_at_the_given_rate():
    f = FDM("f16", rate_hz=50.0)
    f.trim(300.0, 10000.0)
    assert f.dt_s == pytest.approx(0.02)
    f.step(25)
    assert f.t_s == pytest.approx(0.5, abs=1e-9)
    f.run_for(1.0)
    assert f.t_s == pytest.approx(1.5, abs=1e-9)


@pytest.mark.parametrize("rate", [0.0, -10.0, float("nan"), 1e6])
def test_bad_rate_rejected(rate):
    with pytest.raises(FlightsimError, match="rate_hz"):
        FDM("f16", rate_hz=rate)


def test_pilot_station_reads_into_one_array(f16_205):
    f, _ = f16_205
    ps = f.pilot
    a = ps.read()
    assert a is ps.read() and a.dtype == np.float64 and a.shape == (5,)
    expected = [f["accelerations/a-pilot-x-ft_sec2"], f["accelerations/a-pilot-y-ft_sec2"],
                f["accelerations/a-pilot-z-ft_sec2"],
                math.degrees(f["velocities/p-rad_sec"]), f["aero/qbar-psf"]]
    np.testing.assert_allclose(ps.read(), expected, rtol=0, atol=1e-12)
    assert list(ps.as_dict()) == list(PilotStation.FIELDS)


def test_roll_rate_is_converted_to_deg_per_s():
    f = FDM("f16")
    f.trim(350.0, 10000.0)
    f["fcs/aileron-cmd-norm"] = 0.5
    f.run_for(1.0)
    p_rad = f["velocities/p-rad_sec"]
    assert abs(p_rad) > 0.1
    assert f.pilot.read()[3] == pytest.approx(math.degrees(p_rad), rel=1e-12)


# -- trim and conventions ---------------------------------------------------

def test_trim_matches_the_standard_atmosphere(f16_205):
    _, r = f16_205
    rho, a_fps = isa(2000.0)
    v_fps = 205.0 * KTS_TO_FPS
    assert r.qbar_psf == pytest.approx(0.5 * rho * v_fps**2, rel=2e-3)
    assert r.mach == pytest.approx(v_fps / a_fps, rel=2e-3)


def test_trimmed_level_flight_specific_force(f16_205):
    # Level, unaccelerated: theta = alpha, the pilot feels -g along the
    # vertical, i.e. a_z = -g cos(alpha), a_x = +g sin(alpha), a_y = 0.
    _, r = f16_205
    assert r.theta_deg == pytest.approx(r.alpha_deg, abs=0.05)
    alpha = math.radians(r.alpha_deg)
    assert r.az_fps2 == pytest.approx(-G_FPS2 * math.cos(alpha), abs=0.2)
    assert r.ax_fps2 == pytest.approx(G_FPS2 * math.sin(alpha), abs=0.2)
    assert abs(r.ay_fps2) < 0.05
    assert 0 < r.thrust_lbs <= r.mil_thrust_lbs


def test_trimmed_state_is_steady():
    f = FDM("f16")
    r = f.trim(300.0, 10000.0)
    f.run_for(3.0)
    s = f.state()
    assert s.alpha_deg == pytest.approx(r.alpha_deg, abs=0.1)
    assert s.alt_ft == pytest.approx(10000.0, abs=10.0)
    assert s.ktas == pytest.approx(300.0, abs=0.5)


def test_climb_trim_has_theta_alpha_plus_gamma():
    f = FDM("f16")
    r = f.trim(300.0, 10000.0, gamma_deg=3.0)
    assert r.theta_deg == pytest.approx(r.alpha_deg + 3.0, abs=0.05)
    assert r.thrust_lbs > f.trim(300.0, 10000.0).thrust_lbs


def test_alpha_falls_with_speed_at_fixed_altitude():
    f = FDM("f16")
    alphas = [f.trim(k, 10000.0).alpha_deg for k in (200.0, 300.0, 400.0)]
    assert alphas[0] > alphas[1] > alphas[2]


def test_pull_up_sign():
    # Stick back (elevator-cmd-norm < 0): nose up, q > 0, and the pilot is
    # pressed into the seat: a_z more negative than -g.
    f = FDM("f16")
    r = f.trim(350.0, 10000.0)
    f["fcs/elevator-cmd-norm"] = -0.3
    f.run_for(1.0)
    assert f["velocities/q-rad_sec"] > 0.02
    assert f["attitude/theta-deg"] > r.theta_deg + 1.0
    assert f.pilot.read()[2] < -G_FPS2 * 1.3


def test_retrim_is_independent_of_history():
    fresh = FDM("f16").trim(440.0, 15000.0)
    f = FDM("f16")
    f.trim(205.0, 2000.0)
    f.run_for(2.0)
    again = f.trim(440.0, 15000.0)
    for key in ("alpha_deg", "stab_deg", "throttle_norm", "az_fps2"):
        assert getattr(again, key) == pytest.approx(getattr(fresh, key), abs=1e-6), key


def test_two_aircraft_in_one_process_do_not_interfere():
    # Interleaved stepping gives the same trajectories as solo runs.
    solo = []
    for ktas, alt in ((205.0, 2000.0), (440.0, 15000.0)):
        f = FDM("f16")
        f.trim(ktas, alt)
        f["fcs/elevator-cmd-norm"] = -0.1
        f.run_for(1.0)
        solo.append(f.pilot.read().copy())
    a, b = FDM("f16"), FDM("f16")
    a.trim(205.0, 2000.0)
    b.trim(440.0, 15000.0)
    a["fcs/elevator-cmd-norm"] = b["fcs/elevator-cmd-norm"] = -0.1
    for _ in range(120):
        a.step()
        b.step()
    np.testing.assert_allclose(a.pilot.read(), solo[0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.pilot.read(), solo[1], rtol=1e-9, atol=1e-9)
    assert a.pilot.read()[4] < b.pilot.read()[4]


def test_military_thrust_figure_is_what_the_engine_gives_at_full_dry_throttle():
    # Trim, then hold full dry power a few seconds: thrust climbs to the
    # military figure the trim reports for this Mach and altitude.
    f = FDM("f16")
    f.trim(400.0, 10000.0)
    f["fcs/throttle-cmd-norm"] = 0.5  # the f16's FCS maps 0.5 to full dry (pos 1.0)
    f.run_for(8.0)
    assert f["fcs/throttle-pos-norm"] == pytest.approx(1.0, abs=1e-6)
    assert f.thrust_lbs() == pytest.approx(f.mil_thrust_available_lbs(), rel=0.01)


# -- impossible conditions --------------------------------------------------

def test_impossible_trim_names_the_condition():
    f = FDM("f16")
    with pytest.raises(FlightsimError) as e:
        f.trim(80.0, 25000.0)
    msg = str(e.value)
    assert "80 KTAS / 25000 ft" in msg and "f16" in msg and "CL" in msg


@pytest.mark.parametrize("ktas,alt,gamma,what", [
    (-100.0, 5000.0, 0.0, "airspeed"), (float("nan"), 5000.0, 0.0, "airspeed"),
    (300.0, 2e6, 0.0, "altitude"), (300.0, 5000.0, 95.0, "flight-path"),
])
def test_bad_trim_arguments(ktas, alt, gamma, what):
    with pytest.raises(FlightsimError, match=what):
        FDM("f16").trim(ktas, alt, gamma)


def test_jsbsim_prints_nothing(capfd):
    f = FDM("f16")
    f.trim(205.0, 2000.0)
    with pytest.raises(FlightsimError):
        f.trim(60.0, 25000.0)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_load_helper():
    assert fdm_mod.load("f16", rate_hz=60.0).rate_hz == 60.0


def test_a_trim_that_ends_unsteady_is_rejected(monkeypatch):
    # If JSBSim's trim returned without raising but left the aircraft
    # accelerating, the trim is still a failure, named as such.
    f = FDM("f16")
    monkeypatch.setattr(f, "_jsbsim_trim", lambda: None)
    with pytest.raises(FlightsimError, match=r"300 KTAS / 10000 ft: .*unsteady.*wdot"):
        f.trim(300.0, 10000.0)


@pytest.mark.parametrize("text,why", [
    ('<fdm_config name="x"><metrics></fdm_config>', "mismatched tag"),
    ('<?xml version="1.0"?><fdm_config name="x" version="2.0"></fdm_config>', "metrics"),
])
def test_broken_aircraft_file_is_a_one_line_error(tmp_path, monkeypatch, text, why):
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "broken.xml").write_text(text)
    monkeypatch.setattr(aircraft, "ROOT", tmp_path)
    with pytest.raises(FlightsimError) as e:
        FDM("broken")
    msg = str(e.value)
    assert "broken.xml" in msg and why in msg and "\n" not in msg
