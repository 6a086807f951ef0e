"""fly --live: a loopback client of the Foxglove WebSocket protocol sees the recording's channels,
schemas and messages (byte for byte, at the recording's log times) and the 3D scene; the scene's
geometry checked against analytic rotations and the flight's own local frame."""

import math
import socket
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")

from cueing.presets import load_config  # noqa: E402
from flightsim.fly.geometry import LocalFrame  # noqa: E402
from flightsim.fly.loop import Flight  # noqa: E402
from flightsim.fly.record import fly_recorded, recording_channels, start_ns  # noqa: E402
from flightsim.fly.scenario import load_scenario  # noqa: E402
from flightsim.live.client import WatchClient  # noqa: E402
from flightsim.live.scene import FT_TO_M, offset_nwu_m, quaternion_nwu  # noqa: E402
from flightsim.live.server import SCENE_EVERY, SCENE_TOPIC, LiveView  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def watched(tmp_path_factory):
    """A 4 s flight served live to a subscribed client, and its recording."""
    path = tmp_path_factory.mktemp("live") / "l.mcap"
    sc = load_scenario("fc1", {"duration_s": 4.0})
    flight = Flight(sc, [load_config("final", [])])
    start = start_ns(sc, False)
    view = LiveView(flight, start, port=0)
    client = WatchClient(view.port)
    client.advertised(len(recording_channels()) + 1)
    client.subscribe_all()
    reader = threading.Thread(target=client.run, daemon=True)
    reader.start()
    time.sleep(0.5)                     # the subscriptions reach the server before the first block
    try:
        rec, written = fly_recorded(flight, [path], observers=[view], start=start)
        view.drain()
        _, recorded = _recorded(written[0])
        n = sum(map(len, recorded.values())) + math.ceil(rec.n / SCENE_EVERY)
        deadline = time.monotonic() + 20
        while len(client.messages) < n and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        view.close()
    client.close()
    reader.join(5)
    return client, written[0], view, rec


