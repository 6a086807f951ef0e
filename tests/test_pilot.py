"""A person in the loop, without hardware: SDL's dummy drivers, synthetic joystick and key events
posted to pygame's queue, the flight-director window drawn off screen, and JSBSim's FlightGear
packets caught on loopback."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import threading

os.environ["SDL_VIDEODRIVER"] = "dummy"       # before pygame starts
os.environ["SDL_AUDIODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np
import pygame
import pytest

from cueing.errors import ConfigError
from cueing.presets import load_config
from flightsim.fly import _rows as fr
from flightsim.fly._rows import (AC_PHI_DEG, AC_THETA_DEG, FE_DX_FT, FE_DY_FT, FE_DZ_FT, N_ROW, PC_PHI_CMD_DEG,
                                 PC_THETA_CMD_DEG)
from flightsim.fly.loop import Flight
from flightsim.fly.record import fly_recorded
from flightsim.fly.scenario import load_scenario
from flightsim.pilot import devices as dv
from flightsim.pilot.director import COMMAND, SIZE_PX, TANKER, Director
from flightsim.replay import replay
from maneuvers.io import read_history

DT = 1.0 / 60.0
_POSTED = []


def _post(ev):
    """Post ``ev``, keeping it alive: pygame 2.6 frees a posted event's attributes with the Python object
    (a KEYUP read back with another object's attributes, or none)."""
    _POSTED.append(ev)
    pygame.event.post(ev)


@pytest.fixture(autouse=True)
def _pygame():
    pygame.init()
    pygame.event.clear()
    yield
    pygame.quit()


# ------------------------------------------------------------------ the mapping and its settings

def test_axis_mapping_centre_dead_band_travel_and_inversion():
    ax = dv.RollAxis(axis=0, center=0.1, lo=-0.9, hi=0.6, dead_band=0.1)
    assert dv.map_axis(0.1, ax) == 0.0
    assert dv.map_axis(0.6, ax) == 1.0 and dv.map_axis(-0.9, ax) == -1.0      # each side's own travel
    assert dv.map_axis(0.95, ax) == 1.0                                         # beyond it: clamped
    # inside the band nothing; at its edge the output starts from 0 (no jump), halfway out it is
    # (0.55 - 0.1)/(1 - 0.1) = 0.5
    edge = 0.1 + 0.1 * 0.5
    assert dv.map_axis(edge - 1e-9, ax) == 0.0 and dv.map_axis(edge + 1e-9, ax) == pytest.approx(0.0, abs=1e-7)
    assert dv.map_axis(0.1 + 0.55 * 0.5, ax) == pytest.approx(0.5)
    assert dv.map_axis(0.1 - 0.55 * 1.0, ax) == pytest.approx(-0.5)
    inv = dv.PitchAxis(axis=1, invert=True, dead_band=0.0)
    assert dv.map_axis(-0.25, inv) == 0.25          # SDL's forward (negative) is nose down (positive)


def test_stick_settings_round_trip_and_refuse_bad_values_in_one_line(tmp_path):
    cfg = dv.StickConfig(device=1, pitch=dv.PitchAxis(axis=4, dead_band=0.08, center=-0.02),
                         throttle=dv.ThrottleAxis(axis=-1))
    p = tmp_path / "stick.toml"
    p.write_text(dv.stick_config_toml(cfg))
    assert dv.load_stick_config(p) == cfg
    p.write_text("[pitch]\ndead_band = 0.7\n")
    with pytest.raises(ConfigError, match=r"pitch\.dead_band.*\[0, 0\.5\]") as e:
        dv.load_stick_config(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)
    p.write_text("[roll]\naxis = 1\n")              # the pitch stick's axis
    with pytest.raises(ConfigError, match="two controls on one axis"):
        dv.load_stick_config(p)
    p.write_text("[rol]\naxis = 2\n")
    with pytest.raises(ConfigError, match="did you mean 'roll'"):
        dv.load_stick_config(p)


# ------------------------------------------------------------------ devices on the event queue

def _hand():
    hand = np.zeros(fr.N_HAND)
    return hand, np.zeros((4, N_ROW))


def test_keys_move_the_stick_at_their_rate_and_it_centres_when_released():
    keys = dv.Keys(dv.StickConfig(), 0.6, DT)
    hand, rows = _hand()
    keys.start(hand, rows)
    rate, back = keys.cfg.keys.stick_rate_per_s, keys.cfg.keys.return_rate_per_s
    _post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_DOWN))   # pull
    _post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_PAGEUP))
    for k in range(12):
        keys(k, 0)
    assert hand[fr.HAND_PITCH] == pytest.approx(-12 * rate * DT) and hand[fr.HAND_ROLL] == 0.0
    assert hand[fr.HAND_THR] == pytest.approx(0.6 + 12 * keys.cfg.keys.throttle_rate_per_s * DT)
    _post(pygame.event.Event(pygame.KEYUP, key=pygame.K_DOWN))
    keys(12, 0)
    assert hand[fr.HAND_PITCH] == pytest.approx(-12 * rate * DT + back * DT)
    _post(pygame.event.Event(pygame.KEYUP, key=pygame.K_PAGEUP))
    keys(13, 0)
    thr = hand[fr.HAND_THR]
    assert thr == pytest.approx(0.6 + 13 * keys.cfg.keys.throttle_rate_per_s * DT)
    for k in range(14, 60):
        keys(k, 0)
    assert hand[fr.HAND_PITCH] == 0.0 and hand[fr.HAND_THR] == thr   # centred; the throttle stays
    _post(pygame.event.Event(pygame.QUIT))
    with pytest.raises(KeyboardInterrupt):                             # the window closed
        keys(60, 0)


