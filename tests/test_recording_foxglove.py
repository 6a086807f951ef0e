"""Recordings as Foxglove and MCAP readers take them: log times from the flight's start time,
the header's profile, every field's unit and meaning in its schema, /tanker/state at the
tanker's own rate, an interrupted flight's recording under its own name, the main job's
outputs ignored by git."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from cueing.presets import load_config
from flightsim.cli import main
from flightsim.fly.loop import Flight
from flightsim.fly.record import fly_recorded
from flightsim.fly.scenario import load_scenario
from maneuvers.io import read_history

CLI = [sys.executable, "-m", "flightsim.cli"]
ROOT = Path(__file__).resolve().parents[1]


def _fly(out, realtime=False, **over):
    sc = load_scenario("fc1", {"duration_s": 3.0, "settle_s": 0.5, **over})
    rec, (path,) = fly_recorded(Flight(sc, [load_config("final")]), [out], realtime=realtime)
    return rec, path


def _messages(path, topics=None):
    with open(path, "rb") as f:
        reader = make_reader(f)
        return reader.get_header(), reader.get_summary(), [(c.topic, m, json.loads(m.data))
                                                            for _, c, m in reader.iter_messages(topics=topics)]


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A 3 s flight starting at 15:30 Central European Summer Time on 1 June 2024."""
    return _fly(tmp_path_factory.mktemp("rec") / "f.mcap", start_utc="2024-06-01T15:30:00+02:00")


def test_log_time_is_the_scenario_start_plus_the_flights_own_time(flown):
    rec, path = flown
    start = int(datetime(2024, 6, 1, 13, 30, tzinfo=timezone.utc).timestamp()) * 10**9
    header, summary, msgs = _messages(path)
    assert header.profile == "flightsim"
    for topic, m, data in msgs:
        assert m.log_time == m.publish_time == start + round(data["t_s"] * 1e9), topic
    assert summary.statistics.message_start_time == start
    hist = read_history(path)
    assert hist["t_s"][0] == 0.0 and hist.metadata["run"]["start_utc"] == "2024-06-01T13:30:00Z"


def test_the_default_start_is_stated_and_realtime_takes_the_wall_clock(tmp_path):
    _, path = _fly(tmp_path / "d.mcap", duration_s=1.0)
    _, summary, _ = _messages(path)
    assert summary.statistics.message_start_time == 946728000 * 10**9     # 2000-01-01T12:00:00Z
    before = time.time_ns()
    _, path = _fly(tmp_path / "r.mcap", realtime=True, duration_s=1.0)
    after = time.time_ns()
    _, summary, _ = _messages(path)
    assert before <= summary.statistics.message_start_time <= after
    assert read_history(path).metadata["run"]["start_from"] == "the wall clock (--realtime)"


