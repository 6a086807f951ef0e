"""The networked base with a person in it: signed links, one owner, no jumps, a lossy link that costs no cue."""

from __future__ import annotations

import json
import math
import os
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from mavlink_listener import free_port  # noqa: E402

from cueing.presets import load_config  # noqa: E402
from flightsim.cli import main  # noqa: E402
from flightsim.errors import FlightsimError  # noqa: E402
from flightsim.mavlink.link import (FLOOR_LEAD_S, KEY_BYTES, MAVLINK_EPOCH_UNIX_S, SIGNING_TICKS_PER_S,  # noqa: E402
                                    FloorFile, floor_path, read_key, signing_clock)
from flightsim.mavlink.platform import (BASE_COMPONENT, REST_DEG, SYSTEM_ID, TYPE_MASK,  # noqa: E402
                                        NetworkedPlant, PlatformServer)
from flightsim.mavlink.proxy import LossyProxy  # noqa: E402
from maneuvers.io import read_history  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CAB = ("theta_meas_deg", "phi_meas_deg", "psi_meas_deg", "accel_meas_v", "theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg")
DT = 1.0 / 60.0


def env():
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(HERE)])}


@pytest.fixture(scope="module")
def key_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("key") / "base.key"
    assert main(["platform", "--new-key", str(path)]) == 0
    return path


def start_base(port, *extra, umask=-1):
    """``flightsim platform`` as its own process; returns once it listens."""
    proc = subprocess.Popen([sys.executable, "-m", "flightsim.cli", "platform", "--listen", f"udpin:127.0.0.1:{port}",
                             *extra], stderr=subprocess.PIPE, text=True, env=env(), umask=umask)
    lines = []
    read_until(proc, lines, "listening")
    return proc, lines


def read_until(proc, lines, text):
    while not any(text in ln for ln in lines):
        line = proc.stderr.readline()
        assert line, "".join(lines)
        lines.append(line)


def stop_base(proc, lines):
    proc.terminate()
    lines += proc.communicate(timeout=30)[1].splitlines(keepends=True)
    assert proc.returncode == 143, "".join(lines)
    return "".join(lines)


def fly(tmp_path, name, capsys, *extra, seed=4, duration=5):
    out = tmp_path / f"{name}.mcap"
    code = main(["fly", "fc1", "--seed", str(seed), "--duration", str(duration), "--no-plot", "--json", "--quiet",
                 "--out", str(out), *extra])
    assert code == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out), read_history(out)


# ---------------------------------------------------------------- keys and addresses