class _Scripted:
    """A person's hand on a stick: at frame k, these synthetic events are posted, then the stick reads."""

    def __init__(self, stick, events):
        self.stick, self.events = stick, events

    def start(self, hand, rows):
        self.stick.start(hand, rows)

    def __call__(self, k, j):
        for ev in self.events.get(k, ()):
            _post(ev)
        self.stick(k, j)


def _topics(path, *topics):
    """The recording's messages of ``topics``, merged frame by frame: {field: array}."""
    import json

    from mcap.reader import make_reader

    cols: dict = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=list(topics)):
            for key, v in json.loads(message.data).items():
                cols.setdefault((channel.topic, key), []).append(v)
    out = {key: np.array(v) for (_, key), v in cols.items()}
    return out


def _axis(axis, value, joy=0):
    return pygame.event.Event(pygame.JOYAXISMOTION, instance_id=joy, joy=joy, axis=axis, value=value)


def test_a_stick_flies_the_flight_its_recording_carries_it_and_losing_it_fades_the_motion(tmp_path, capsys):
    sc = load_scenario("fc1", {"duration_s": 9.0})
    cfg = load_config(sc.cueing.config, sc.cueing.set)
    flight = Flight(sc, [cfg])
    scfg = dv.StickConfig()
    stick = dv.Stick(scfg, flight.rx_trim.throttle_norm, flight.dt_s, instance_id=0, name="test stick")
    k_move, k_other, k_loss = 200, 230, 300            # 3.33 s (after the 3 s settle), 3.83 s, 5 s
    events = {k_move: [_axis(1, -0.08), _axis(0, 0.1), _axis(3, -0.8), _axis(1, 0.9, joy=7)],  # joy 7: not ours
              k_other: [_axis(1, 0.1), _axis(0, 0.04), _axis(5, 1.0)],           # roll in its band; axis 5 unmapped
              k_loss: [pygame.event.Event(pygame.JOYDEVICEREMOVED, instance_id=0)],
              k_loss + 5: [_axis(1, -1.0)]}                                                       # after the loss
    rec, (path,) = fly_recorded(flight, [tmp_path / "h.mcap"], hands=_Scripted(stick, events))
    assert rec.stopped == "" and rec.n == 540
    hist = read_history(path)
    t = np.round(hist["t_s"] / flight.dt_s).astype(int)
    ctl = _topics(path, "/pilot/controls")
    assert np.array_equal(ctl["t_s"], hist["t_s"])
    pitch, roll, thr = ctl["pitch_stick"], ctl["roll_stick"], ctl["throttle"]
    trim = flight.rx_trim.throttle_norm
    before = t < k_move
    assert (pitch[before] == 0.0).all() and (roll[before] == 0.0).all() and (thr[before] == trim).all()
    # the mapping by hand: pitch inverted, dead band 0.05: (0.08 - 0.05)/0.95 forward; roll (0.1 - 0.05)/0.95;
    # throttle inverted, no band: (0.8 + 1)/2
    first = (t >= k_move) & (t < k_other)
    assert np.allclose(pitch[first], (0.08 - 0.05) / 0.95, rtol=1e-12, atol=0)
    assert np.allclose(roll[first], (0.1 - 0.05) / 0.95, rtol=1e-12, atol=0) and np.all(thr[first] == 0.9)
    held = t >= k_other
    assert np.allclose(pitch[held], -(0.1 - 0.05) / 0.95, rtol=1e-12, atol=0)    # held from the loss on too
    assert np.all(roll[held] == 0.0) and np.all(thr[held] == 0.9)
    # the loss: one line, then the core holds its input past its timeout, latches the fault and fades
    err = capsys.readouterr().err
    assert err.count("was lost") == 1 and "t = 5.00 s" in err
    fault = hist["fault"]
    hold_frames = cfg.safety.hold_timeout_s / flight.dt_s
    assert not fault[t < k_loss].any()
    latch = int(t[np.flatnonzero(fault)[0]])
    assert k_loss + hold_frames <= latch <= k_loss + hold_frames + 2
    assert fault[t >= latch].all() and hist["input_held"][t >= k_loss].all()
    assert hist["theta_cmd_deg"][-1] == 0.0 and hist["phi_cmd_deg"][-1] == 0.0      # parked on neutral
    # the recording replays like any other: the cueing outputs again, bit for bit, the fade included
    (tab,), _ = replay(hist, [cfg])
    for c in ("theta_cmd_deg", "phi_cmd_deg", "fault", "input_held", "az_cab_fps2"):
        assert np.array_equal(tab[c], hist[c]), c


