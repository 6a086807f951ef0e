"""The flight recording's writer: the compiled message layout against the pure-Python one,
a writer that fails mid-flight, and a flight process killed under its writer (and its tanker)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader

from cueing.presets import load_config
from flightsim.errors import FlightsimError
from flightsim.fly.loop import Flight
from flightsim.fly.record import fly_recorded
from flightsim.fly.scenario import load_scenario
from maneuvers.frames import FrameTable
from maneuvers.io import FrameWriter, read_history

# names a %-template or a byte scanner could trip on, and numbers of every shape orjson writes
AWKWARD_NAMES = ("ax_fps2", "x%b", "100%_kp", 'q"uote', "back\\slash", "ünï", "theta_cmd_deg")
AWKWARD_VALUES = np.array([0.0, -0.0, 1.0, -1.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308,
                           1e16, 1e-7, 123456789.125, -0.1, 1 / 3, 6.02214076e23, 2.0 ** 52 + 1, 1e21, 1e22])


def _table(n: int, seed: int) -> tuple[FrameTable, dict]:
    rng = np.random.default_rng(seed)
    cols = {"t_s": np.arange(n) / 60.0}
    for name in AWKWARD_NAMES:
        v = rng.choice(AWKWARD_VALUES, n) * rng.choice([1.0, -1.0], n)
        mixed = rng.random(n) < 0.3
        v[mixed] = rng.standard_normal(mixed.sum()) * 10.0 ** rng.integers(-30, 30, mixed.sum())
        cols[name] = v
    extra = {"/extra/a": {"u%s": rng.standard_normal(n), "v": rng.choice(AWKWARD_VALUES, n)},
             "/extra/b": {}}
    return FrameTable(cols, {"m": {"k": "v"}}), extra


@pytest.mark.parametrize("n,seed", [(2, 0), (7, 1), (300, 2)])
def test_compiled_message_layout_writes_the_pure_python_bytes(tmp_path, n, seed):
    table, extra = _table(n, seed)
    start = 1_717_000_000_123_456_789                          # log time of t_s = 0, ns
    own_t = table["t_s"][::3] + 0.25 / 60.0                    # a topic of its own rate, off the frames' times
    own = np.random.default_rng(seed).choice(AWKWARD_VALUES, (len(own_t), 2))
    files = []
    for compiled in (False, True):
        path = tmp_path / f"{compiled}.mcap"
        with FrameWriter(path, table.names, table.metadata, {t: tuple(c) for t, c in extra.items()},
                         compiled=compiled, own_rate_topics={"/own": ("w", "x%")}, start_ns=start) as w:
            for a, b in ((0, 1), (1, n // 2), (n // 2, n)):          # chunks of 1, some, the rest frames
                sel = (own_t >= table["t_s"][a]) & (own_t < (table["t_s"][b] if b < n else np.inf))
                w.write_rows(np.column_stack([table[c][a:b] for c in table.names]),
                             {t: np.column_stack([v[a:b] for v in cols.values()]) if cols else np.empty((b - a, 0))
                              for t, cols in extra.items()}, {"/own": (own_t[sel], own[sel])})
        files.append(path.read_bytes())
    assert files[0] == files[1]
    # and those bytes are what they should be: every message is the JSON of its frame's numbers
    back = read_history(tmp_path / "True.mcap", require=())
    assert back.equals(table)
    seen = []
    with open(tmp_path / "True.mcap", "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/extra/a", "/extra/b", "/own"]):
            k = message.sequence
            got = json.loads(message.data)
            if channel.topic == "/own":
                seen.append(k)
                want = {"t_s": own_t[k], "w": own[k, 0], "x%": own[k, 1]}
            else:
                want = {"t_s": table["t_s"][k], **{c: v[k] for c, v in extra[channel.topic].items()}}
            assert got == want and message.log_time == message.publish_time == start + round(got["t_s"] * 1e9)
    assert seen == list(range(len(own_t)))


def test_a_writer_that_fails_mid_flight_is_one_error_and_leaves_nothing(tmp_path, monkeypatch):
    # the writer process (forked with this patch) fails on its third block: the flight stops with its error
    calls = []
    original = FrameWriter.write_rows

    def failing(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(FrameWriter, "write_rows", failing)
    sc = load_scenario("fc1", {"duration_s": 20.0})
    with pytest.raises(FlightsimError, match="No space left on device"):
        fly_recorded(Flight(sc, [load_config("final")]), [tmp_path / "f.mcap"])
    assert os.listdir(tmp_path) == []


def test_the_writer_of_a_killed_flight_removes_its_file_and_exits(tmp_path):
    script = ("import sys\n"
              "from pathlib import Path\n"
              "from cueing.presets import load_config\n"
              "from flightsim.fly.loop import Flight\n"
              "from flightsim.fly import record\n"
              "from flightsim.fly.scenario import load_scenario\n"
              "sc = load_scenario('fc1', {'duration_s': 3000.0})\n"
              "flight = Flight(sc, [load_config('final')])\n"
              "rec = record.Recorder(sc, flight.configs, [Path(sys.argv[1])])\n"
              "print(rec._proc.pid, flight.tk_ahead.pid, flush=True)\n"
              "flight.run([rec])\n")
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "k.mcap")], stdout=subprocess.PIPE, text=True)
    writer, tanker = map(int, proc.stdout.readline().split())
    time.sleep(1.0)                       # some blocks written
    assert len(os.listdir(tmp_path)) == 1
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 10.0    # the writer looks for its flight every second
    while time.monotonic() < deadline and (os.listdir(tmp_path) or _alive(writer) or _alive(tanker)):
        time.sleep(0.1)
    assert os.listdir(tmp_path) == [] and not _alive(writer) and not _alive(tanker)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[-1][0] != "Z"
    except FileNotFoundError:
        return False


def test_a_recording_replaces_the_previous_one_and_a_failed_commit_keeps_it(tmp_path, monkeypatch):
    out = tmp_path / "r.mcap"

    def fly(seed):
        sc = load_scenario("fc1", {"duration_s": 2.0, "settle_s": 0.5, "seed": seed})
        return fly_recorded(Flight(sc, [load_config("final")]), [out])

    fly(1)
    first = out.read_bytes()
    _, (path,) = fly(2)
    second = out.read_bytes()
    assert path == out and second != first and read_history(out).n_frames == 120
    _settles(tmp_path, ["r.mcap"])      # the second name the old file kept is gone once the writer is

    def refuse(self, metadata=None, to=None):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(FrameWriter, "commit", refuse)
    with pytest.raises(FlightsimError, match="Input/output error"):
        fly(3)
    assert out.read_bytes() == second
    _settles(tmp_path, ["r.mcap"])


def _settles(folder, names, timeout_s=10.0):
    deadline = time.monotonic() + timeout_s
    while sorted(os.listdir(folder)) != names and time.monotonic() < deadline:
        time.sleep(0.05)
    assert sorted(os.listdir(folder)) == names
