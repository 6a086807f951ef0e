"""Item 5 of issue 6 through ``flightsim.cli.main``: each mistake is one line, exit 2, nothing written;
defaults and examples show in ``--help``; a scheduled ``--set`` is refused; extra columns are kept."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

from cueing.constants import ACCEL_JUMP_MAX_FPS2, ACCEL_MAX_FPS2, QBAR_JUMP_MAX_PSF, QBAR_MAX_PSF, ROLL_RATE_MAX_DPS
from cueing.presets import load_config
from flightsim.cli import main
from flightsim.replay import PLANT_CHOICES
from maneuvers import histories
from maneuvers.frames import level_flight
from maneuvers.io import read_history, write_frames


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _one_line(capsys) -> str:
    cap = capsys.readouterr()
    assert "Traceback" not in cap.out + cap.err
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flightsim: error: "), cap.err
    return lines[0]


def _history(tmp_path, n=120, **extra):
    base = level_flight(n / 60.0)
    table = base.with_columns({"az_fps2": base["az_fps2"] + np.sin(np.arange(n) / 9.0), **extra})
    path = tmp_path / "h.csv"
    write_frames(path, table)
    return path


@pytest.mark.parametrize("where", ["existing folder", "read-only folder"])
def test_plot_to_a_folder_or_an_unwritable_place_is_one_line_and_writes_nothing(tmp_path, capsys, where):
    hist = _history(tmp_path)
    out = tmp_path / "o.csv"
    if where == "existing folder":
        plot = tmp_path / "plots.png"
        plot.mkdir()
        word = "is a folder"
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        if os.access(ro, os.W_OK):  # root ignores modes: use a read-only file system instead
            ro = "/proc/sys" if not os.access("/proc/sys", os.W_OK) else None
            if ro is None:
                pytest.skip("no unwritable folder available to this user")
        plot = os.path.join(str(ro), "p.png")
        word = "not writable"
    before = _tree(tmp_path)
    assert main(["replay", str(hist), "--out", str(out), "--plot", str(plot)]) == 2
    line = _one_line(capsys)
    assert str(plot) in line and word in line
    assert _tree(tmp_path) == before


def test_set_of_a_scheduled_parameter_is_refused_naming_the_schedule(tmp_path, capsys):
    hist = _history(tmp_path)
    out = tmp_path / "o.csv"
    assert main(["replay", str(hist), "-c", "final", "--set", "heave.kp=3", "--out", str(out)]) == 2
    line = _one_line(capsys)
    for word in ("heave.kp", "schedule.kp_lo", "schedule.kp_hi", "schedule.enabled=false"):
        assert word in line
    assert not out.exists()
    # the ways the message offers do take effect: KP at 134 psf follows schedule.kp_lo, or the fixed heave.kp
    assert main(["replay", str(hist), "-c", "final", "--set", "schedule.kp_lo=3", "--out", str(out)]) == 0
    assert abs(read_history(out)["kp"][10] - 3.0) < 2e-3  # the listing's rounded line: 3 within 1e-3
    assert main(["replay", str(hist), "-c", "final", "--set", "schedule.enabled=false", "--set", "heave.kp=3",
                 "--out", str(out)]) == 0
    assert np.all(read_history(out)["kp"] == 3.0)
    # a preset without the schedule takes heave.kp as it is
    assert load_config("fc1/af1-1").schedule.enabled is False
    assert main(["replay", str(hist), "-c", "fc1/af1-1", "--set", "heave.kp=3", "--out", str(out)]) == 0
    assert np.all(read_history(out)["kp"] == 3.0)
    # CW schedules Sc2 instead
    cw = load_config("fc1/cw-1")
    assert main(["presets", "--show", "fc1/cw-1", "--set", "schedule.enabled=true", "--set", "heave.sc2=0.2"]) == 2
    assert "schedule.sc2_lo" in _one_line(capsys) and not cw.heave.feedback


def test_unknown_history_name_lists_the_built_in_ones(tmp_path, capsys):
    os.chdir(tmp_path)
    assert main(["replay", "fc3"]) == 2
    line = _one_line(capsys)
    assert "'fc3'" in line and all(name in line for name in histories.HISTORIES)


def test_a_file_without_a_header_says_so(tmp_path, capsys):
    path = tmp_path / "nohead.csv"
    path.write_text("0,0,0,-32.174,0,134\n0.1,0,0,-32.174,0,134\n")
    assert main(["replay", str(path)]) == 2
    line = _one_line(capsys)
    assert "no header" in line and "line 1" in line and "t_s" in line


def test_an_extra_numeric_column_is_kept_in_the_output(tmp_path):
    n = 120
    alt = 2000.0 + np.arange(n) * 0.25
    hist = _history(tmp_path, n, altitude_ft=alt)
    for suffix in (".csv", ".mcap"):
        out = tmp_path / f"o{suffix}"
        assert main(["replay", str(hist), "--out", str(out), "-q"]) == 0
        res = read_history(out)
        assert res["altitude_ft"].tobytes() == alt.tobytes()


def test_replay_without_out_says_nothing_was_written(tmp_path, capsys):
    hist = _history(tmp_path)
    before = _tree(tmp_path)
    assert main(["replay", str(hist)]) == 0
    assert "nothing written" in capsys.readouterr().out
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("args, words", [
    (["sine", "-p", f"amplitude={-ACCEL_MAX_FPS2}", "-p", "freq_hz=0.01"], ["az_fps2", "envelope", "20 g"]),
    (["step", "-p", f"amplitude={1.01 * ACCEL_JUMP_MAX_FPS2}", "-p", "start_s=2"],
     ["az_fps2", "in one frame", "t = 2 s"]),
    (["step", "-p", f"amplitude={1.01 * QBAR_JUMP_MAX_PSF}", "-p", "start_s=1", "--channel", "qbar_psf"],
     ["qbar_psf", "in one frame", "t = 1 s"]),
    (["sine", "-p", "amplitude=700", "-p", "freq_hz=1", "--channel", "ax_fps2"], ["ax_fps2", "envelope"]),
    (["ramp", "-p", "rate_per_s=20", "--channel", "p_dps"], ["p_dps", "envelope", f"{ROLL_RATE_MAX_DPS:g} deg/s"]),
    (["step", "-p", "amplitude=-200", "--channel", "qbar_psf"], ["qbar_psf", "envelope"]),
    (["step", "-p", f"amplitude={QBAR_MAX_PSF}", "--channel", "qbar_psf"], ["qbar_psf", "envelope"]),
    (["chirp", "-p", "amplitude=1", "-p", "f0_hz=0.1", "-p", "f1_hz=1", "-p", "duration_s=5", "-p", "start_s=61"],
     ["start_s=61", "after the history ends"]),
    (["pulse", "-p", "amplitude=1", "-p", "width_s=1", "-p", "start_s=10", "--duration-s", "5"],
     ["start_s=10", "after the history ends"]),
])
def test_maneuver_outside_the_envelope_or_past_the_end_is_refused(tmp_path, capsys, args, words):
    out = tmp_path / "m.csv"
    assert main(["maneuver", *args, "--out", str(out)]) == 2
    line = _one_line(capsys)
    assert all(w in line for w in words), line
    assert list(tmp_path.iterdir()) == []


def test_maneuver_just_inside_the_envelope_is_written(tmp_path):
    out = tmp_path / "m.csv"
    # a ramp to 19.5 g below level flight, then held: inside the range, each frame's change tiny
    rate = -(19.5 * 32.174 - 32.174) / 30.0
    assert main(["maneuver", "ramp", "-p", f"rate_per_s={rate}", "-p", "end_s=30", "--out", str(out)]) == 0
    az = read_history(out)["az_fps2"]
    assert -ACCEL_MAX_FPS2 < az.min() < -19.4 * 32.174
    # a step exactly one jump bound high (the bound itself is allowed)
    assert main(["maneuver", "step", "-p", f"amplitude={ACCEL_JUMP_MAX_FPS2}", "-p", "start_s=2", "--out", str(out)]) == 0


def _help(capsys, *args) -> str:
    assert main([*args, "--help"]) == 0
    return capsys.readouterr().out


def test_help_shows_the_defaults_and_whole_examples(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    text = _help(capsys, "replay")
    flat = re.sub(r"\s+", " ", text)
    tight = re.sub(r"\s+", "", text)  # help wraps long defaults, even inside a word
    assert re.search(r"--config.*?\[default:\(?final\)?\]", tight)
    assert re.search(r"--plant.*?\[default:[^]]*rigid-beam", tight)
    assert re.search(r"--seed.*?\[default:[^]]*plant\.sensor\.seed", tight)
    assert all(p in flat for p in PLANT_CHOICES)
    # the --mangen example stands whole on one line
    assert any(line.strip().endswith("--mangen az_fps2+=doublet:amplitude=3:width_s=0.5:start_s=10")
               for line in text.splitlines())
    assert "fc1" in flat and "fc2" in flat


def test_maneuver_help_lists_every_kind_unwrapped(capsys, monkeypatch):
    from maneuvers.generators import describe_kinds

    monkeypatch.setenv("COLUMNS", "80")
    text = _help(capsys, "maneuver")
    lines = [line.strip() for line in text.splitlines()]
    for kind_line in describe_kinds():
        assert kind_line in lines


def test_library_errors_name_no_cli_flag():
    from flightsim.errors import FlightsimError
    from flightsim.replay import replay

    with pytest.raises(FlightsimError) as info:
        replay(level_flight(1.0), [load_config("final")], plant="bogus")
    assert "--" not in str(info.value) and "'bogus'" in str(info.value)
    with pytest.raises(FlightsimError) as info:
        replay(level_flight(1.0), [load_config("final")], plant="none")
    assert "--" not in str(info.value) and "theta_meas_deg" in str(info.value)


@pytest.mark.parametrize("args, absent", [
    (["--help"], ("numpy", "numba", "scipy", "matplotlib", "jsbsim", "mcap")),
    (["presets"], ("numpy", "numba", "scipy", "matplotlib", "jsbsim", "mcap")),
    (["replay", "-q", "--out", "{tmp}/r.csv"], ("matplotlib", "jsbsim", "mcap", "scipy.signal")),
])
def test_each_command_imports_only_what_it_needs(tmp_path, args, absent):
    import subprocess
    import sys

    code = ("import sys, io, contextlib; from flightsim.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): code = main(sys.argv[1:])\n"
            "print(code, ' '.join(m for m in sys.argv[0].split(',') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code.replace("sys.argv[0]", repr(",".join(absent))),
                           *[a.format(tmp=tmp_path) for a in args]], capture_output=True, text=True, timeout=300)
    assert proc.stdout.split("\n")[0].strip() == "0", proc.stdout + proc.stderr



def test_a_run_failing_midway_into_a_new_folder_leaves_no_folder(tmp_path):
    """An uneven frame in a late chunk is found while the outputs are being written: they and the folder go."""
    from flightsim.cli.replay import run_replay
    from maneuvers.errors import HistoryError

    t = np.arange(600) / 60.0
    t[400] += 0.004
    lines = ["t_s,ax_fps2,ay_fps2,az_fps2,p_dps,qbar_psf"] + [f"{float(x)!r},0,0,-32.174,0,134" for x in t]
    hist = tmp_path / "h.csv"
    hist.write_text("\n".join(lines) + "\n")
    runs = tmp_path / "new" / "runs"
    with pytest.raises(HistoryError, match="row 402"):
        run_replay(str(hist), ["final", "fc1/af1-1"], None, [], runs, chunk_frames=50)
    assert not (tmp_path / "new").exists()


def test_the_summary_counts_the_frames_held(tmp_path, capsys):
    """A finite but absurd a_z cell (item 3) is held by the core; the summary's count is the output's."""
    from flightsim.replay import replay

    base = level_flight(2.0)
    az = base["az_fps2"].copy()
    az[50] = 1e308
    table = base.with_columns({"az_fps2": az})
    (out,), (summary,) = replay(table, [load_config("final")])
    held = int(out["input_held"].sum())
    assert held >= 1 and summary.frames_held == held
    path = tmp_path / "spike.csv"
    write_frames(path, table)
    assert main(["replay", str(path), "-q"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.strip().startswith("final"))
    assert row.split()[4] == str(held)  # config, θ rms, θ max, at limit, held, ...
