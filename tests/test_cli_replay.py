"""``flightsim replay`` and ``flightsim presets`` through ``flightsim.cli.main``.

Bad input: exit code 2, exactly one stderr line ``flightsim: error: ...`` that
names the file (and row and column where they apply), no traceback, and no
file touched (neither created nor, when one exists, changed). Good input: the
written frame tables are the in-process replay's, bit for bit.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer

from cueing.presets import load_config, preset_names
from flightsim.cli import main
from flightsim.replay import replay
from maneuvers.frames import COMMAND_COLUMNS, FEEDBACK_COLUMNS, INPUT_COLUMNS, FrameTable
from maneuvers.io import read_history, write_frames

G = 32.174
HEADER = ",".join(INPUT_COLUMNS)
OUT_COLUMNS = (INPUT_COLUMNS + COMMAND_COLUMNS + ("azhf_fps2", "kp") + FEEDBACK_COLUMNS + ("az_cab_fps2",))
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def small_history(n: int = 150, feedback: bool = False) -> FrameTable:
    """2.5 s at 60 Hz: level flight with a 0.5 g pull-up pulse, a roll-rate pulse and a side force."""
    t = np.arange(n) / 60.0
    cols = {"t_s": t, "ax_fps2": 2.0 * np.sin(t), "ay_fps2": 1.5 * np.sin(2.0 * t),
            "az_fps2": -G - 16.0 * ((t > 0.5) & (t < 1.5)), "p_dps": 20.0 * ((t > 1.0) & (t < 1.3)),
            "qbar_psf": np.full(n, 134.0)}
    if feedback:
        cols.update({"theta_meas_deg": 0.5 * np.sin(t), "phi_meas_deg": 0.2 * t, "psi_meas_deg": np.zeros(n),
                     "accel_meas_v": np.full(n, 0.1)})
    return FrameTable(cols)


def csv_rows(*rows: str) -> str:
    return "\n".join((HEADER,) + rows) + "\n"


LEVEL = "0,0,-32.174,0,134"


def _mcap_with_nan(path: Path) -> None:
    """A well-formed MCAP whose third frame carries NaN in az_fps2 (JSON allows NaN literals)."""
    buf = io.BytesIO()
    w = Writer(buf)
    w.start(profile="", library="test")
    sid = w.register_schema("inputs", SchemaEncoding.JSONSchema, b'{"type": "object"}')
    ch = w.register_channel("/inputs", MessageEncoding.JSON, sid)
    for k in range(5):
        msg = dict(zip(INPUT_COLUMNS, (k / 60.0, 0.0, 0.0, float("nan") if k == 2 else -G, 0.0, 134.0)))
        ns = round(k / 60.0 * 1e9)
        w.add_message(ch, log_time=ns, publish_time=ns, sequence=k, data=json.dumps(msg).encode())
    w.finish()
    path.write_bytes(buf.getvalue())


# name: (history file name, its content (str, bytes, a writer(path), HISTORY for a good one, None for
#        no file), extra args, words the message must contain, the path it must name: "history", "out" or None
#        for an option's value, named by the words)
GARBAGE = np.random.default_rng(20).bytes(3000)
HISTORY = "a good history"
BAD_CASES = {
    "empty file": ("h.csv", "", [], ["empty"], "history"),
    "header only": ("h.csv", HEADER + "\n", [], ["no data rows"], "history"),
    "missing column": ("h.csv", "t_s,ax_fps2,ay_fps2,az_fps2,p_dps\n0,0,0,-32.174,0\n0.1,0,0,-32.174,0\n", [],
                       ["'qbar_psf'"], "history"),
    "non-numeric cell": ("h.csv", csv_rows("0," + LEVEL, "0.1,0,0,-32.174,x1,134"), [],
                         ["row 3", "column 'p_dps'", "x1"], "history"),
    "non-finite value": ("h.csv", csv_rows("0," + LEVEL, "0.1," + LEVEL, "0.2,0,0,nan,0,134"), [],
                         ["row 4", "column 'az_fps2'"], "history"),
    "non-finite value in mcap": ("h.mcap", _mcap_with_nan, [], ["row 3", "column 'az_fps2'"], "history"),
    "unsorted time": ("h.csv", csv_rows("0," + LEVEL, "0.2," + LEVEL, "0.1," + LEVEL), [],
                      ["row 4", "column 't_s'", "increase"], "history"),
    "non-uniform time": ("h.csv", csv_rows("0," + LEVEL, "0.1," + LEVEL, "0.2," + LEVEL, "0.35," + LEVEL), [],
                         ["row 5", "column 't_s'", "evenly spaced"], "history"),
    "binary garbage csv": ("h.csv", GARBAGE, [], ["binary"], "history"),
    "binary garbage mcap": ("h.mcap", GARBAGE, [], ["not a valid MCAP"], "history"),
    "missing file": ("absent.csv", None, [], ["not found"], "history"),
    "unsupported suffix": ("h.txt", "t_s\n0\n", [], ["unsupported file type '.txt'"], "history"),
    "history is a folder": ("h.csv", "folder", [], ["folder"], "history"),
    "unknown preset": ("h.csv", HISTORY, ["-c", "fc3/af9-9"], ["unknown preset 'fc3/af9-9'"], None),
    "unknown --set name": ("h.csv", HISTORY, ["--set", "heave.kq=2"], ["heave.kq", "unknown setting"], None),
    "--set without a value": ("h.csv", HISTORY, ["--set", "heave.kp"], ["heave.kp", "name=value"], None),
    "wrong --set type": ("h.csv", HISTORY, ["--set", "heave.kp=fast"], ["heave.kp", "expected a number"], None),
    "wrong --set type bool": ("h.csv", HISTORY, ["--set", "tilt.enabled=2"], ["tilt.enabled", "true or false"],
                              None),
    "zero time constant": ("h.csv", HISTORY, ["--set", "heave.tau_il_s=0"], ["heave.tau_il_s", "positive"],
                           None),
    "negative time constant": ("h.csv", HISTORY, ["-c", "fc1/cw-1", "--set", "surge.tau_lp_s=-1"],
                               ["surge.tau_lp_s", "positive"], None),
    "plant bogus": ("h.csv", HISTORY, ["--plant", "bogus"], ["'bogus'", "rigid-beam"], None),
    "plant none without feedback": ("h.csv", HISTORY, ["--plant", "none"], ["--plant none", *FEEDBACK_COLUMNS],
                                    "history"),
    "several configs, file --out": ("h.csv", HISTORY, ["-c", "final", "-c", "fc2/af2-1"],
                                    ["must be a folder"], "out"),
    "unknown config file": ("h.csv", HISTORY, ["-c", "nowhere.toml"], ["nowhere.toml", "not found"], None),
}


def _make_history(tmp_path: Path, name: str, content) -> Path:
    path = tmp_path / "in" / name
    path.parent.mkdir(exist_ok=True)
    if content is None:
        return path
    if content is HISTORY:
        write_frames(path, small_history())
    elif content == "folder":
        path.mkdir()
    elif callable(content):
        content(path)
    elif isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _one_error_line(capsys) -> str:
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err + cap.out
    lines = cap.err.splitlines()
    assert len(lines) == 1, cap.err
    assert lines[0].startswith("flightsim: error: ")
    return lines[0]


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_bad_input_is_one_line_exit_2_and_touches_no_file(tmp_path, capsys, case):
    name, content, extra, words, names = BAD_CASES[case]
    hist = _make_history(tmp_path, name, content)
    outdir = tmp_path / "out"
    outdir.mkdir()
    out, plot = outdir / "run.csv", outdir / "run.png"
    args = ["replay", str(hist), *extra, "--out", str(out), "--plot", str(plot)]
    before = _tree(tmp_path)

    assert main(args) == 2
    line = _one_error_line(capsys)
    if names:
        assert str({"history": hist, "out": out}[names]) in line, line
    for w in words:
        assert w in line, line
    assert _tree(tmp_path) == before, "a failing run created or changed a file"

    # an existing output is left byte-identical
    out.write_bytes(b"t_s\n0.0\nprevious run\n")
    plot.write_bytes(PNG_SIGNATURE + b"previous plot")
    before = _tree(tmp_path)
    assert main(args) == 2
    assert _one_error_line(capsys) == line
    assert _tree(tmp_path) == before


def test_plot_into_missing_folder_is_a_user_error(tmp_path, capsys):
    hist = _make_history(tmp_path, "h.csv", HISTORY)
    out = tmp_path / "o.csv"
    plot = tmp_path / "no" / "such" / "folder" / "p.png"
    assert main(["replay", str(hist), "--out", str(out), "--plot", str(plot)]) == 2
    assert str(plot) in _one_error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("case", ["non-finite value", "unsorted time", "non-uniform time"])
def test_error_messages_show_plain_numbers(tmp_path, capsys, case):
    name, content, extra, _, _ = BAD_CASES[case]
    hist = _make_history(tmp_path, name, content)
    assert main(["replay", str(hist), *extra]) == 2
    assert "np.float64" not in _one_error_line(capsys)


def _flightsim_command() -> list[str]:
    script = Path(sys.executable).with_name("flightsim")
    return [str(script)] if script.exists() else [sys.executable, "-m", "flightsim.cli"]


@pytest.mark.parametrize("case", ["empty file", "unknown --set name"])
def test_installed_command_exits_2_without_traceback(tmp_path, case):
    name, content, extra, words, _ = BAD_CASES[case]
    hist = _make_history(tmp_path, name, content)
    out = tmp_path / "o.csv"
    proc = subprocess.run([*_flightsim_command(), "replay", str(hist), *extra, "--out", str(out)],
                          capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "100"})
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flightsim: error: ") and all(w in lines[0] for w in words)
    assert not out.exists()


# ---------------------------------------------------------------- good input

def _assert_same_table(written: FrameTable, expected: FrameTable) -> None:
    assert written.names == expected.names
    for n in expected.names:
        assert written[n].tobytes() == expected[n].tobytes(), n


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_one_config_to_a_file_is_the_in_process_replay(tmp_path, capsys, suffix):
    hist = _make_history(tmp_path, "h.csv", HISTORY)
    out = tmp_path / ("a_folder_name_long_enough_to_pass_eighty_columns_" * 2) / f"run{suffix}"
    out.parent.mkdir()
    assert main(["replay", str(hist), "-c", "fc1/af1-1", "--out", str(out)]) == 0
    assert f"wrote {out}\n" in capsys.readouterr().out  # whole, on one line: a user copies it
    table = read_history(out)
    history = read_history(hist)
    assert table.n_frames == history.n_frames
    assert table["t_s"].tobytes() == history["t_s"].tobytes()
    assert set(OUT_COLUMNS) <= set(table.names)
    (expected,), _ = replay(history, [load_config("fc1/af1-1")])
    _assert_same_table(table, expected)
    assert np.ptp(table["theta_cmd_deg"]) > 0.1  # the pull-up pulse moved the cab
    if suffix == ".mcap":
        assert table.metadata["config"]["name"] == "fc1/af1-1"
        assert tomllib.loads(table.metadata["config"]["toml"])["heave"]["kp"] == 2.5


@pytest.mark.parametrize("fmt", ["csv", "mcap"])
def test_several_configs_to_a_folder(tmp_path, fmt):
    hist = _make_history(tmp_path, "h.csv", HISTORY)
    folder = tmp_path / "runs"
    names = ["final", "fc2/af2-1", "fc1/cw-3"]
    args = ["replay", str(hist), "--out", str(folder), "--format", fmt]
    for n in names:
        args += ["-c", n]
    assert main(args) == 0
    assert sorted(p.name for p in folder.iterdir()) == sorted(n.replace("/", "_") + "." + fmt for n in names)
    history = read_history(hist)
    expected, _ = replay(history, [load_config(n) for n in names])
    for n, exp in zip(names, expected):
        _assert_same_table(read_history(folder / (n.replace("/", "_") + "." + fmt)), exp)
    assert not np.array_equal(expected[0]["theta_cmd_deg"], expected[1]["theta_cmd_deg"])


def test_plant_none_replays_open_loop_on_the_recorded_feedback(tmp_path):
    """A closed-loop run's output carries the feedback the core read each frame,
    so replaying it open loop reproduces that run's commands bit for bit; and a
    history with arbitrary feedback columns gets them copied through."""
    hist = _make_history(tmp_path, "h.csv", HISTORY)
    closed = tmp_path / "closed.csv"
    opened = tmp_path / "open.csv"
    assert main(["replay", str(hist), "-c", "fc2/af1-3", "--out", str(closed)]) == 0
    assert main(["replay", str(closed), "-c", "fc2/af1-3", "--plant", "none", "--out", str(opened)]) == 0
    a, b = read_history(closed), read_history(opened)
    assert b.n_frames == a.n_frames
    for n in COMMAND_COLUMNS + FEEDBACK_COLUMNS + ("azhf_fps2", "accel_filt_g", "kp"):
        assert b[n].tobytes() == a[n].tobytes(), n
    # no plant computes a cab truth here: the logged one is carried through, not dropped
    assert b["az_cab_fps2"].tobytes() == a["az_cab_fps2"].tobytes()

    fb_hist = tmp_path / "fb.mcap"
    write_frames(fb_hist, small_history(feedback=True))
    out = tmp_path / "fb_out.mcap"
    assert main(["replay", str(fb_hist), "--plant", "none", "--out", str(out)]) == 0
    src, res = read_history(fb_hist), read_history(out)
    for n in FEEDBACK_COLUMNS:
        assert res[n].tobytes() == src[n].tobytes(), n
    (expected,), _ = replay(src, [load_config("final")], plant="none")
    _assert_same_table(res, expected)
    assert res.metadata["run"]["plant"] == "none"


def test_plot_writes_a_png(tmp_path):
    hist = _make_history(tmp_path, "h.csv", HISTORY)
    plot = tmp_path / "cmp.png"
    assert main(["replay", str(hist), "-c", "final", "-c", "fc1/cw-1", "--plot", str(plot)]) == 0
    data = plot.read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_presets_lists_the_thesis_23_and_the_mpc_ones(capsys):
    assert main(["presets"]) == 0
    text = capsys.readouterr().out
    names = preset_names()
    assert len(names) == 26 and len(set(names)) == 26 and names[-3:] == ["mpc", "mpc-preview", "mpc-perceived"]
    names = names[:-3]
    # Tables 5.1-5.6: F.C. I AF1 x4, AF2 x2, CW x4; F.C. II AF1 x4, AF2 x3, CW x5
    counts = {"fc1": {"af1": 4, "af2": 2, "cw": 4}, "fc2": {"af1": 4, "af2": 3, "cw": 5}}
    fc = [f"{c}/{a}-{i}" for c, algs in counts.items() for a, k in algs.items() for i in range(1, k + 1)]
    assert sorted(names) == sorted(fc + ["final"])
    for n in names:
        assert n in text, n


def test_presets_show_round_trips_through_a_toml_file(tmp_path, capsys):
    assert main(["presets", "--show", "fc2/af2-1"]) == 0
    text = capsys.readouterr().out
    data = tomllib.loads(text)
    assert data["name"] == "fc2/af2-1" and data["heave"]["algorithm"] == "AF2"
    path = tmp_path / "copy.toml"
    path.write_text(text)
    assert load_config(str(path)) == load_config("fc2/af2-1")


def test_presets_show_applies_set(capsys):
    assert main(["presets", "--show", "fc2/af2-1", "--set", "heave.kp=0.75"]) == 0
    assert tomllib.loads(capsys.readouterr().out)["heave"]["kp"] == 0.75