def test_key_files_are_private_and_never_overwritten(tmp_path, key_file, capsys):
    assert os.stat(key_file).st_mode & 0o777 == 0o600
    assert len(read_key(str(key_file))) == KEY_BYTES
    assert key_file.read_text().strip() not in capsys.readouterr().err      # the key is never said
    assert main(["platform", "--new-key", str(key_file)]) == 2               # not overwritten
    shared = tmp_path / "shared.key"
    shared.write_text(key_file.read_text())
    shared.chmod(0o644)
    assert main(["platform", "--listen", f"udpin:127.0.0.1:{free_port()}", "--key-file", str(shared)]) == 2
    assert main(["fly", "fc1", "--duration", "1", "--no-plot", "--out", str(tmp_path / "x.mcap"),
                 "--platform", f"udpout:127.0.0.1:{free_port()}", "--key-file", str(shared)]) == 2
    bad = tmp_path / "bad.key"
    bad.write_text("00" * 16 + "\n")
    bad.chmod(0o600)
    assert main(["platform", "--key-file", str(bad)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("flightsim: error:")]
    assert len(err) == 4 and "exists" in err[0]
    assert all("others may read it (mode 0644)" in e for e in err[1:3]) and "not a key" in err[3]
    assert not (tmp_path / "x.mcap").exists()


def test_a_base_off_loopback_needs_a_key_or_insecure_and_warns_on_every_start(capsys):
    port = free_port()
    assert main(["platform", "--listen", f"udpin:0.0.0.0:{port}"]) == 2
    assert "not loopback, and no --key-file" in capsys.readouterr().err
    for _ in range(2):
        proc = subprocess.Popen([sys.executable, "-m", "flightsim.cli", "platform", "--listen", f"udpin:0.0.0.0:{port}",
                                 "--insecure", "--quiet"], stderr=subprocess.PIPE, text=True, env=env())
        first = proc.stderr.readline()
        proc.terminate()
        proc.communicate(timeout=30)
        assert first.startswith("flightsim platform: warning: --insecure: listening on 0.0.0.0"), first


# ---------------------------------------------------------------- an attacker during a signed flight

def test_an_attacker_changes_nothing_of_a_signed_flight_and_every_refusal_is_counted(tmp_path, key_file, capsys):
    port = free_port()
    proc, lines = start_base(port, "--key-file", str(key_file))
    attacker = None
    try:
        wait = ("--platform-wait-s", "5")     # a sample never misses its frame: the runs compare bit for bit
        ref, ref_h = fly(tmp_path, "ref", capsys, "--platform", f"udpout:127.0.0.1:{port}", "--key-file",
                         str(key_file), *wait)
        read_until(proc, lines, "the base is free")   # the first flight's end faded out: the base has no owner
        mirror = free_port()
        attacker = subprocess.Popen([sys.executable, str(HERE / "platform_attacker.py"), str(port), str(mirror), "120"],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env())
        assert attacker.stderr.readline().strip() == "ready"
        time.sleep(0.5)                       # flooding before the flight's handshake too
        tap = LossyProxy(port, mirror=("127.0.0.1", mirror))     # a clean path the attacker listens on
        try:
            net, net_h = fly(tmp_path, "net", capsys, "--platform", f"udpout:127.0.0.1:{tap.port}", "--key-file",
                             str(key_file), *wait)
        finally:
            tap.close()
        sent = json.loads(attacker.communicate(timeout=60)[0])
    finally:
        if attacker is not None and attacker.poll() is None:
            attacker.kill()
        log = stop_base(proc, lines)
    assert net["platform"]["frames_without_feedback"] == 0 and net["platform"]["signed"]
    for c in CAB:
        assert np.array_equal(net_h[c], ref_h[c]), c
    assert np.abs(ref_h["theta_meas_deg"]).max() > 0.1 and np.abs(ref_h["phi_meas_deg"]).max() > 0.1
    assert sent["unsigned"] > 1000 and sent["bad_signature"] > 1000 and sent["replayed"] >= 300
    refused = log.strip().splitlines()[-2]      # the base's last lines: its refusals, then "terminated"
    assert refused == (f"flightsim platform: refused: {sent['unsigned']} unsigned, {sent['bad_signature']} bad "
                       f"signature, {sent['replayed']} replayed"), log
    assert net["platform"]["refused"] == dict.fromkeys(net["platform"]["refused"], 0)
    assert key_file.read_text().strip() not in log


# ---------------------------------------------------------------- one owner, no jumps

class ThreadBase:
    def __init__(self, key=None, **kw):
        self.port = free_port()
        self.srv = PlatformServer(f"udpin:127.0.0.1:{self.port}", load_config("final", []), key=key, **kw)
        self.done = False
        self.thread = threading.Thread(target=self.srv.serve, kwargs={"until": lambda: self.done}, daemon=True)
        self.thread.start()

    def wait_until(self, cond, timeout_s=15.0):
        end = time.monotonic() + timeout_s
        while not cond() and time.monotonic() < end:
            time.sleep(0.01)
        assert cond()

    def stop(self):
        self.done = True
        self.thread.join(5)
        self.srv.close()


def moving_client(port, key, frames=240, floor=None):
    """A client that has flown ``frames`` frames of a sine in pitch and roll on the base (not closed)."""
    from test_mavlink_platform import inputs, run

    from cueing.core import compile_params
    from flightsim.mavlink.platform import flown_by
    c = NetworkedPlant(f"udpout:127.0.0.1:{port}", load_config("final", []), DT, key=key, wait_s=2.0, floor=floor)
    step = flown_by(c, compile_params(c.cfg, DT)[None]).closed_loop_chunk
    c.connect()
    run(step, inputs(frames * DT))
    return c


def test_one_owner_refuses_a_second_client_and_commands_for_another_target(key_file):
    key = read_key(str(key_file))
    base = ThreadBase(key)
    try:
        owner = moving_client(base.port, key, 60)
        owner_addr = owner.link.sock.getsockname()
        base.wait_until(lambda: base.srv.next_k == 60)
        second = NetworkedPlant(f"udpout:127.0.0.1:{base.port}", load_config("final", []), DT, key=key,
                                connect_timeout_s=0.5)
        with pytest.raises(FlightsimError, match="no motion base answered"):
            second.connect()
        # the owner's own commands for another component: refused, the cab not moved
        owner.link.mav.set_attitude_target_send(61 * 16, SYSTEM_ID, 1, TYPE_MASK, [1.0, 0, 0, 0], 0, 0, 0, 0)
        owner.link.mav.param_set_send(SYSTEM_ID, 1, b"SESSION", 99.0, 9)
        base.wait_until(lambda: base.srv.refused["wrong_target"] == 2)
        # every message of the second client (heartbeats, PARAM_SETs, its end of session) refused
        assert second.report.messages_sent > 3
        assert base.srv.refused["not_owner"] == second.report.messages_sent
        assert second.report.frames == 0 and base.srv.next_k == 60 and base.srv.owner[2] == owner_addr
        owner.close()
        base.wait_until(lambda: base.srv.owner is None)     # the owner ended: faded, at rest, free
        third = NetworkedPlant(f"udpout:127.0.0.1:{base.port}", load_config("final", []), DT, key=key)
        third.connect()
        assert base.srv.owner[2] != owner_addr and base.srv.next_k == 0
        third.close()
        assert {k: n for k, n in base.srv.refused.items() if n} == {"not_owner": second.report.messages_sent,
                                                                     "wrong_target": 2}
    finally:
        base.stop()


def fade_checks(base, t0, t1):
    """The cab from trace row t0 to t1 (a fade to neutral and the reset after it): the commands' rate
    never above the faster of the fade's and the rate they had, their acceleration within
    fade_accel (1.5 times it on the frame that lands on neutral), every sample finite; returns the trace."""
    sf = base.srv.cfg.safety
    T = np.array(base.srv.trace)
    cmd = T[t0 - 2:t1, 5:8]
    rate = np.diff(cmd, axis=0) / DT
    acc = np.diff(rate, axis=0) / DT
    assert np.abs(rate[1:]).max() <= max(sf.fade_rate_dps, np.abs(rate[0]).max()) * (1 + 1e-9)
    assert np.abs(acc).max() <= 1.5 * sf.fade_accel_dps2 * (1 + 1e-9)
    assert np.isfinite(T).all()
    return T


def _resend(c, srv, name, value, done):
    end = time.monotonic() + 15
    while not done(srv) and time.monotonic() < end:
        c.link.mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, name, value, 9)
        time.sleep(0.2)