@pytest.mark.parametrize("bad", ["2000-01-01T12:00:00", "yesterday", "1969-12-31T23:00:00Z"])
def test_a_bad_start_time_is_one_line_naming_the_setting(tmp_path, capsys, bad):
    p = tmp_path / "s.toml"
    p.write_text(f'start_utc = "{bad}"\n')
    assert main(["fly", str(p), "--no-plot", "--out", str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "start_utc: must be a UTC date and time" in err[0]
    assert os.listdir(tmp_path) == ["s.toml"]


_DESCRIPTION = re.compile(r"^unit: (?P<unit>[^;]+); (?P<meaning>\S.{5,})$")


def _schemas(path):
    _, summary, _ = _messages(path, topics=[])
    return {c.topic: json.loads(summary.schemas[c.schema_id].data) for c in summary.channels.values()}


def _check_described(path):
    units = {}
    for topic, schema in _schemas(path).items():
        assert len(schema["description"]) > 20, topic
        for name, prop in schema["properties"].items():
            m = _DESCRIPTION.match(prop.get("description", ""))
            assert m and m["unit"] != "not stated", (topic, name, prop)
            units[topic, name] = m["unit"]
    return units


def test_every_field_of_a_recording_and_of_a_replay_has_its_unit_and_meaning(flown, tmp_path):
    units = _check_described(flown[1])
    # the fields the issue found without one, and a few whose unit the name does not carry
    assert units["/aircraft/state", "alt_ft"] == units["/formation/error", "dx_ft"] == "ft"
    assert units["/aircraft/state", "ktas"] == units["/tanker/state", "ktas"] == "kt"
    assert units["/cueing/internal", "kp"] == units["/formation/error", "in_formation"] == "1"
    assert units["/aircraft/state", "lat_deg"] == "deg" and units["/aircraft/state", "nz_g"] == "g"
    assert units["/pilot/controls", "theta_cmd_deg"] == units["/cueing/command", "theta_cmd_deg"] == "deg"
    out = tmp_path / "replay.mcap"
    assert main(["replay", str(flown[1]), "-c", "final", "-q", "--out", str(out)]) == 0
    assert set(_check_described(out)) >= {("/cueing/internal", "fault"), ("/plant/truth", "az_cab_fps2")}


def _runs(rows):
    """Index of the first row of each run of equal rows."""
    change = np.any(rows[1:] != rows[:-1], axis=1)
    return np.concatenate(([0], np.flatnonzero(change) + 1))


@pytest.mark.parametrize("tanker_hz", [15.0, 40.0])
def test_tanker_state_is_published_at_its_own_rate_and_loses_nothing(tmp_path, tanker_hz):
    rec, path = _fly(tmp_path / "t.mcap", rates={"tanker_hz": tanker_hz})
    held = rec.topic("/tanker/state")                   # the flight's own record: every frame, held values
    names = [c for c in held if c != "t_s"]
    rows = np.column_stack([held[c] for c in names])
    first = _runs(rows)                                 # each new tanker state, found by its values changing
    _, _, msgs = _messages(path, topics=["/tanker/state"])
    got = np.array([[d[c] for c in names] for _, _, d in msgs])
    assert np.array_equal(got, rows[first])
    t_msg = np.array([d["t_s"] for _, _, d in msgs])
    assert np.allclose(t_msg, np.arange(len(msgs)) / tanker_hz, rtol=0, atol=1e-12)
    t_frame = held["t_s"][first]                        # a state is first seen at the frame after it was made
    assert np.all((t_msg <= t_frame + 1e-12) & (t_msg > t_frame - 1.0 / tanker_hz))
    if tanker_hz == 15.0:
        assert len(msgs) == rec.n // 4 and np.all(np.diff(first) == 4)   # each state held 4 frames at 60 Hz


def test_an_interrupted_fly_keeps_the_complete_recording_and_the_partial_one_beside_it(flown, tmp_path):
    out = tmp_path / "fc1.mcap"
    out.write_bytes(flown[1].read_bytes())                # a complete recording of an earlier flight
    complete = out.read_bytes()
    plots = tmp_path / "plots"
    proc = subprocess.Popen(CLI + ["fly", "fc1", "--realtime", "--duration", "30", "--out", str(out),
                                   "--plot", str(plots)], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline().startswith("flightsim: flying fc1")   # the loop has started
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    stdout, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert out.read_bytes() == complete
    partial = tmp_path / "fc1.partial.mcap"
    hist = read_history(partial)
    assert 60 <= hist.n_frames < 30 * 60
    assert hist.metadata["flight"]["partial"] == "true"
    assert hist.metadata["flight"]["stopped"].startswith("interrupted at t = ")
    assert f"wrote {partial}" in stdout and ".png" not in stdout          # no plots drawn
    assert sorted(os.listdir(tmp_path)) == ["fc1.mcap", "fc1.partial.mcap"]   # no plots, no temporaries


def test_the_main_jobs_outputs_are_ignored_by_git():
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    paths = ["fc1.mcap", "fc2.mcap", "fc1.partial.mcap", "fc1-plots/az.png", "fc2-plots/cab.png"]
    res = subprocess.run(["git", "check-ignore", "--no-index", *paths], cwd=ROOT, capture_output=True, text=True)
    assert res.stdout.split() == paths
    kept = subprocess.run(["git", "check-ignore", "--no-index", "maneuvers/histories/fc1.csv", "docs/fly.md"],
                          cwd=ROOT, capture_output=True, text=True)
    assert kept.stdout == ""