# ------------------------------------------------------------------ the flight-director window

def _row(dx=0.0, dy=0.0, dz=0.0, theta=0.0, phi=0.0, theta_cmd=0.0, phi_cmd=0.0):
    r = np.zeros(N_ROW)
    r[FE_DX_FT], r[FE_DY_FT], r[FE_DZ_FT] = dx, dy, dz
    r[AC_THETA_DEG], r[AC_PHI_DEG], r[PC_THETA_CMD_DEG], r[PC_PHI_CMD_DEG] = theta, phi, theta_cmd, phi_cmd
    return r


def _shot(director, row, path):
    surf = pygame.Surface(SIZE_PX)
    director.render(surf, row)
    pygame.image.save(surf, str(path))
    return pygame.image.load(str(path))


def test_the_director_draws_the_tanker_where_the_geometry_puts_it(tmp_path):
    # formation point 100 ft aft of and 20 ft below the tanker; the receiver 30 ft left of the point and
    # 10 ft below it: seen from the receiver the tanker is 30 ft right and 20 + 10 = 30 ft up
    scale = 2.0
    d = Director(aft_ft=100.0, right_ft=0.0, below_ft=20.0, dt_s=DT, scale_px_per_ft=scale)
    cx, cy = 0.75 * SIZE_PX[0], 0.42 * SIZE_PX[1]          # the formation view's centre: the receiver
    img = _shot(d, _row(dx=-40.0, dy=-30.0, dz=10.0), tmp_path / "a.png")
    want = (round(cx + scale * 30.0), round(cy - scale * 30.0))
    assert img.get_at(want)[:3] == TANKER
    mirror = (round(cx - scale * 30.0), round(cy - scale * 30.0))
    assert img.get_at(mirror)[:3] != TANKER
    # a second geometry: 25 ft right of the point and level with it: the tanker 25 ft left, 20 ft up
    img = _shot(d, _row(dy=25.0, dz=0.0), tmp_path / "b.png")
    assert img.get_at((round(cx - scale * 25.0), round(cy - scale * 20.0)))[:3] == TANKER
    assert img.get_at(want)[:3] != TANKER
    # the attitude half: the pitch command bar 2 deg above the nose sits 2 x 8 px above the centre
    img = _shot(d, _row(theta=1.0, theta_cmd=3.0), tmp_path / "c.png")
    assert img.get_at((SIZE_PX[0] // 4 + 60, round(cy - 16)))[:3] == COMMAND


def test_the_director_window_opens_and_draws_under_the_dummy_video_driver():
    d = Director(100.0, 0.0, 20.0, DT)
    d.open()
    d.show(_row(dy=-30.0, dz=10.0))
    assert pygame.display.get_surface().get_at((round(0.75 * SIZE_PX[0] + 60), round(0.42 * SIZE_PX[1] - 60)))[:3] \
        == TANKER
    assert d.every == 3                                  # 20 Hz of a 60 Hz flight
    d.close()


# ------------------------------------------------------------------ the out-the-window view

def test_jsbsim_sends_flightgear_the_flights_position_and_attitude_and_the_tanker_follows(tmp_path):
    from flightsim.aero import visual

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5.0)
    target = visual.parse_url(f"fgfs:udpout:127.0.0.1:{rx.getsockname()[1]}")
    sc = load_scenario("fc1", {"duration_s": 4.0})
    flight = Flight(sc, [load_config(sc.cueing.config, sc.cueing.set)],
                    visual=lambda fdm: visual.attach(fdm, target, tmp_path))
    raw = []

    def listen():                                     # drained as they come (the socket's buffer is small)
        while True:
            try:
                raw.append(rx.recv(2048))
            except OSError:
                return

    rx_tk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)         # the tanker's, on the port after
    rx_tk.bind(("127.0.0.1", target.port + 1))
    rx_tk.settimeout(1.0)
    raw_tk = []

    def listen_tk():
        while True:
            try:
                raw_tk.append(rx_tk.recv(2048))
            except OSError:
                return

    rx.settimeout(1.0)
    listeners = [threading.Thread(target=listen), threading.Thread(target=listen_tk)]
    for th in listeners:
        th.start()
    fm = sc.formation
    feed = visual.TankerFeed(target, flight.frame, fm.aft_ft, fm.right_ft, fm.below_ft)
    rec, (path,) = fly_recorded(flight, [tmp_path / "v.mcap"], hands=feed)
    for th in listeners:
        th.join()
    rx.close()
    rx_tk.close()
    feed.close()
    packets = [visual.decode(p) for p in raw]
    hist = _topics(path, "/aircraft/state")
    # the tanker: one packet a frame after the first, frame k's tanker where its recorded state (of its last
    # step, at most 1/15 s old at 347 ft/s; recorded at its own rate) has it, with that step's attitude
    tk = _topics(path, "/tanker/state")
    assert len(raw_tk) == rec.n - 1
    ft_per_deg = flight.frame.r_m_ft * math.pi / 180.0
    for k, data in enumerate(raw_tk):
        lat, lon, alt, psi, theta, phi = visual.TANKER_PACKET.unpack(data)
        i = int(np.searchsorted(tk["t_s"], k * flight.dt_s + 1e-9, side="right")) - 1
        assert abs(lat - tk["lat_deg"][i]) * ft_per_deg < 25.0, k
        assert abs(lon - tk["lon_deg"][i]) * ft_per_deg < 5.0 and abs(alt - tk["alt_ft"][i]) < 3.0, k
        assert (psi, theta, phi) == (tk["psi_deg"][i], tk["theta_deg"][i], tk["phi_deg"][i]), k
    lat, lon = np.radians(hist["lat_deg"]), np.radians(hist["lon_deg"])
    matched = 0
    for p in packets:
        k = int(np.argmin(np.abs(lat - p["latitude_rad"]) + np.abs(lon - p["longitude_rad"])))
        if k == 0 or abs(lat[k] - p["latitude_rad"]) > 1e-12:
            continue       # the IC's, before the trim (frame 0's position, not its attitude), or between frames
        matched += 1
        assert p["longitude_rad"] == pytest.approx(lon[k], abs=1e-12)
        assert p["altitude_m"] == pytest.approx(hist["alt_ft"][k] * 0.3048, abs=1e-6)
        for name, col in (("phi_rad", "phi_deg"), ("theta_rad", "theta_deg"), ("psi_rad", "psi_deg")):
            assert p[name] == pytest.approx(math.radians(hist[col][k]), abs=2e-6), name   # float32 in the packet
    assert matched >= rec.n - 3