def _silence(c, srv):
    c.link.close()           # no end of session: the base hears nothing more
    c.link = None


EVENTS = {
    "new session": lambda c, srv: _resend(c, srv, b"SESSION", 4242.0, lambda s: s.session == 4242.0),
    "rate change": lambda c, srv: _resend(c, srv, b"FRAME_HZ", 50.0, lambda s: s.rate_hz == 50.0),
    "end of session": lambda c, srv: c.close(),
    "lost owner": _silence,
}


@pytest.mark.parametrize("event", EVENTS)
def test_a_session_change_or_a_lost_owner_fades_to_neutral_before_the_reset_without_a_jump(key_file, event):
    key = read_key(str(key_file))
    base = ThreadBase(key, trace=True, link_timeout_s=0.3)
    srv = base.srv
    try:
        c = moving_client(base.port, key, 150)
        t0 = len(srv.trace)
        assert abs(srv.ps).max() > 0.1                    # the cab is away from neutral
        EVENTS[event](c, srv)
        base.wait_until(lambda: not srv.fading and (srv.owner is None if event in ("end of session", "lost owner")
                                                     else srv.rate_hz == 50.0 or srv.session == 4242.0))
        assert srv.stats["fades"] == 1 and srv.at_rest()
        T = fade_checks(base, t0, len(srv.trace) - 1)
        before, reset = T[-2], T[-1]                    # the last faded sample, then the reset's
        assert np.all(np.abs(reset[:3] - before[:3]) <= REST_DEG) and np.all(reset[:3] == 0.0)
        assert len(T) - t0 > 10                          # it took frames: a fade, not a step
    finally:
        if c.link is not None:
            c.close()
        base.stop()


# ---------------------------------------------------------------- a lossy link

@pytest.fixture(scope="module")
def lossy_base(key_file):
    port = free_port()
    proc, lines = start_base(port, "--key-file", str(key_file))
    yield port
    proc.terminate()
    proc.communicate(timeout=30)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_five_per_cent_loss_each_way_latches_no_fault_and_keeps_the_cue(tmp_path, capsys, key_file, lossy_base, seed):
    ref, _ = fly(tmp_path, "ref", capsys, seed=seed, duration=20)            # the in-process plant
    proxy = LossyProxy(lossy_base, seed=seed, loss_up=0.05, loss_down=0.05)
    try:
        net, net_h = fly(tmp_path, "net", capsys, "--platform", f"udpout:127.0.0.1:{proxy.port}", "--key-file",
                         str(key_file), "--platform-wait-s", "0.02", seed=seed, duration=20)
    finally:
        proxy.close()
    p, c = net["platform"], net["cueing"][0]
    up, down = proxy.counts["dropped_up"] / proxy.counts["up"], proxy.counts["dropped_down"] / proxy.counts["down"]
    assert 0.03 < up < 0.07 and 0.03 < down < 0.07                             # the link lost what it should
    assert p["frames_without_feedback"] > 50 and p["frames_predicted"] == p["frames_without_feedback"]
    assert c["fault_frames"] == 0 and p["faults"] == [] and np.all(net_h["fault"] == 0)
    assert abs(c["corr_az"] - ref["cueing"][0]["corr_az"]) < 0.1


