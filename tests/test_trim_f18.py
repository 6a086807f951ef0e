"""The F/A-18 model at the two tanker conditions and across the envelope.

Ranges are the project's requirements (issue: 205 KTAS / 2,000 ft and
440 KTAS / 15,000 ft); the a-pilot-z check is the level-flight invariant
a_z = -g cos(alpha).
"""

import json
import math

import pytest

import aircraft
from flightsim.cli import main
from flightsim.errors import FlightsimError
from cueing.constants import G_FPS2
from flightsim.aero.fdm import FDM

F18_XML = aircraft.ROOT / "f18" / "f18.xml"


# Only a missing model file skips; a model that exists but does not trim fails.
pytestmark = pytest.mark.skipif(not F18_XML.is_file(), reason=f"f18 model file missing ({F18_XML})")

CONDITIONS = [
    # ktas, alt_ft, qbar_psf, tol_psf, alpha range
    (205.0, 2000.0, 134.0, 1.5, (6.0, 9.0)),
    (440.0, 15000.0, 411.0, 3.0, (1.5, 4.0)),
]


@pytest.mark.parametrize("ktas,alt,qbar,tol,alpha_range", CONDITIONS)
def test_tanker_conditions(ktas, alt, qbar, tol, alpha_range):
    r = FDM("f18").trim(ktas, alt)
    assert r.qbar_psf == pytest.approx(qbar, abs=tol)
    assert alpha_range[0] <= r.alpha_deg <= alpha_range[1]
    assert r.az_fps2 == pytest.approx(-G_FPS2 * math.cos(math.radians(r.alpha_deg)), abs=0.2)
    assert 0.0 < r.thrust_lbs <= r.mil_thrust_lbs
    assert 0.0 < r.throttle_norm < 1.0


@pytest.mark.parametrize("ktas,alt,qbar,tol,alpha_range", CONDITIONS)
def test_cli_json(capsys, ktas, alt, qbar, tol, alpha_range):
    code = main(["trim", "--aircraft", "f18", "--ktas", f"{ktas:g}", "--alt-ft", f"{alt:g}", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    assert d["aircraft"] == "f18" and d["qbar_psf"] == pytest.approx(qbar, abs=tol)


def test_default_aircraft_is_ours(capsys):
    assert main(["trim", "--ktas", "205", "--alt-ft", "2000", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["aircraft"] == "f18"


def test_flies_at_the_tanker_conditions():
    # Trimmed, then 10 s hands-off: stays at speed, height and attitude.
    for ktas, alt, *_ in CONDITIONS:
        f = FDM("f18")
        r = f.trim(ktas, alt)
        f.run_for(10.0)
        s = f.state()
        assert s.ktas == pytest.approx(ktas, abs=2.0)
        assert s.alt_ft == pytest.approx(alt, abs=50.0)
        assert s.alpha_deg == pytest.approx(r.alpha_deg, abs=0.5)


def test_pull_up_sign():
    f = FDM("f18")
    r = f.trim(440.0, 15000.0)
    f["fcs/elevator-cmd-norm"] = -0.2
    f.run_for(1.5)
    assert f["velocities/q-rad_sec"] > 0.0
    assert f["attitude/theta-deg"] > r.theta_deg + 1.0
    assert f.pilot.read()[2] < -1.2 * G_FPS2


def test_envelope():
    # 150-500 KTAS x sea level-25,000 ft. Every condition whose level flight
    # needs a lift coefficient of 1.0 or less (well inside a clean fighter's
    # CLmax) trims within military thrust; the rest may fail, and then the
    # error names the condition.
    f = FDM("f18")
    f.trim(300.0, 10000.0)  # mass properties (with fuel) are set by the IC
    weight_lbs, s_ft2 = f["inertia/weight-lbs"], f["metrics/Sw-sqft"]
    must, failed = 0, []
    for alt in range(0, 25001, 5000):
        t_r = 518.67 - 0.00356616 * alt
        rho = 0.0023769 * (t_r / 518.67) ** 4.2559
        for ktas in range(150, 501, 50):
            cl_needed = weight_lbs / (0.5 * rho * (ktas * 1.68781) ** 2 * s_ft2)
            try:
                r = f.trim(float(ktas), float(alt))
                assert r.thrust_lbs <= r.mil_thrust_lbs * 1.001
            except FlightsimError as exc:
                assert f"{ktas} KTAS / {alt} ft" in str(exc)
                if cl_needed <= 1.0:
                    failed.append((ktas, alt, round(cl_needed, 2)))
            must += cl_needed <= 1.0
    assert must >= 40
    assert failed == [], failed


def test_impossible_trim():
    with pytest.raises(FlightsimError, match="80 KTAS / 25000 ft"):
        FDM("f18").trim(80.0, 25000.0)


def test_military_thrust_figure_matches_full_dry_throttle():
    f = FDM("f18")
    r = f.trim(440.0, 15000.0)
    for i in range(f.n_engines):
        f[f"fcs/throttle-cmd-norm[{i}]"] = 1.0  # 1 = military on this model
    f.run_for(10.0)
    assert f.thrust_lbs() == pytest.approx(f.mil_thrust_available_lbs(), rel=0.01)
    assert f.thrust_lbs() > 2.0 * r.thrust_lbs


def test_retrim_after_flying_equals_a_fresh_trim():
    # The CAS integrator, fuel and clock are reset by the IC: a re-trim of a
    # model that has been flown (and pulled) matches a fresh one.
    fresh = FDM("f18").trim(440.0, 15000.0)
    f = FDM("f18")
    f.trim(205.0, 2000.0)
    f["fcs/elevator-cmd-norm"] = -0.2
    f.run_for(3.0)
    again = f.trim(440.0, 15000.0)
    for key in ("alpha_deg", "stab_deg", "throttle_norm", "az_fps2", "thrust_lbs"):
        assert getattr(again, key) == pytest.approx(getattr(fresh, key), rel=1e-6, abs=1e-6), key
    f.run_for(5.0)
    assert f["aero/alpha-deg"] == pytest.approx(fresh.alpha_deg, abs=0.1)