def test_visual_urls_and_packets_are_checked():
    from flightsim.aero import visual
    from flightsim.errors import FlightsimError

    for bad in ("udpout:1.2.3.4:5", "fgfs:udpout:1.2.3.4", "fgfs:udpout:1.2.3.4:70000", "fgfs:udpout:my.host:5500"):
        with pytest.raises(FlightsimError, match="--visual"):
            visual.parse_url(bad)
    with pytest.raises(FlightsimError, match="408"):
        visual.decode(b"\0" * 100)
    packet = bytearray(visual.PACKET.size)
    packet[3] = 23
    with pytest.raises(FlightsimError, match="version 23"):
        visual.decode(bytes(packet))


# ------------------------------------------------------------------ the command line

def _cli(*args, **env):
    e = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy", "XDG_CONFIG_HOME": "/nonexistent",
         **env}
    return subprocess.run([sys.executable, "-m", "flightsim.cli", *args], capture_output=True, text=True, env=e,
                          timeout=300)


def test_the_command_line_refuses_a_missing_controller_and_bad_options_in_one_line(tmp_path):
    r = _cli("fly", "fc1", "--pilot", "stick", "--duration", "4", "--out", str(tmp_path / "s.mcap"))
    assert r.returncode == 2 and "no game controller 0 (pygame sees 0)" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "s.mcap").exists()
    r = _cli("fly", "fc1", "--pilot", "joystick")
    assert r.returncode == 2 and "unknown pilot 'joystick'" in r.stderr
    r = _cli("fly", "fc1", "--visual", "fgfs:udpout:127.0.0.1")
    assert r.returncode == 2 and "--visual" in r.stderr
    r = _cli("calibrate", "--out", str(tmp_path / "c.toml"))
    assert r.returncode == 2 and "no game controller" in r.stderr and not (tmp_path / "c.toml").exists()


