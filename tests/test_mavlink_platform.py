"""The networked motion base on loopback: exact on a clean link, inside the envelope through a bad one."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from mavlink_listener import free_port  # noqa: E402

from cueing.batch import N_METRICS, closed_loop_state, run_closed_loop_chunk  # noqa: E402
from cueing.core import compile_params  # noqa: E402
from cueing.layout import N_OUTPUTS, OUTPUT_NAMES  # noqa: E402
from cueing.plant import N_OUT, build_plant  # noqa: E402
from cueing.presets import load_config  # noqa: E402
from flightsim.cli import main  # noqa: E402
from flightsim.errors import FlightsimError  # noqa: E402
from flightsim.mavlink.platform import NetworkedPlant, PlatformServer, flown_by  # noqa: E402
from flightsim.mavlink.proxy import LossyProxy  # noqa: E402

DT = 1.0 / 60.0
TH, PH, PS, FAULT = (OUTPUT_NAMES.index(n) for n in ("theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg", "fault"))
VOLTS = [OUTPUT_NAMES.index(n) for n in ("pitch_cmd_v", "roll_cmd_v", "yaw_cmd_v")]
CFG = load_config("final", ["plant.sensor.noise_v_rms=0"])


def inputs(seconds: float) -> np.ndarray:
    """A heave sine from 1 s on, a sway sine, level q-bar: commands that move every axis."""
    t = np.arange(int(round(seconds / DT))) * DT
    u = np.zeros((len(t), 5))
    u[:, 1] = 3.0 * np.sin(1.3 * t)
    u[:, 2] = -32.174 + 8.0 * np.sin(2 * np.pi * 0.5 * t) * (t > 1.0)
    u[:, 3] = 20.0 * np.sin(0.9 * t)
    u[:, 4] = 134.0
    return u


def run(step, u):
    P = compile_params(CFG, DT)[None]
    plant = build_plant(CFG.plant, DT)
    S, PS_, Y = closed_loop_state(1, plant.initial_state())
    out, fb, M = np.zeros((1, len(u), N_OUTPUTS)), np.zeros((1, len(u), N_OUT)), np.zeros((1, N_METRICS))
    o1, f1 = np.zeros((1, 1, N_OUTPUTS)), np.zeros((1, 1, N_OUT))
    for k in range(len(u)):
        step(P, plant.params[None], S, PS_, Y, u[k:k + 1], o1, f1, M, k)
        out[:, k], fb[:, k] = o1[:, 0], f1[:, 0]
    return out[0], fb[0]


class Server:
    """A PlatformServer on a thread (``stop()`` ends it: a dead peer)."""

    def __init__(self, port):
        self.srv = PlatformServer(f"udpin:127.0.0.1:{port}", CFG)
        self.done = False
        self.thread = threading.Thread(target=self.srv.serve, kwargs={"until": lambda: self.done}, daemon=True)
        self.thread.start()

    def stop(self):
        self.done = True
        self.thread.join(5)
        self.srv.close()


def client(port, **kw):
    """A connected client and the frame step of its loop (``cueing.host.HostPlantLoop``)."""
    c = NetworkedPlant(f"udpout:127.0.0.1:{port}", CFG, DT, **kw)
    step = flown_by(c, compile_params(CFG, DT)[None]).closed_loop_chunk
    c.connect()
    return c, step


def assert_in_envelope(out):
    lim = CFG.limits
    assert np.all((out[:, TH] >= lim.pitch_min_deg) & (out[:, TH] <= lim.pitch_max_deg))
    assert np.all(np.abs(out[:, PH]) <= lim.roll_max_deg) and np.all(np.abs(out[:, PS]) <= lim.yaw_max_deg)
    assert np.all(np.abs(out[:, VOLTS]) <= lim.volt_limit_v)
    assert np.isfinite(out).all()


def assert_faded(out, k_lost):
    """After the loss: a fault, each axis at most the fade rate, ending parked exactly on neutral."""
    sf = CFG.safety
    faulted = np.flatnonzero(out[:, FAULT] > 0)
    assert faulted.size and faulted[0] > k_lost
    k = faulted[0]
    assert k - k_lost <= int(np.ceil((sf.hold_timeout_s + 0.5) / DT))   # feedback timeout + the core's hold
    rates = np.abs(np.diff(out[k:, [TH, PH, PS]], axis=0)) / DT
    assert rates.max() <= sf.fade_rate_dps * (1 + 1e-9)
    assert np.all(out[-1, [TH, PH, PS]] == 0.0)


@pytest.fixture
def server():
    port = free_port()
    s = Server(port)
    yield port, s
    s.stop()


def test_clean_link_equals_the_in_process_plant(server):
    u = inputs(3.0)
    ref, ref_fb = run(run_closed_loop_chunk, u)
    c, step_c = client(server[0])
    try:
        net, net_fb = run(step_c, u)
    finally:
        c.close()
    assert np.abs(ref[:, TH]).max() > 0.3 and np.abs(ref[:, PH]).max() > 0.3   # the commands move
    # float32 on the wire: angles to ~1e-7 rad
    assert np.allclose(net[:, [TH, PH, PS]], ref[:, [TH, PH, PS]], atol=2e-5, rtol=0)
    assert np.allclose(net_fb[:, :4], ref_fb[:, :4], atol=2e-5, rtol=0)
    assert c.report.frames_without_feedback == 0 and c.report.events == []


def test_loss_duplication_delay_and_reordering_stay_in_the_envelope(server):
    proxy = LossyProxy(server[0], seed=3, loss_up=0.08, loss_down=0.08, dup=0.1, delay_s=0.002, jitter_s=0.03)
    c, step_c = client(proxy.port, wait_s=0.02)
    try:
        out, _ = run(step_c, inputs(4.0))
    finally:
        c.close()
        proxy.close()
    r = c.report
    assert r.frames_without_feedback > 0 and r.samples_duplicate > 0 and r.samples_late > 0
    assert server[1].srv.stats["duplicate_or_late"] > 0 and server[1].srv.stats["frames_extrapolated"] > 0
    assert_in_envelope(out)


def test_dead_peer_fades_to_neutral_without_waiting(server):
    proxy = LossyProxy(server[0])
    c, step_c = client(proxy.port, feedback_timeout_s=0.2)
    u = inputs(5.0)
    k_lost = int(2.0 / DT)

    def step(*a):
        if a[-1] == k_lost:
            proxy.cut = True   # nothing crosses from here on
        step_c(*a)

    t0 = time.monotonic()
    try:
        out, fb = run(step, u)
    finally:
        c.close()
        proxy.close()
    assert_in_envelope(out)
    assert np.abs(out[k_lost, [TH, PH]]).max() > 0.1            # it was moving when the link went
    assert_faded(out, k_lost)
    assert c.report.events[0][1].startswith("no feedback from the base")
    # declared within feedback_timeout_s of wall time, which the waiting frames outrun
    assert k_lost * DT < c.report.events[0][0] <= k_lost * DT + 0.2 + DT
    assert np.isfinite(fb).all()                                # the recording keeps the last sample
    # the fault has its own entry: when (the frame it latched), why (the link's state), how long
    (fault,) = c.report.faults
    assert fault["t_s"] == pytest.approx(np.flatnonzero(out[:, FAULT] > 0)[0] * DT)
    assert fault["why"] == c.report.events[0][1] and fault["frames"] == int((out[:, FAULT] > 0).sum())
    assert time.monotonic() - t0 < 30.0                          # unhealthy frames wait for nothing


def test_lost_heartbeats_fade_although_feedback_comes(server):
    proxy = LossyProxy(server[0], drop_msgid=0)   # HEARTBEAT is message 0
    c, step_c = client(proxy.port, heartbeat_timeout_s=0.2)

    def paced(*a):
        # a loopback frame takes well under 1 ms: 240 of them could end before the 0.2 s
        # timeout passes in wall time, so they are paced to 5 ms (the timeout falls near frame 40)
        time.sleep(0.005)
        step_c(*a)

    try:
        out, _ = run(paced, inputs(4.0))
    finally:
        c.close()
        proxy.close()
    assert c.report.events[0][1] == "no heartbeat from the base"
    assert_in_envelope(out)
    assert out[-1, FAULT] == 1.0


def test_no_base_is_a_clear_error():
    with pytest.raises(FlightsimError, match="no motion base answered within 0.3 s"):
        NetworkedPlant(f"udpout:127.0.0.1:{free_port()}", CFG, DT, connect_timeout_s=0.3).connect()


def test_platform_process_killed_mid_run_and_terminated_cleanly(tmp_path):
    port = free_port()
    cmd = [sys.executable, "-m", "flightsim.cli", "platform", "--listen", f"udpin:127.0.0.1:{port}",
           "--set", "plant.sensor.noise_v_rms=0"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        c = NetworkedPlant(f"udpout:127.0.0.1:{port}", CFG, DT, connect_timeout_s=60.0, feedback_timeout_s=0.2)
        step_c = flown_by(c, compile_params(CFG, DT)[None]).closed_loop_chunk
        c.connect()
        k_lost = int(1.5 / DT)

        def step(*a):
            if a[-1] == k_lost:
                proc.kill()
                proc.wait(10)
            step_c(*a)

        out, _ = run(step, inputs(4.0))
        c.close()
        assert_in_envelope(out)
        assert_faded(out, k_lost)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)
    # a base asked to stop (SIGTERM) says so on one line and exits 128 + 15
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    while "listening" not in proc.stderr.readline():
        pass
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=20)[1]
    assert proc.returncode == 143 and "terminated" in err and "Traceback" not in err


def test_cli_platform_argument_errors(capsys):
    assert main(["platform", "--listen", "udpout:127.0.0.1:1"]) == 2
    assert main(["platform", "--listen", "udpin:127.0.0.1:99999"]) == 2
    assert main(["platform", "--listen", "udpin:127.0.0.1:14600", "--plant", "wobbly"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("flightsim: error:") for line in err)


def test_the_mpc_flies_the_networked_base_as_it_flies_the_in_process_plant(server):
    """A host algorithm on the host plant (cueing.host.HostPlantLoop): the MPC's commands on a clean link
    equal its commands with the in-process plant, to the wire's float32."""
    from cueing.host import HostGroup, host_loop
    from cueing.systems import algorithm

    cfg = load_config("mpc", ["plant.sensor.noise_v_rms=0"])
    u = inputs(3.0)
    plant = build_plant(cfg.plant, DT)
    ref, ref_fb = np.zeros((1, len(u), N_OUTPUTS)), np.zeros((1, len(u), N_OUT))
    HostGroup(host_loop(algorithm("mpc")), [cfg], DT, plant.params[None], plant.initial_state()).run(u, ref, ref_fb)
    c = NetworkedPlant(f"udpout:127.0.0.1:{server[0]}", cfg, DT)
    step = flown_by(c, compile_params(cfg, DT)[None]).closed_loop_chunk
    c.connect()
    try:
        net, net_fb = run(step, u)
    finally:
        c.close()
    assert c.report.frames_without_feedback == 0 and c.report.events == []
    assert np.abs(ref[0, :, TH]).max() > 0.05                      # the MPC moves the cab
    assert np.allclose(net[:, [TH, PH, PS]], ref[0][:, [TH, PH, PS]], atol=1e-4, rtol=0)
    assert np.allclose(net_fb[:, :4], ref_fb[0][:, :4], atol=1e-4, rtol=0)
    assert_in_envelope(net)
