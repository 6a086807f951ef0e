"""flightsim fly with MAVLink: a ground station on loopback watches, a networked base flies the plant."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from mavlink_listener import Listener, free_port  # noqa: E402

from cueing.presets import load_config  # noqa: E402
from flightsim.cli import main  # noqa: E402
from flightsim.mavlink.platform import NetworkedPlant, PlatformServer  # noqa: E402
from maneuvers.io import read_history  # noqa: E402

CMD = ("theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg")


def fly(tmp_path, name, *extra, capsys):
    out = tmp_path / f"{name}.mcap"
    code = main(["fly", "fc1", "--duration", "4", "--no-plot", "--json", "--out", str(out), *extra])
    assert code == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out), read_history(out)


def test_ground_station_watches_in_realtime_and_a_networked_base_flies_the_same(tmp_path, capsys, monkeypatch):
    gcs_port = free_port()
    gcs = Listener(gcs_port)
    try:
        summary, ref = fly(tmp_path, "rt", "--realtime", "--mavlink", f"udpout:127.0.0.1:{gcs_port}",
                           "--mavlink-rate-hz", "20", capsys=capsys)
    finally:
        gcs.wait_until(lambda g: len(g.of(1, "ATTITUDE")) >= 80, 5.0)
        gcs.close()
    assert summary["telemetry"]["frames_sent"] == 80 and summary["telemetry"]["rate_hz"] == 20
    for kind in ("ATTITUDE", "GLOBAL_POSITION_INT", "VFR_HUD", "HIGHRES_IMU", "HIL_STATE_QUATERNION"):
        assert len(gcs.of(1, kind)) == 80, kind
    assert len(gcs.of(154, "ATTITUDE")) == 80 and len(gcs.of(154, "ATTITUDE_TARGET")) == 80
    assert len(gcs.of(1, "HEARTBEAT")) == 4
    # the stream says what the recording says (frame 0, 3, ... at 20 Hz)
    att = gcs.of(1, "ATTITUDE")
    assert [m.time_boot_ms for m in att[:3]] == [0, 50, 100]
    gp = gcs.of(1, "GLOBAL_POSITION_INT")[10]
    hud = gcs.of(1, "VFR_HUD")[10]
    assert hud.airspeed == pytest.approx(205 * 1852 / 3600, rel=0.05)      # fc1: the receiver at 205 KTAS, 1,000 ft
    assert gp.alt == pytest.approx(1000 * 304.8, rel=0.01)
    imu = gcs.of(1, "HIGHRES_IMU")
    az = ref["az_fps2"][::3] * 0.3048
    assert np.allclose([m.zacc for m in imu], az, rtol=1e-6, atol=1e-5)   # float32 of the pilot station's a_z

    # the same flight on a networked base (and faster than real time, watched too):
    # equal commands to float32 on a clean link. The base runs on a thread of this process, so
    # it answers only when the flight lets go of the GIL: on a loaded CI machine that took more
    # than the 0.1 s a frame waits (3 frames of 240 once); this checks what the link carries, so
    # each frame may wait 2 s here
    real_init = NetworkedPlant.__init__

    def patient(self, *args, **kw):
        real_init(self, *args, **{**kw, "wait_s": 2.0})

    monkeypatch.setattr(NetworkedPlant, "__init__", patient)
    port, gcs_port = free_port(), free_port()
    gcs = Listener(gcs_port)
    srv = PlatformServer(f"udpin:127.0.0.1:{port}", load_config("final", []))
    done = []
    thread = threading.Thread(target=srv.serve, kwargs={"until": lambda: bool(done)}, daemon=True)
    thread.start()
    try:
        summary2, net = fly(tmp_path, "net", "--platform", f"udpout:127.0.0.1:{port}",
                            "--mavlink", f"udpout:127.0.0.1:{gcs_port}", capsys=capsys)
    finally:
        done.append(1)
        thread.join(5)
        srv.close()
        gcs.wait_until(lambda g: len(g.of(1, "ATTITUDE")) >= 40, 5.0)
        gcs.close()
    assert len(gcs.of(1, "ATTITUDE")) == 40 and len(gcs.of(154, "ATTITUDE_TARGET")) == 40   # 10 Hz by default
    meas = gcs.of(154, "ATTITUDE")
    assert np.allclose([np.degrees(m.pitch) for m in meas], net["theta_meas_deg"][::6], atol=1e-5)
    p = summary2["platform"]
    assert p["frames"] == 240 and p["frames_without_feedback"] == 0 and p["events"] == []
    assert srv.stats["setpoints"] == 240
    assert np.abs(ref["theta_cmd_deg"]).max() > 0.1
    for c in CMD + ("theta_meas_deg", "phi_meas_deg"):
        assert np.allclose(net[c], ref[c], atol=2e-5, rtol=0), c


def test_fly_on_a_base_that_is_not_there_and_bad_urls_are_one_line(tmp_path, capsys):
    t0 = time.monotonic()
    port = free_port()
    assert main(["fly", "fc1", "--duration", "4", "--no-plot", "--out", str(tmp_path / "x.mcap"),
                 "--platform", f"udpout:127.0.0.1:{port}"]) == 2
    assert time.monotonic() - t0 < 120
    assert main(["fly", "fc1", "--mavlink", "tcp:1.2.3.4:5", "--out", str(tmp_path / "y.mcap")]) == 2
    assert main(["fly", "fc1", "-c", "final", "-c", "fc1/cw-1", "--platform", "udpout:127.0.0.1:14600",
                 "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    err = [line for line in err if line.startswith("flightsim: error:")]
    assert len(err) == 3
    assert "no motion base answered" in err[0] and "--mavlink 'tcp:1.2.3.4:5'" in err[1] and "one configuration" in err[2]
    assert not (tmp_path / "x.mcap").exists() and not any(tmp_path.iterdir())