def test_fly_with_the_keys_and_the_director_from_the_command_line(tmp_path):
    # nobody presses a key: the keys hold the trim, the window draws, the flight runs on the wall clock
    out = tmp_path / "k.mcap"
    r = _cli("fly", "fc1", "--pilot", "keys", "--duration", "3.5", "--out", str(out), "--no-plot", "--json",
             "--visual", "fgfs:udpout:127.0.0.1:9")
    assert r.returncode == 0, r.stderr
    import json

    s = json.loads(r.stdout)
    assert s["pilot"] == {"kind": "keys", "device": "keyboard", "lost_at_s": None}
    assert "realtime" in s and s["wall_s"] >= 3.4                  # --pilot implies --realtime
    assert "fgfs --fdm=null --native-fdm=socket,in,60,,9,udp --generic=socket,in,60,,10,udp,flightsim-tanker" \
        in r.stderr
    ctl = _topics(out, "/pilot/controls")
    assert np.all(ctl["pitch_stick"] == 0.0) and np.ptp(ctl["throttle"]) == 0.0


# ------------------------------------------------------------------ calibration

def test_calibration_finds_the_axes_their_travel_rest_dead_band_and_inversion():
    from flightsim.pilot.calibrate import DEAD_BAND_NOISE, calibrate_from

    rng = np.random.default_rng(3)
    rest = np.array([0.02, -0.03, 0.4, 0.0])            # axes: roll, pitch, throttle lever, a twist
    noise = 0.01

    def phase(n=100, **moves):
        a = rest + rng.uniform(-noise, noise, (n, 4))
        for i, values in moves.items():
            a[:, int(i[1:])] = values
        return a

    sweep = np.concatenate([np.linspace(-0.95, 0.9, 50), np.linspace(0.9, -0.95, 50)])
    samples = {"rest": phase(),
               "pitch": phase(a1=sweep), "pitch_fwd": phase(a1=-0.95),            # SDL: forward is negative
               "roll": phase(a0=sweep * 0.98, a3=sweep * 0.2), "roll_right": phase(a0=0.88),   # a twist moved too
               "throttle": phase(a2=np.linspace(1.0, -1.0, 100)), "throttle_full": phase(a2=-1.0)}
    cfg = calibrate_from(samples)
    assert (cfg.pitch.axis, cfg.roll.axis, cfg.throttle.axis) == (1, 0, 2)
    assert cfg.pitch.invert and not cfg.roll.invert and cfg.throttle.invert
    assert (cfg.pitch.lo, cfg.pitch.hi) == (-0.95, 0.9)
    noise_seen = np.max(np.abs(samples["rest"][:, 1] - samples["rest"][:, 1].mean()))
    assert cfg.pitch.dead_band == pytest.approx(DEAD_BAND_NOISE * noise_seen, abs=1e-4)
    assert cfg.pitch.center == pytest.approx(rest[1], abs=noise) and cfg.throttle.dead_band == 0.0
    # the stick at rest reads 0; pushed fully forward it reads +1 (nose down), the throttle at full 1
    assert dv.map_axis(rest[1], cfg.pitch) == 0.0 and dv.map_axis(-0.95, cfg.pitch) == 1.0
    assert (dv.map_axis(-1.0, cfg.throttle) + 1) / 2 == 1.0
    # no throttle axis: the keys
    samples["throttle"] = samples["throttle_full"] = phase()
    assert calibrate_from(samples).throttle.axis == -1
    samples["pitch"] = phase()
    from flightsim.errors import FlightsimError

    with pytest.raises(FlightsimError, match="no axis moved during the pitch step"):
        calibrate_from(samples)
