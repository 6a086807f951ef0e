"""The formation flight end to end: the task flown (formation held), determinism,
replay of the recording, divergence, interruption, the recording's schema,
--realtime pacing, and bad scenario files."""

from __future__ import annotations

import hashlib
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
from flightsim.fly.loop import Flight
from flightsim.fly.record import EXTRA_TOPICS, FRAME_TOPICS, fly_recorded
from flightsim.fly.scenario import load_scenario
from flightsim.fly.summary import summarize
from flightsim.fidelity.metrics import Limits, limit_time_frac
from flightsim.replay import replay
from maneuvers.io import read_history

CLI = [sys.executable, "-m", "flightsim.cli"]


def _fly(spec="fc1", out=None, **over):
    """(scenario, record) of a flight; with ``out`` also the recording's path."""
    sc = load_scenario(spec, over)
    flight = Flight(sc, [load_config(sc.cueing.config, sc.cueing.set)])
    if out is None:
        return sc, flight.run()
    rec, (path,) = fly_recorded(flight, [out])
    return sc, rec, path


@pytest.fixture(scope="module", params=["fc1", "fc2"])
def full_flight(request):
    return _fly(request.param)


def test_the_task_is_flown_and_formation_held_over_the_last_minute(full_flight):
    sc, rec = full_flight
    assert rec.stopped == "" and rec.n == 7200
    fe = rec.topic("/formation/error")
    last = fe["t_s"] >= 60.0
    # rendezvous: from 1,000 ft below and 1,900 ft behind the point into formation inside the first minute
    assert fe["dz_ft"][0] == pytest.approx(980.0, abs=1.0) and fe["dx_ft"][0] == pytest.approx(-1900.0, abs=1.0)
    assert fe["in_formation"][last].all()
    for c in ("dx_ft", "dy_ft", "dz_ft"):
        assert np.sqrt(np.mean(fe[c][last] ** 2)) < 20.0, c
    # it looks like a pilot flying: a pull-up (more than 1.3 g) and small corrections once in formation
    az = rec.topic("/aircraft/pilot_station")["az_fps2"]
    assert az.min() < -1.3 * 32.174
    assert 0.1 < az[last].std() < 0.2 * 32.174
    # the throttle does the speed: it moved, and the receiver closed at an overtake speed
    ctl = rec.topic("/pilot/controls")
    assert np.ptp(ctl["throttle"]) > 0.2 and fe["vx_fps"].max() > 30.0


def test_the_summary_counts_every_clamp_and_stop_as_the_sweeps_do(full_flight):
    # the time at a limit of the summary is the metrics module's over the recorded frames (all kept: 7,200)
    sc, rec = full_flight
    s = summarize(rec, sc.formation.capture_ft)
    table = {**rec.topic("/cueing/command"), **rec.topic("/cueing/internal"), **rec.topic("/plant/feedback")}
    frac = limit_time_frac(table, Limits.from_configs(rec.configs))
    assert s["cueing"][0]["limit_time_frac"] == pytest.approx(float(np.atleast_1d(frac)[0]), abs=1e-12)
    # corr_az (and its earlier key) is the correlation of the recorded cab a_z with the aircraft's, and the
    # cue has the aircraft's sign
    want = np.corrcoef(rec.topic("/aircraft/pilot_station")["az_fps2"], rec.topic("/plant/truth")["az_cab_fps2"])[0, 1]
    assert s["cueing"][0]["corr_az"] == pytest.approx(want, abs=1e-9) == s["cueing"][0]["az_correlation"]
    assert want > 0.1
    fe = rec.topic("/formation/error")
    last = fe["t_s"] >= fe["t_s"][-1] - 60.0
    assert s["formation"]["time_in_formation_frac"] == np.mean(fe["in_formation"][last])


def test_same_seed_gives_byte_identical_recordings_and_another_seed_does_not(tmp_path):
    digests = []
    for i, seed in enumerate((5, 5, 6)):
        _, _, p = _fly("fc1", tmp_path / f"r{i}.mcap", duration_s=8.0, seed=seed)
        digests.append(hashlib.sha256(p.read_bytes()).hexdigest())
    assert digests[0] == digests[1] != digests[2]