def _recorded(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        schemas = {summary.channels[c].topic: summary.schemas[summary.channels[c].schema_id]
                   for c in summary.channels}
        msgs = defaultdict(list)
        for _, ch, m in r.iter_messages(log_time_order=False):
            msgs[ch.topic].append((m.log_time, m.data))
    return schemas, msgs


def test_the_client_is_advertised_every_recorded_topic_with_the_recording_schema(watched):
    client, path, _, _ = watched
    schemas, _ = _recorded(path)
    adv = {c["topic"]: c for c in client.channels.values()}
    assert set(adv) == set(schemas) | {SCENE_TOPIC}
    for topic, s in schemas.items():
        assert adv[topic]["encoding"] == "json"
        assert adv[topic]["schemaEncoding"] == "jsonschema"
        assert adv[topic]["schemaName"] == s.name
        assert adv[topic]["schema"].encode() == s.data, topic
    assert adv[SCENE_TOPIC]["schemaName"] == "foxglove.SceneUpdate"


def test_the_live_messages_are_the_recording_messages(watched):
    client, path, view, _ = watched
    _, recorded = _recorded(path)
    live = defaultdict(list)
    for topic, ns, data in client.messages:
        live[topic].append((ns, data))
    assert view.dropped == 0
    for topic, msgs in recorded.items():
        assert sorted(live[topic]) == sorted(msgs), topic
    assert {t for t in live} == set(recorded) | {SCENE_TOPIC}


def test_the_scene_is_built_from_the_recorded_states(watched):
    """Every SCENE_EVERY-th frame's /scene message equals the scene made from the recording's values."""
    from foxglove.messages import Timestamp

    from flightsim.live.scene import scene
    from maneuvers.io import read_history

    client, path, view, rec = watched
    got = sorted((ns, data) for topic, ns, data in client.messages if topic == SCENE_TOPIC)
    assert len(got) == math.ceil(rec.n / SCENE_EVERY)
    _, recorded = _recorded(path)
    import json

    def series(topic):
        return [json.loads(d) for _, d in sorted(recorded[topic])]

    ac, fb = series("/aircraft/state"), series("/plant/feedback")
    tk = {m["t_s"]: m for m in series("/tanker/state")}
    tk_times = sorted(tk)
    pose = ("lat_deg", "lon_deg", "alt_ft", "phi_deg", "theta_deg", "psi_deg")
    for k in (0, SCENE_EVERY * 7):
        ns, data = got[k // SCENE_EVERY]
        t_s = ac[k]["t_s"]
        held = tk[max(t for t in tk_times if t <= t_s + 1e-9)]      # the tanker state the frame used
        expect = scene(Timestamp(sec=ns // 10 ** 9, nsec=ns % 10 ** 9), [ac[k][f] for f in pose],
                       [held[f] for f in pose], (fb[k]["theta_meas_deg"], fb[k]["phi_meas_deg"]), False,
                       view.radii_ft)
        assert data == expect.encode()


def _rotate(q, v):
    w, x, y, z = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


@pytest.mark.parametrize("phi, theta, psi, body, nwu", [
    (0, 0, 90, (1, 0, 0), (0, -1, 0)),                   # heading east: the nose points -west
    (0, 10, 0, (1, 0, 0), (math.cos(math.radians(10)), 0, math.sin(math.radians(10)))),   # nose up
    (30, 0, 0, (0, 1, 0), (0, -math.cos(math.radians(30)), -math.sin(math.radians(30)))),  # right wing down
    (0, 0, 0, (0, 0, 1), (0, 0, -1)),                    # body z down is world down
])
def test_the_attitude_quaternion_turns_body_axes_as_the_euler_angles_do(phi, theta, psi, body, nwu):
    # body vectors in FRD; the quaternion turns FLU into NWU, so FRD (x, y, z) is FLU (x, -y, -z)
    b = np.array(body, dtype=float) * (1, -1, -1)
    assert np.allclose(_rotate(quaternion_nwu(phi, theta, psi), b), nwu, atol=1e-12)


def test_the_receiver_offset_inverts_the_flights_local_frame():
    lf = LocalFrame(math.radians(37.0), math.radians(-76.3), 2000.0)
    lat, lon, h = lf.geodetic(-100.0, 40.0, 20.0)           # 100 ft south, 40 ft east, 20 ft below
    off = offset_nwu_m((math.degrees(lat), math.degrees(lon), h), (37.0, -76.3, 2000.0), (lf.r_m_ft, lf.r_n_cos_ft))
    assert np.allclose(off, np.array([-100.0, -40.0, -20.0]) * FT_TO_M, atol=1e-6)


def test_a_taken_port_is_one_line_and_exit_2(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "flightsim.cli", "fly", "fc1", "--duration", "4", "--no-plot",
                            "--out", str(tmp_path / "x.mcap"), "--live", "--live-port", str(port)],
                           capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().count("\n") == 0 and f"--live: cannot serve on 127.0.0.1:{port}" in r.stderr
    assert not (tmp_path / "x.mcap").exists()


def test_fly_live_serves_a_real_time_flight_to_a_client(tmp_path):
    """The command as a person runs it: `fly --realtime --live` names its address, a client subscribed
    early receives every channel while the flight flies, and the summary counts the blocks served."""
    import json

    proc = subprocess.Popen([sys.executable, "-m", "flightsim.cli", "fly", "fc1", "--duration", "5", "--no-plot",
                             "--json", "--realtime", "--out", str(tmp_path / "l.mcap"), "--live", "--live-port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        line = proc.stderr.readline()
        while "live at ws://" not in line:
            assert line, "no live address on stderr"
            line = proc.stderr.readline()
        port = int(line.split("ws://127.0.0.1:")[1].split()[0])
        client = WatchClient(port)
        client.advertised(len(recording_channels()) + 1)
        client.subscribe_all()
        client.run()                                        # until the flight's end stops the server
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    topics = {t for t, _, _ in client.messages}
    assert topics == {c["topic"] for c in client.channels.values()}
    assert json.loads(out)["live"]["blocks_published"] == 3 and json.loads(out)["live"]["blocks_dropped"] == 0
