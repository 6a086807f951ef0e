"""``flightsim trim`` through the CLI entry point (exit codes, output forms)."""

import json

import pytest

from flightsim.cli import main
from flightsim.cli.trim import SWEEP_ALT_FT, SWEEP_KTAS


def run(capsys, *args):
    code = main(["trim", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_output(capsys):
    code, out, err = run(capsys, "--aircraft", "f16", "--ktas", "205", "--alt-ft", "2000", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    for key in ("alpha_deg", "theta_deg", "stab_deg", "throttle_norm", "thrust_lbs", "qbar_psf",
                "mach", "ax_fps2", "ay_fps2", "az_fps2"):
        assert isinstance(d[key], float), key
    assert d["ktas"] == 205.0 and d["alt_ft"] == 2000.0
    assert 125.0 < d["qbar_psf"] < 145.0


def test_table_output_shows_every_quantity(capsys):
    code, out, _ = run(capsys, "--aircraft", "f16", "--ktas", "300", "--alt-ft", "10000")
    assert code == 0
    for label in ("alpha [deg]", "theta [deg]", "stabilator [deg]", "throttle", "thrust [lbf]",
                  "qbar [psf]", "Mach", "a-pilot-x", "a-pilot-y", "a-pilot-z"):
        assert label in out, label


def test_json_and_table_agree(capsys):
    args = ("--aircraft", "f16", "--ktas", "350", "--alt-ft", "5000")
    _, out_json, _ = run(capsys, *args, "--json")
    _, out_table, _ = run(capsys, *args)
    qbar = json.loads(out_json)["qbar_psf"]
    assert f"{qbar:.2f}" in out_table


def test_impossible_condition_is_one_line_and_exit_2(capsys):
    code, out, err = run(capsys, "--aircraft", "f16", "--ktas", "80", "--alt-ft", "25000")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "80 KTAS / 25000 ft" in err and "Traceback" not in err


def test_unknown_aircraft_exit_2(capsys):
    code, _, err = run(capsys, "--aircraft", "b2_spirit", "--ktas", "300", "--alt-ft", "10000")
    assert code == 2 and "b2_spirit" in err and err.count("\n") == 1


@pytest.mark.parametrize("args", [("--aircraft", "f16"), ("--aircraft", "f16", "--ktas", "300"),
                                  ("--aircraft", "f16", "--sweep", "--ktas", "300")])
def test_missing_or_conflicting_arguments(capsys, args):
    code, _, err = run(capsys, *args)
    assert code == 2 and "--ktas" in err


def test_non_numeric_speed_is_a_usage_error(capsys):
    code, _, _ = run(capsys, "--aircraft", "f16", "--ktas", "fast", "--alt-ft", "1000")
    assert code == 2


def test_sweep_covers_the_grid_and_explains_failures(capsys):
    code, out, _ = run(capsys, "--aircraft", "f16", "--sweep", "--json")
    assert code == 0
    points = json.loads(out)
    assert {(p["ktas"], p["alt_ft"]) for p in points} == {
        (float(k), float(a)) for k in SWEEP_KTAS for a in SWEEP_ALT_FT}
    for p in points:
        if p["trimmed"]:
            assert p["thrust_lbs"] <= p["mil_thrust_lbs"] * 1.001
        else:
            assert f"{p['ktas']:g} KTAS / {p['alt_ft']:g} ft" in p["reason"]
    # at each altitude, trim alpha falls with speed wherever it trims
    for alt in SWEEP_ALT_FT:
        row = sorted((p["ktas"], p["alpha_deg"]) for p in points if p["alt_ft"] == alt and p["trimmed"])
        alphas = [a for _, a in row]
        assert alphas == sorted(alphas, reverse=True), alt
    # the f16 cannot hold 150 KTAS at 25,000 ft, but flies 500 KTAS everywhere
    grid = {(p["ktas"], p["alt_ft"]): p["trimmed"] for p in points}
    assert not grid[(150.0, 25000.0)]
    assert all(grid[(500.0, float(a))] for a in SWEEP_ALT_FT)


def test_sweep_table(capsys):
    code, out, _ = run(capsys, "--aircraft", "f16", "--sweep")
    assert code == 0
    assert "conditions trim." in out and "cannot trim f16 at 150 KTAS / 25000 ft" in out