def test_a_key_mismatch_is_refused_on_both_sides_and_said_at_the_start(key_file):
    key = read_key(str(key_file))
    plain = ThreadBase(None)               # an unsigned base answers a signed client unsigned: refused
    try:
        c = NetworkedPlant(f"udpout:127.0.0.1:{plain.port}", load_config("final", []), DT, key=key,
                           connect_timeout_s=0.5)
        with pytest.raises(FlightsimError, match="same --key-file"):
            c.connect()
        assert c.report.refused["unsigned"] > 0
    finally:
        plain.stop()
    signed = ThreadBase(key)               # a client with another key: every message refused, none answered
    try:
        c = NetworkedPlant(f"udpout:127.0.0.1:{signed.port}", load_config("final", []), DT, key=os.urandom(KEY_BYTES),
                           connect_timeout_s=0.5)
        with pytest.raises(FlightsimError, match="no motion base answered"):
            c.connect()
        signed.wait_until(lambda: signed.srv.refused["bad_signature"] == c.report.messages_sent)
        assert signed.srv.owner is None and signed.srv.plant is None
    finally:
        signed.stop()


# ---------------------------------------------------------------- replay across a restart

def stamp_of(datagram: bytes) -> int:
    """A signed MAVLink 2 packet's signing timestamp (bytes -12..-6: after the link id, before the signature)."""
    return int.from_bytes(datagram[-12:-6], "little")


def drain(sock) -> list[bytes]:
    got = []
    while select.select([sock], [], [], 0.2)[0]:
        got.append(sock.recv(65536))
    return got


def private(path) -> bool:
    return os.stat(path).st_mode & 0o777 == 0o600


@pytest.mark.parametrize("end", ["stopped", "killed"])
def test_packets_captured_before_a_restart_are_refused_as_replayed_and_a_new_flight_still_opens_a_session(
        tmp_path, capsys, end):
    """A session's signed packets, captured on the path; the base stopped after it (SIGTERM) or killed
    in it (SIGKILL); restarted on the same key, it refuses every captured packet as replayed, answers
    none, and a new flight opens a session, its client signing above every timestamp it used before."""
    key_file = tmp_path / "base.key"
    assert main(["platform", "--new-key", str(key_file)]) == 0
    key = read_key(str(key_file))
    base_floor, client_floor = floor_path(str(key_file), "base"), floor_path(str(key_file), "client")
    port = free_port()
    proc, lines = start_base(port, "--key-file", str(key_file), umask=0)      # umask 0: the floor is still 0600
    cap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    cap.bind(("127.0.0.1", 0))
    tap = LossyProxy(port, mirror=cap.getsockname())
    try:
        c = moving_client(tap.port, key, 90, floor=FloorFile(client_floor))
        if end == "killed":
            proc.kill()                          # mid-session: the floor on disk is the reservation
            proc.communicate(timeout=30)
        c.close()                                # its end of session: captured too
        if end == "stopped":
            read_until(proc, lines, "the base is free")
            stop_base(proc, lines)
    finally:
        tap.close()
    captured = drain(cap)
    assert "no floor file" in "".join(lines) and private(base_floor) and private(client_floor)
    floor_s = int(open(base_floor).read()) / SIGNING_TICKS_PER_S + MAVLINK_EPOCH_UNIX_S
    assert len(captured) > 90 and max(map(stamp_of, captured)) < int(open(base_floor).read())
    if end == "killed":                          # at most the lead ahead; a client is refused until it passes
        assert floor_s - time.time() < FLOOR_LEAD_S
    proc, lines = start_base(port, "--key-file", str(key_file))
    try:
        replayer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        replayer.connect(("127.0.0.1", port))
        for d in captured:
            replayer.send(d)
            time.sleep(0.001)
        assert drain(replayer) == []             # no answer to any of them
        time.sleep(max(0.0, floor_s - time.time()))
        used = int(open(client_floor).read())
        cap2 = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        cap2.bind(("127.0.0.1", 0))
        tap = LossyProxy(port, mirror=cap2.getsockname())
        try:
            net, _ = fly(tmp_path, "new", capsys, "--platform", f"udpout:127.0.0.1:{tap.port}", "--key-file",
                         str(key_file), "--platform-wait-s", "5", duration=4)
        finally:
            tap.close()
        read_until(proc, lines, "the base is free")
    finally:
        log = stop_base(proc, lines)
    assert net["platform"]["frames_without_feedback"] == 0 and log.count("owner:") == 1
    assert min(map(stamp_of, drain(cap2))) > used                   # the client never signs at or below it
    assert log.strip().splitlines()[-2] == f"flightsim platform: refused: {len(captured)} replayed", log