def test_replaying_the_recording_reproduces_the_cueing_outputs_exactly(tmp_path):
    _, _, p = _fly("fc2", tmp_path / "f.mcap", duration_s=12.0,
                   mangen=[{"channel": "az_fps2", "kind": "doublet", "amplitude": 3.0, "width_s": 0.5, "start_s": 5.0}])
    hist = read_history(p)
    (tab,), _ = replay(hist, [load_config("final")])
    for c in ("theta_cmd_deg", "phi_cmd_deg", "pitch_cmd_v", "azhf_fps2", "kp", "theta_meas_deg",
              "accel_meas_v", "az_cab_fps2"):
        assert np.array_equal(tab[c], hist[c]), c


def test_recording_schema_topics_and_metadata(tmp_path):
    sc, rec, p = _fly("fc1", tmp_path / "f.mcap", duration_s=5.0)
    with open(p, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        counts = {}
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            last = json.loads(message.data)
            props = json.loads(schema.data)["properties"]
            assert set(last) == set(props) and "t_s" in last
    assert set(counts) == set(FRAME_TOPICS) | set(EXTRA_TOPICS)
    assert all(n == rec.n for t, n in counts.items() if t != "/tanker/state")   # it has its own rate
    assert all(s.encoding == "jsonschema" for s in summary.schemas.values())
    assert all(c.message_encoding == "json" for c in summary.channels.values())
    assert "[receiver]" in meta["scenario"]["toml"] and "[heave]" in meta["config"]["toml"]
    by_topic = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    fields = set(json.loads(by_topic["/aircraft/pilot_station"].data)["properties"])
    assert fields == {"t_s", "ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf"}
    assert {"dx_ft", "dy_ft", "dz_ft"} <= set(json.loads(by_topic["/formation/error"].data)["properties"])


def _scenario(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_divergence_stops_with_a_message_and_a_valid_recording(tmp_path):
    # a pilot who pushes the wrong way on the pitch error departs controlled flight
    p = _scenario(tmp_path, "duration_s = 60.0\n[pilot.pitch]\ngain = -0.3\n")
    out = tmp_path / "d.mcap"
    res = subprocess.run(CLI + ["fly", str(p), "--out", str(out), "--no-plot", "-q"], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    msg = res.stderr.strip().splitlines()
    assert len(msg) == 1 and "flight stopped" in msg[0] and ("departed" in msg[0] or "ground" in msg[0]
                                                             or "lost" in msg[0]), msg
    hist = read_history(out)
    assert 10 < hist.n_frames < 3600


def test_ground_contact_is_divergence(tmp_path):
    p = _scenario(tmp_path, "duration_s = 60.0\n[tanker]\nalt_ft = 60.0\n")
    sc = load_scenario(str(p))
    rec = Flight(sc, [load_config("final")]).run()
    assert "ground" in rec.stopped and rec.n < 3600


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_flight_leaves_a_readable_recording_and_no_litter(tmp_path, sig, code):
    out = tmp_path / "i.mcap"
    proc = subprocess.Popen(CLI + ["fly", "fc1", "--duration", "3000", "--out", str(out), "--no-plot"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline().startswith("flightsim: flying fc1")   # the loop has started
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    hist = read_history(tmp_path / "i.partial.mcap")      # an interrupted flight's recording
    assert 2 <= hist.n_frames < 180000
    # written as it flew: every frame flown is in the file, which says why it ends there
    assert hist.metadata["flight"]["frames"] == str(hist.n_frames)
    assert hist.metadata["flight"]["stopped"].startswith("interrupted at t = ")
    assert sorted(os.listdir(tmp_path)) == ["i.partial.mcap"]


def test_an_interrupt_while_a_block_is_handed_on_records_every_frame_once(tmp_path):
    # SIGINT arrives after the recorder got block 2 and before the flight counts it handed on:
    # held until the hand-off ends, so the last flush does not send that block again
    from flightsim.fly.record import Recorder

    sc = load_scenario("fc1", {"duration_s": 8.0})
    flight = Flight(sc, [load_config("final")])
    recorder = Recorder(sc, flight.configs, [tmp_path / "i.mcap"])

    sent = []

    def ctrl_c(block):
        if block.k0 == 240 and not sent:
            sent.append(1)
            signal.raise_signal(signal.SIGINT)

    rec = flight.run([recorder, ctrl_c])
    (path,) = recorder.close(rec.stopped)
    assert isinstance(rec.interrupt, KeyboardInterrupt) and rec.stopped.startswith("interrupted at t = ")
    hist = read_history(path)
    assert hist.n_frames == rec.n == 360
    assert np.array_equal(hist["t_s"], np.arange(360) * flight.dt_s)


def test_realtime_paces_the_loop_to_the_wall_clock(tmp_path):
    res = subprocess.run(CLI + ["fly", "fc1", "--duration", "4", "--realtime", "--json", "--no-plot",
                                "--out", str(tmp_path / "r.mcap")], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    s = json.loads(res.stdout)
    assert 3.9 <= s["wall_s"] < 5.0
    assert s["realtime"]["jitter_ms_rms"] < 1000.0 / 60.0 and s["realtime"]["overruns"] < 24


@pytest.mark.parametrize("text,expect", [
    ("[tanker]\nktas = -5\n", "tanker.ktas: must be positive"),
    ("[tanker]\nrefuel = 3\n", "tanker.refuel: expected true or false"),
    ("[formation]\nbogus = 1\n", "formation.bogus: unknown setting"),
    ("[pilot.pitch]\ndelay_s = 2.0\n", "pilot.pitch.delay_s"),
    ("[turbulence]\nmodel = \"hurricane\"\n", "turbulence.model: must be one of"),
    ("duration_s = \"long\"\n", "duration_s: expected a number"),
    ("[rates]\ncueing_hz = 50.0\n", "rates.cueing_hz: must divide"),
    ("[[mangen]]\nchannel = \"az_fps2\"\nkind = \"wobble\"\n", "unknown kind"),
    ("[[mangen]]\nchannel = \"theta\"\nkind = \"step\"\namplitude = 1.0\n", "mangen[0].channel"),
    ("[cueing]\nconfig = \"nope\"\n", "unknown preset"),
    ("this is not toml", "not valid TOML"),
])
def test_bad_scenario_file_is_one_line_naming_the_field(tmp_path, text, expect):
    p = _scenario(tmp_path, text)
    res = subprocess.run(CLI + ["fly", str(p), "-q"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0], lines
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]


def test_unknown_scenario_lists_the_built_in_ones(tmp_path):
    res = subprocess.run(CLI + ["fly", "fc9"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 2 and "fc1, fc2" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_realtime_per_frame_cueing_equals_the_per_block_run():
    # the core runs every frame under --realtime and once per block otherwise: the kernel is chunk-invariant
    sc = load_scenario("fc1", {"duration_s": 2.0, "settle_s": 0.5})
    cfgs = [load_config("final"), load_config("fc1/cw-1")]
    batch = Flight(sc, cfgs).run()
    live = Flight(sc, cfgs).run(realtime=True)
    for i in range(len(cfgs)):
        for topic in ("/cueing/command", "/cueing/internal", "/plant/feedback", "/plant/truth"):
            a, b = batch.topic(topic, i), live.topic(topic, i)
            assert all(np.array_equal(a[c], b[c]) for c in a), (i, topic)


def test_flight_record_keeps_bounded_memory_and_exact_statistics(monkeypatch):
    # fed more frames than it keeps: every stride-th frame kept, the window and the a_z moments exact
    from flightsim.fly import loop

    monkeypatch.setattr(loop, "KEEP_FRAMES", 1000)
    rec = loop.FlightRecord([load_config("final")], 1.0 / 60.0, 10.0, np.zeros((1, 8)))
    rng = np.random.default_rng(2)
    n = 4500
    az = -32.174 + rng.standard_normal(n)
    # every column the window keeps, each its own numbers (the formation error's other columns too)
    fe = {c: rng.standard_normal(n) for c in loop.FORMATION_ERROR}
    fe["in_formation"] = (rng.random(n) < 0.3).astype(float)
    stick, qbar = rng.standard_normal(n), 100.0 + rng.random(n)
    # the pitch command on its +40 deg clamp at times, the cab on its -10 deg stop at others, the roll volts on their limit
    cue, plant = np.zeros((1, n, loop.N_OUTPUTS)), np.zeros((1, n, loop.N_PLANT_OUT))
    at = {"theta_cmd_deg": (loop.OUTPUT_NAMES, cue, 40.0), "roll_cmd_v": (loop.OUTPUT_NAMES, cue, -10.0),
          "theta_meas_deg": (loop.PLANT_FEEDBACK, plant, -10.0)}
    for name, (names, arr, v) in at.items():
        arr[0, :, names.index(name)] = np.where(rng.random(n) < 0.05, v, 0.5 * v)
    # blocks of uneven sizes, so the window's ring wraps inside a block and the stride doubles mid-block
    bounds = [0, *(k for k in np.cumsum(np.resize([170, 600, 37, 411], 20)).tolist() if k < n), n]
    for k0, k1 in zip(bounds[:-1], bounds[1:]):
        station = np.zeros((k1 - k0, 5))
        station[:, 2] = az[k0:k1]
        station[:, 4] = qbar[k0:k1]
        rows = np.zeros((k1 - k0, loop.N_ROW))
        for i, c in enumerate(loop.FORMATION_ERROR):
            rows[:, loop.ROW_SLICES["/formation/error"].start + i] = fe[c][k0:k1]
        rows[:, loop.ROW_SLICES["/pilot/controls"].start + loop.PILOT_CONTROLS.index("pitch_stick")] = stick[k0:k1]
        rec.add(loop.Block(k0, np.arange(k0, k1) / 60.0, station, rows, cue[:, k0:k1], plant[:, k0:k1]))
    t = rec.topic("/aircraft/pilot_station")["t_s"]
    assert rec.n == n and rec.stride == 8 and len(t) <= 1000
    assert np.array_equal(t, np.arange(0, n, 8) / 60.0)
    w = rec.window()
    assert np.array_equal(w["t_s"], np.arange(n - 600, n) / 60.0)
    for c in ("dx_ft", "dy_ft", "dz_ft", "in_formation"):
        assert np.array_equal(w[c], fe[c][-600:]), c
    assert np.array_equal(w["az_fps2"], az[-600:]) and np.array_equal(w["pitch_stick"], stick[-600:])
    assert np.array_equal(w["qbar_psf"], qbar[-600:])
    table = {name: arr[0, :, names.index(name)] for name, (names, arr, _) in at.items()}
    frac = limit_time_frac(table, Limits.from_configs([load_config("final")]))
    assert 0.1 < rec.limit_frames[0] / n == pytest.approx(float(np.atleast_1d(frac)[0]), abs=0.0)
    k, s1, s2 = rec.az_sums
    assert rec.az_ref + s1 / k == pytest.approx(az.mean(), rel=1e-13)
    assert np.sqrt(s2 / k - (s1 / k) ** 2) == pytest.approx(az.std(), rel=1e-9)
    assert (rec.az_min, rec.az_max) == (az.min(), az.max())


def test_in_formation_the_tanker_refuels_the_receiver(full_flight):
    sc, rec = full_flight
    ac = rec.topic("/aircraft/state")
    fe = rec.topic("/formation/error")
    start = ac["fuel_lbs"][0]
    # before capture the receiver burns fuel; once held in formation the boom gives it back every second
    assert ac["fuel_lbs"][fe["t_s"] < rec.capture_s].min() < start - 20.0
    assert ac["fuel_lbs"][fe["t_s"] >= 60.0].min() > start - 5.0


def test_without_refuelling_running_dry_stops_the_flight_clearly():
    sc = load_scenario("fc1", {"duration_s": 60.0, "tanker": {"refuel": False}})
    flight = Flight(sc, [load_config("final")])
    for i in range(flight.n_tanks):            # 30 lb above the reserve
        flight.rx[f"propulsion/tank[{i}]/contents-lbs"] = 130.0 / flight.n_tanks
    rec = flight.run()
    assert rec.stopped.startswith("receiver out of fuel at t = ") and 2 < rec.n < 3600


def test_duration_beyond_the_fuel_without_refuelling_is_one_line(tmp_path):
    p = _scenario(tmp_path, "duration_s = 30000.0\n[tanker]\nrefuel = false\n")
    res = subprocess.run(CLI + ["fly", str(p), "-q"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "duration_s: 30000 s is beyond the receiver's fuel" in lines[0], lines
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]
