"""flightsim schedule (issue 9 item 3): the thesis's rule (Section 5.5.2, Fig. 5.27), the configuration
fragment through replay's configuration loading, and the core running it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cueing.presets import load_config
from flightsim.cli import main
from flightsim.inputs import load_configs
from flightsim.errors import FlightsimError
from flightsim.design.schedule import Schedule


def test_exact_line_through_the_thesis_anchors():
    s = Schedule(134.0, 2.5, 411.0, 0.6, listing_constants=False)
    q = np.array([134.0, 200.0, 272.5, 411.0])
    assert np.allclose(s(q), np.interp(q, [134.0, 411.0], [2.5, 0.6]), rtol=1e-12)
    assert s(600.0) == pytest.approx(0.6) and s(3000.0) == pytest.approx(0.6)  # held above the upper anchor
    slope = (0.6 - 2.5) / (411.0 - 134.0)
    assert s(50.0) == pytest.approx(2.5 + slope * (50.0 - 134.0), rel=1e-12)  # continued below, no floor
    assert s(0.0) > 2.5


def test_listing_constants_are_the_frame_specs_formula():
    """docs/cueing-frame-spec.md step 7: (HI - LO)/277 QBAR + 1.484 LO - 0.484 HI below 411 psf."""
    s = Schedule(134.0, 2.5, 411.0, 0.6)
    for q in (0.0, 134.0, 300.0, 410.0):
        assert s(q) == pytest.approx((0.6 - 2.5) / 277.0 * q + 1.484 * 2.5 - 0.484 * 0.6, rel=1e-12)
    assert abs(s(134.0) - 2.5) < 0.0005 * (2.5 + 0.6)


def test_rising_schedule_reports_where_the_continued_line_reaches_zero():
    s = Schedule(100.0, 1.0, 300.0, 3.0, listing_constants=False)
    assert s.zero_crossing_psf() == pytest.approx(0.0, abs=1e-9)  # 1 - 0.01 (100 - q) = 0 at q = 0
    s = Schedule(200.0, 1.0, 300.0, 3.0, listing_constants=False)
    assert s.zero_crossing_psf() == pytest.approx(150.0)
    assert s(150.0) == pytest.approx(0.0, abs=1e-12)
    assert Schedule(134.0, 2.5, 411.0, 0.6).zero_crossing_psf() is None


def test_fragment_round_trips_through_replays_config_loading(tmp_path, capsys):
    out = tmp_path / "sched.toml"
    assert main(["schedule", "--anchor", "411:0.7", "--anchor", "150:2.0", "--base", "fc1/af1-1",
                 "--out", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}\n"  # on stdout, as every command's, without the file's text
    assert main(["schedule", "--anchor", "411:0.7", "--anchor", "150:2.0", "--base", "fc1/af1-1"]) == 0
    assert capsys.readouterr().out == out.read_text()  # without --out, stdout is the file
    (cfg,) = load_configs([str(out)], [])
    sch = cfg.schedule
    assert (sch.enabled, sch.qbar_lo_psf, sch.kp_lo, sch.qbar_hi_psf, sch.kp_hi) == (True, 150.0, 2.0, 411.0, 0.7)
    assert cfg.heave.tau_il_s == load_config("fc1/af1-1").heave.tau_il_s  # the base preset underneath


def test_the_core_runs_the_same_schedule(tmp_path, capsys):
    """Closed-loop poles with the scheduled fragment at q-bar equal those with KP fixed at Schedule(q-bar),
    between the anchors and below the lower one (cueing.analysis: the core's own frame)."""
    from cueing.analysis import closed_loop_poles

    out = tmp_path / "sched.toml"
    assert main(["schedule", "--anchor", "134:2.0", "--anchor", "411:0.5", "--out", str(out)]) == 0
    capsys.readouterr()
    scheduled = load_config(str(out), ["plant.model=identified"])
    s = Schedule(134.0, 2.0, 411.0, 0.5)
    for q in (250.0, 100.0):
        fixed = load_config("final", ["plant.model=identified", "schedule.enabled=false", f"heave.kp={s(q)!r}"])
        a = closed_loop_poles(scheduled, qbar_psf=q)
        b = closed_loop_poles(fixed, qbar_psf=q)
        assert a.shape == b.shape
        assert max(np.min(np.abs(b - p)) for p in a) < 1e-9  # every pole of one is a pole of the other


def test_anchor_from_a_design_json(tmp_path, capsys):
    j = tmp_path / "fc1.json"
    assert main(["design", "--config", "fc1/af1-1", "--set", "plant.model=identified", "--json"]) == 0
    j.write_text(capsys.readouterr().out)
    kp = json.loads(j.read_text())["config_gains"]["kp_p"]
    assert main(["schedule", "--anchor", f"134:{j}", "--anchor", "411:0.1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["schedule"]["kp_lo"] == kp


@pytest.mark.parametrize("argv, words", [
    (["schedule", "--anchor", "134:2.5"], "two anchors"),
    (["schedule", "--anchor", "134:2.5", "--anchor", "134:0.6"], "different dynamic pressures"),
    (["schedule", "--anchor", "134:-1", "--anchor", "411:0.6"], "gains must be >= 0"),
    (["schedule", "--anchor", "134", "--anchor", "411:0.6"], "QBAR_PSF:GAIN"),
    (["schedule", "--anchor", "x:1", "--anchor", "411:0.6"], "is not a number"),
    (["schedule", "--anchor", "134:nosuch.json", "--anchor", "411:0.6"], "cannot read"),
    (["schedule", "--gain", "ki"], "choose kp"),
    (["schedule", "--base", "nosuch"], "not a preset"),
    (["schedule", "--out", "s.json"], "*.toml"),
])
def test_bad_arguments_are_one_line(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1


def test_thesis_design_json_has_no_configuration_gains(tmp_path, capsys):
    j = tmp_path / "t.json"
    assert main(["design", "--thesis", "--json"]) == 0
    j.write_text(capsys.readouterr().out)
    with pytest.raises(FlightsimError, match="no config_gains"):
        from flightsim.design.schedule import parse_anchor

        parse_anchor(f"134:{j}")


def test_plot_is_written(tmp_path, capsys):
    path = tmp_path / "s.png"
    assert main(["schedule", "--plot", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, absent", [
    (["--help"], ("control", "numpy")),
    (["schedule"], ("control", "numba", "scipy", "matplotlib", "jsbsim")),
    (["sysid", "rigid-beam", "--rate-hz", "200", "--duration-s", "25"], ("control", "jsbsim", "matplotlib")),
])
def test_commands_load_python_control_only_to_design(args, absent):
    import subprocess
    import sys

    code = ("import sys, io, contextlib; from flightsim.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): code = main(sys.argv[2:])\n"
            "print(code, ' '.join(m for m in sys.argv[1].split(',') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code, ",".join(absent), *args], capture_output=True, text=True,
                          timeout=300)
    assert proc.stdout.split("\n")[0].strip() == "0", proc.stdout + proc.stderr