def test_a_corrupt_or_shared_floor_file_is_a_one_line_error_and_one_ahead_is_said(tmp_path, key_file, capsys):
    floor = tmp_path / "k.key.base-floor"
    key = tmp_path / "k.key"
    key.write_text(key_file.read_text())
    key.chmod(0o600)
    listen = ("--listen", f"udpin:127.0.0.1:{free_port()}")
    floor.write_text("12x4\n")
    floor.chmod(0o600)
    assert main(["platform", *listen, "--key-file", str(key)]) == 2
    floor.write_text(f"{signing_clock()}\n")
    floor.chmod(0o644)
    assert main(["platform", *listen, "--key-file", str(key)]) == 2
    cfloor = tmp_path / "k.key.client-floor"
    cfloor.write_text("\n")
    cfloor.chmod(0o600)
    assert main(["fly", "fc1", "--duration", "1", "--no-plot", "--out", str(tmp_path / "x.mcap"),
                 "--platform", f"udpout:127.0.0.1:{free_port()}", "--key-file", str(key)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("flightsim: error:")]
    assert len(err) == 3 and "not a signing timestamp" in err[0] and str(floor) in err[0]
    assert "floor file" in err[1] and "others may read it (mode 0644)" in err[1]
    assert "not a signing timestamp" in err[2] and str(cfloor) in err[2]
    assert not (tmp_path / "x.mcap").exists()
    # a floor an hour ahead of the clock (a clock set back): kept, and said
    floor.chmod(0o600)
    floor.write_text(f"{signing_clock() + 3600 * SIGNING_TICKS_PER_S}\n")
    said = []
    srv = PlatformServer(f"udpin:127.0.0.1:{free_port()}", load_config("final", []), said.append,
                         key=read_key(str(key)), floor=FloorFile(str(floor)))
    srv.close()
    assert any("3600 s ahead of this clock" in s for s in said), said
    assert int(floor.read_text()) > signing_clock() + 3590 * SIGNING_TICKS_PER_S and private(floor)


def test_a_restarted_flight_refuses_what_was_signed_before_its_floor_and_signs_above_it(tmp_path, key_file):
    """The client's side of the rule, on a Link alone: a base packet signed at or below the flight's floor
    (one of an earlier flight, replayed to a new one) is refused as replayed, one above it is taken."""
    from pymavlink.dialects.v20 import common as mavlink

    from flightsim.mavlink.link import Link
    from flightsim.mavlink.platform import BASE_LINK_ID, CLIENT_COMPONENT, CLIENT_LINK_ID

    key = read_key(str(key_file))
    path = tmp_path / "k.client-floor"
    floor = signing_clock() + 2 * SIGNING_TICKS_PER_S           # the last flight took on a base 2 s ahead
    path.write_text(f"{floor}\n")
    path.chmod(0o600)
    base = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    base.bind(("127.0.0.1", 0))
    link = Link(f"udpout:127.0.0.1:{base.getsockname()[1]}", SYSTEM_ID, CLIENT_COMPONENT, key, CLIENT_LINK_ID,
                FloorFile(str(path)))
    try:
        signer = mavlink.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=BASE_COMPONENT)
        signer.signing.secret_key, signer.signing.link_id, signer.signing.sign_outgoing = key, BASE_LINK_ID, True
        for stamp in (floor - 500, floor, floor + 1):
            signer.signing.timestamp = stamp
            base.sendto(mavlink.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 3).pack(signer), link.sock.getsockname())
        taken = []
        end = time.monotonic() + 5
        while len(taken) < 1 and time.monotonic() < end:
            got, _ = link.recv()
            if got is None:
                link.wait(0.05)
            else:
                taken += got
        assert len(taken) == 1 and link.refused["replayed"] == 2
        link.mav.heartbeat_send(0, 0, 0, 0, 0)
        assert stamp_of(base.recv(65536)) > floor                    # above its floor: never a timestamp used before
    finally:
        link.close()
    assert int(path.read_text()) > floor + 1 and private(path)
