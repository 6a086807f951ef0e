"""A motion base across the network: a plant-model server and the frame loop's client.

Messages (MAVLink 2, common dialect):

- set-point, client -> base: ``SET_ATTITUDE_TARGET``: the commanded cab
  attitude as a quaternion (from theta_cmd, phi_cmd, psi_cmd), body rates and
  thrust masked off. It is the common dialect's attitude set-point, and unlike
  ``GIMBAL_DEVICE_SET_ATTITUDE`` it carries a time (``time_boot_ms`` = the
  frame's time), which lets the base step once per frame, drop duplicates and
  late (reordered) set-points, and stamp its answer with the sample it is.
- feedback, base -> client: ``ATTITUDE`` (the potentiometer angles, rad, and
  the cab rates) plus ``HIGHRES_IMU`` (the cockpit accelerometer as specific
  force along body z down, m/s^2, ``fields_updated`` = z accel and gyros). The
  gimbal's ``GIMBAL_DEVICE_ATTITUDE_STATUS`` has no accelerometer, which the
  acceleration-feedback loop needs. Both are stamped with the sample's time.
- session: ``PARAM_SET`` of ``FRAME_HZ`` (the base's frame rate: its plant is
  discretised at it) and ``SESSION`` (a nonce: a new one resets the base to
  rest at neutral, a repeated one is only acknowledged; 0 ends the session);
  ``PARAM_VALUE`` answers. Every change is made at rest at neutral: the base
  fades there first (:class:`PlatformServer`).
- ``HEARTBEAT`` both ways at ``HEARTBEAT_HZ``.

Security (:mod:`flightsim.mavlink.link`): with a key both sides sign every
message (MAVLink 2 signing) and refuse unsigned, wrongly signed and replayed
ones; the base belongs to one owner, the client that opened its session, and
refuses everyone else and every command not targeted at it. Each refusal is
counted by kind. With a ``FloorFile`` (beside the key) timestamps never go back
across restarts: a packet captured before either side restarted is refused.

Sample n of the base is its sensors at t_n = n / FRAME_HZ. The client sends
the set-point of frame k after reading sample k; the base holds it over
[t_k, t_k+1) (one ``plant_step``) and answers with sample k + 1, so the loop is
the in-process closed loop's (``cueing.batch.closed_loop_frame``) cut at the
plant. A set-point for a later frame than the next (set-points lost) first
steps the missed frames: up to ``ride_through_frames`` on the last set-points'
linear extrapolation, then on the last extrapolated command (held).

The accelerometer crosses the link in physical units: the base turns its
volts into m/s^2 by its sensor's nominal sensitivity and offset, the client
back into the volts the core reads by the same configuration's numbers.

Link health (client): a frame waits at most ``wait_s`` for its sample; up to
``ride_through_frames`` lost samples in a row are replaced by the client's
plant model's prediction (:class:`NetworkedPlant`). Beyond that, or while the
link is unhealthy (no heartbeat for ``heartbeat_timeout_s``, no feedback for
``feedback_timeout_s``), the core gets NaN feedback, which its safety envelope
holds at the last good value and, after ``safety.hold_timeout_s``, answers by
latching a fault and fading every axis to neutral: the core's own fade, not a
second one. The fault stays latched for the flight: re-engaging is the
operator's command (a new flight opens a new session). While unhealthy the
frames stop waiting (a dead peer costs no time); events and faults are reported.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from pymavlink.quaternion import QuaternionBase

from cueing.constants import D2R, G_FPS2
from cueing.host import HostPlantLoop
from cueing.plant.kernel import MOTION_BASE
from cueing.systems import MEASURED, MISSING, PREDICTED, HostPlant, Wiring, register
from cueing.tables import PLANT_OUTPUTS, SENSOR_WIRING
from cueing.plant import (N_OUT, OUT_ACCEL_MEAS_V, OUT_AZ_CAB_FPS2, OUT_PHI_MEAS_DEG, OUT_PSI_MEAS_DEG,
                          OUT_THETA_MEAS_DEG, S_PHI_DEG, S_PHI_DOT_DPS, S_PSI_DEG, S_PSI_DOT_DPS, S_THETA_DEG,
                          S_THETA_DOT_DPS, build_plant, plant_output, plant_step)
from flightsim.errors import FlightsimError
from flightsim.mavlink import G0_MPS2, M_PER_FT
from flightsim.mavlink.link import FLOOR_LEAD_S, FLOOR_LEAD_TICKS, REFUSAL_KINDS, START_SKEW_S, FloorFile, Link

FPS2_PER_MPS2 = 1.0 / M_PER_FT
SYSTEM_ID = 1
BASE_COMPONENT = 154        # MAV_COMP_ID_GIMBAL: the standard id nearest a motion base (an attitude device)
CLIENT_COMPONENT = 191      # MAV_COMP_ID_ONBOARD_COMPUTER: the simulator host
HEARTBEAT_HZ = 1.0
TYPE_MASK = 1 | 2 | 4 | 64  # SET_ATTITUDE_TARGET: ignore body roll, pitch, yaw rates and thrust
IMU_FIELDS = 4 | 8 | 16 | 32  # HIGHRES_IMU fields_updated: zacc, xgyro, ygyro, zgyro
MAX_AHEAD_S = 10.0          # a set-point further ahead than this is refused (a bogus time)
MAX_FRAME_HZ = 1000.0
BASE_LINK_ID, CLIENT_LINK_ID = 1, 2   # signing link ids: a stream is (link id, system, component)
SESSION_END = 0.0           # SESSION value that ends the owner's session (a nonce is never 0)
LINK_TIMEOUT_S = 2.0        # the owner silent this long: its link is lost; the base fades and is freed
RIDE_THROUGH_S = 0.1        # lost samples (client) and set-points (base) ridden through on prediction
REST_DEG = 0.01             # at rest at neutral: every cab angle within this ...
REST_DPS = 0.01             # ... and every cab rate within this
SETTLE_MAX_S = 5.0          # after the fade, wait at most this long for rest
POLL_MAX_DATAGRAMS = 256    # datagrams the base handles between its clock's duties
NETWORKED_BASE = register(HostPlant(
    "networked-base",
    ("theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg", "pitch_cmd_v", "roll_cmd_v", "yaw_cmd_v", "fault"),
    PLANT_OUTPUTS, MOTION_BASE.outputs_base))
"""A base across the network (``NetworkedPlant``): its outputs the motion base's (the cab's a_z from the
accelerometer: a remote base reports no truth)."""
NETWORKED_WIRING = Wiring(sensors=SENSOR_WIRING, commands=tuple((name, name) for name in NETWORKED_BASE.inputs))


def ride_through_frames(rate_hz: float) -> int:
    """Lost samples or set-points in a row ridden through on prediction: ``RIDE_THROUGH_S`` of frames."""
    return max(1, int(round(RIDE_THROUGH_S * rate_hz)))


def _euler_to_quat(roll, pitch, yaw):
    return [float(x) for x in QuaternionBase([roll, pitch, yaw]).q]


def _quat_to_euler(q):
    return QuaternionBase(list(q)).euler


def accel_to_zacc(volts: float, sensor) -> float:
    """Accelerometer volts (offset + S f_up / g) -> body-z specific force, m/s^2 (z down: -f_up)."""
    return -(volts - sensor.offset_v) / sensor.sensitivity_v_per_g * G0_MPS2


def zacc_to_accel(zacc_mps2: float, sensor) -> float:
    """The inverse of :func:`accel_to_zacc`."""
    return sensor.offset_v - zacc_mps2 / G0_MPS2 * sensor.sensitivity_v_per_g


def _connection(url: str, component: int):
    from pymavlink import mavutil

    try:
        return mavutil.mavlink_connection(url, source_system=SYSTEM_ID, source_component=component,
                                          dialect="common")
    except (OSError, ValueError) as exc:
        raise FlightsimError(f"{url}: cannot open the MAVLink link ({exc})") from None


def check_url(url: str, kinds: tuple[str, ...], what: str) -> None:
    """``kind:HOST:PORT`` with a kind of ``kinds`` and a port 1..65535."""
    kind, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if kind not in kinds or not host or not port.isdigit():
        raise FlightsimError(f"{what} {url!r}: write {' or '.join(k + ':HOST:PORT' for k in kinds)}, e.g. "
                             f"{kinds[0]}:127.0.0.1:14600")
    if not 0 < int(port) < 65536:
        raise FlightsimError(f"{what} {url!r}: port {port} is outside 1 to 65535 (a UDP port number)")


# ---------------------------------------------------------------- the base (server)

class PlatformServer:
    """A plant model behind a MAVLink link, emulating a motion base's controller.

    ``cfg`` a ``CueingConfig`` (its plant, its command scaling ``limits``, its
    sensor, its ``safety`` fade limits); the plant is (re)built at the frame
    rate a client sets. ``key`` (32 bytes) signs the link, ``floor`` (a
    ``FloorFile``) keeps its timestamps from going back across restarts: written at
    start, renewed while a session is live, exact at its end and on close. ``trace`` keeps
    the cab's every sample, a step's or a reset's, with its command
    (``theta, phi, psi meas deg, accel V, cab a_z ft/s^2, pitch, roll, yaw cmd
    deg``) in :attr:`trace`, for tests and benches.

    One owner: the first client (system, component, address) to send a
    ``PARAM_SET`` to a free base owns it; the base answers only it and refuses
    (counts by kind in :attr:`refused`) every other sender's message and every
    command not targeted at the base. A new session (``SESSION`` nonce), a frame
    rate change, the owner's end of session (``SESSION`` = 0) and the owner's
    silence for ``link_timeout_s`` first fade the commands to neutral within
    the configuration's fade and brake limits (:meth:`_fade_step`; the base
    stepping its plant on the wall clock) and wait until the cab is at rest at
    neutral (every angle within ``REST_DEG``, every rate within ``REST_DPS``);
    then the reset or rebuild is applied, and after an end or a silence the
    base is free for a new owner.
    """

    def __init__(self, url: str, cfg, log=None, key: bytes | None = None, link_timeout_s: float = LINK_TIMEOUT_S,
                 trace: bool = False, floor: FloorFile | None = None):
        self.url = url
        self.cfg = cfg
        self.log = log or (lambda text: None)
        self.link = Link(url, SYSTEM_ID, BASE_COMPONENT, key, BASE_LINK_ID, floor)
        try:
            self.link.save_floor()
        except FlightsimError:
            self.link.sock.close()
            raise
        if self.link.floor_file is not None:
            if floor.value is None:
                self.log(f"no floor file {floor.path} yet (a new key): made; packets signed before this start "
                         f"(less {START_SKEW_S:g} s) are refused")
            elif self.link.floor_ahead_s > FLOOR_LEAD_S:
                self.log(f"the floor file {floor.path} is {self.link.floor_ahead_s:.0f} s ahead of this clock: "
                         f"clients whose clocks are behind it are refused until they pass it (is the clock right?)")
        self.link.accept_from = lambda addr: self.owner is None or addr == self.owner[2]
        self.refused = self.link.refused
        self.link_timeout_s = link_timeout_s
        self.rate_hz = 0.0
        self.session = None
        self.owner = None            # (system, component, address) of the client the session belongs to
        self.plant = None
        self.ps = None
        self.y = np.zeros(N_OUT)
        self.next_k = 0              # the frame whose set-point steps the plant next
        self.cmd_deg = [0.0, 0.0, 0.0]   # pitch, roll, yaw as last commanded
        self.cmd_rate_dps = [0.0, 0.0, 0.0]
        self._last_set_k = -1
        self._set_deg = [0.0, 0.0, 0.0]
        self.pending = None          # what waits for rest at neutral: ("FRAME_HZ", Hz), ("SESSION", nonce), ("FREE", why)
        self.fading = False
        self.ride_frames = 0
        p_lo, p_hi, r_max, y_max = cfg.command_limits()
        self._envelope = ((p_lo, p_hi), (-r_max, r_max), (-y_max, y_max))   # pitch, roll, yaw (deg)
        self.stats = {"setpoints": 0, "duplicate_or_late": 0, "frames_held_over": 0, "frames_extrapolated": 0,
                      "ignored_while_fading": 0, "fades": 0, "sessions": 0}
        self.trace = [] if trace else None
        self.last_message_s = None   # monotonic time of the owner's last message
        self._next_hb = 0.0
        self._next_fade_s = 0.0
        self._neutral_since_s = None
        # load the step kernel now, on scratch state (the first call compiles or loads it: seconds
        # on a cold cache, with the GIL held), so that a client's handshake is answered on time
        scratch = build_plant(cfg.plant, 1.0 / 60.0)
        plant_step(scratch.params, scratch.initial_state(), 0.0, 0.0, 0.0, 0, np.zeros(N_OUT))

    # -- the plant
    def _build(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.plant = build_plant(self.cfg.plant, 1.0 / rate_hz)
        self.ride_frames = ride_through_frames(rate_hz)
        self._reset()

    def _reset(self) -> None:
        self.ps = self.plant.initial_state()
        plant_output(self.plant.params, self.ps, 0, self.y)
        self.next_k = 0
        self.cmd_deg = [0.0, 0.0, 0.0]
        self.cmd_rate_dps = [0.0, 0.0, 0.0]
        self._last_set_k = -1
        self._set_deg = [0.0, 0.0, 0.0]
        if self.trace is not None:
            self.trace.append((*self.y, 0.0, 0.0, 0.0))

    def at_rest(self) -> bool:
        """The cab at rest at neutral: every angle within ``REST_DEG``, every rate within ``REST_DPS``."""
        if self.plant is None:
            return True
        ps = self.ps
        return (max(abs(ps[S_THETA_DEG]), abs(ps[S_PHI_DEG]), abs(ps[S_PSI_DEG])) <= REST_DEG
                and max(abs(ps[S_THETA_DOT_DPS]), abs(ps[S_PHI_DOT_DPS]), abs(ps[S_PSI_DOT_DPS])) <= REST_DPS)

    def _send_sample(self) -> None:
        n = self.next_k
        mav, y, ps = self.link.mav, self.y, self.ps
        th, ph, ps_ = y[OUT_THETA_MEAS_DEG] * D2R, y[OUT_PHI_MEAS_DEG] * D2R, y[OUT_PSI_MEAS_DEG] * D2R
        q, p, r = ps[S_THETA_DOT_DPS] * D2R, ps[S_PHI_DOT_DPS] * D2R, ps[S_PSI_DOT_DPS] * D2R
        mav.attitude_send(int(round(n * 1000.0 / self.rate_hz)), ph, th, ps_, p, q, r)
        zacc = accel_to_zacc(float(y[OUT_ACCEL_MEAS_V]), self.cfg.plant.sensor)
        mav.highres_imu_send(int(round(n * 1e6 / self.rate_hz)), 0.0, 0.0, zacc, p, q, r, 0.0, 0.0, 0.0,
                             0.0, 0.0, 0.0, 0.0, IMU_FIELDS)

    def _step(self, cmd_deg) -> None:
        """One frame of the plant on the commanded angles (pitch, roll, yaw), scaled and clamped to volts
        as the core's step 17 does."""
        lim = self.cfg.limits
        vl = lim.volt_limit_v
        pv = max(min(cmd_deg[0] * lim.pitch_v_per_deg, vl), -vl)
        rv = max(min(cmd_deg[1] * lim.roll_v_per_deg, vl), -vl)
        yv = max(min(cmd_deg[2] * lim.yaw_v_per_deg, vl), -vl)
        plant_step(self.plant.params, self.ps, pv, rv, yv, self.next_k, self.y)
        self.next_k += 1
        self.cmd_deg = list(cmd_deg)
        if self.trace is not None:
            self.trace.append((*self.y, *cmd_deg))

    # -- fading to neutral before a reset, a rebuild or a release
    def _request(self, action) -> None:
        """``action`` once the cab is at rest at neutral: now if it is, else after a fade."""
        self.pending = action
        if not self.fading and self.at_rest():
            self._apply()
            return
        if not self.fading:
            self.fading = True
            self._neutral_since_s = None
            self._next_fade_s = time.monotonic()
            self.stats["fades"] += 1
            what = {"FRAME_HZ": "the frame-rate change", "SESSION": "the new session", "FREE": "freeing the base"}
            self.log(f"fading to neutral before {what[action[0]]}"
                     + (f" ({action[1]})" if action[0] == "FREE" else ""))

    def _fade_step(self) -> None:
        """One frame of the fade: each commanded angle c's rate v moves toward the rate that still stops
        it on neutral, ``v* = -sign(c) min(fade_rate, sqrt(2 fade_accel |c|))``, by at most ``a dt``
        (an angle moving away turns back). ``a`` is ``fade_accel``, or while the angle moves toward a
        limit of the core's command envelope (``command_limits``) the deceleration that stops it
        there, ``v^2 / (2 room)``, up to ``limits.brake_accel_dps2`` (the core's own braking); the
        command stays inside the envelope. It lands on neutral once ``|c| <= a dt^2 / 2`` and
        ``|v| <= a dt`` (that frame's acceleration at most 1.5 a)."""
        sf, brake = self.cfg.safety, self.cfg.limits.brake_accel_dps2
        dt = 1.0 / self.rate_hz
        cmd = self.cmd_deg[:]
        for i in range(3):
            c, v = cmd[i], self.cmd_rate_dps[i]
            lo, hi = self._envelope[i]
            a = sf.fade_accel_dps2
            room = hi - c if v > 0.0 else c - lo
            if v * c > 0.0:                   # moving away from neutral, toward a limit
                a = min(max(a, v * v / (2.0 * max(room, 1e-9))), max(brake, a))
            want = -math.copysign(min(sf.fade_rate_dps, math.sqrt(2.0 * sf.fade_accel_dps2 * abs(c))), c) if c else 0.0
            dv = a * dt
            v += max(min(want - v, dv), -dv)
            nc = min(max(c + v * dt, lo), hi)
            if nc in (lo, hi):
                v = 0.0
            if abs(nc) <= 0.5 * dv * dt and abs(v) <= dv:
                nc, v = 0.0, 0.0
            cmd[i], self.cmd_rate_dps[i] = nc, v
        self._step(cmd)

    def _fade(self, now: float) -> None:
        """The fade's frames due by ``now`` (paced at the frame rate), then the pending action at rest."""
        dt = 1.0 / self.rate_hz
        while self.fading and now >= self._next_fade_s:
            self._next_fade_s += dt
            self._fade_step()
            if any(self.cmd_deg) or any(self.cmd_rate_dps):
                continue
            if self._neutral_since_s is None:
                self._neutral_since_s = now
            if self.at_rest() or now - self._neutral_since_s > SETTLE_MAX_S:
                if not self.at_rest():
                    self.log(f"not at rest {SETTLE_MAX_S:g} s after the fade: going on")
                self.fading = False
                self._apply()

    def _apply(self) -> None:
        what, value = self.pending
        self.pending = None
        if what == "FRAME_HZ":
            self._build(value)
            self.session = None
            self.log(f"frame rate {self.rate_hz:g} Hz")
            self.link.mav.param_value_send(b"FRAME_HZ", self.rate_hz, 9, 2, 0)
        elif what == "SESSION":
            self._reset()
            self.session = value
            self.stats["sessions"] += 1
            self.log(f"session {int(value)}: at rest at neutral")
            self.link.mav.param_value_send(b"SESSION", self.session, 9, 2, 1)
            self._send_sample()
        else:
            if self.plant is not None:
                self._reset()
            self.log(f"at rest at neutral; the base is free ({value})")
            self.owner = self.session = None
            self.link.peer = None
            self.link.end_floor()

    # -- messages
    def handle(self, m, addr) -> None:
        """One accepted message from ``addr``: the owner's, or a free base's first ``PARAM_SET``."""
        kind = m.get_type()
        src = (m.get_srcSystem(), m.get_srcComponent(), addr)
        if self.owner is not None and src != self.owner:
            self.refused["not_owner"] += 1
            return
        if kind not in ("PARAM_SET", "SET_ATTITUDE_TARGET"):
            if self.owner is not None:
                self.last_message_s = time.monotonic()
            return
        if (m.target_system, m.target_component) != (SYSTEM_ID, BASE_COMPONENT):
            self.refused["wrong_target"] += 1
            return
        if self.owner is None:
            if kind != "PARAM_SET":
                self.refused["not_owner"] += 1     # a set-point to a base no one owns
                return
            self.owner = src
            self.link.peer = addr
            self.log(f"owner: system {src[0]}, component {src[1]} at {addr[0]}:{addr[1]}")
        self.last_message_s = time.monotonic()
        if kind == "PARAM_SET":
            self._param(m.param_id, m.param_value)   # pymavlink hands char arrays over as str, NULs cut
        else:
            self._setpoint(m)

    def _param(self, name: str, value: float) -> None:
        mav = self.link.mav
        if name == "FRAME_HZ":
            if not (math.isfinite(value) and 0.0 < value <= MAX_FRAME_HZ):
                self.refused["bad_value"] += 1
            elif value != self.rate_hz:
                self._request(("FRAME_HZ", float(value)))
            elif not self.fading:
                mav.param_value_send(b"FRAME_HZ", self.rate_hz, 9, 2, 0)
        elif name == "SESSION" and self.plant is not None:
            if value == SESSION_END:
                self._request(("FREE", "the owner ended its session"))
            elif value != self.session:
                self._request(("SESSION", value))
            elif not self.fading:
                mav.param_value_send(b"SESSION", self.session, 9, 2, 1)
                if self.next_k == 0:
                    self._send_sample()
        else:
            self.refused["bad_value"] += 1

    def _setpoint(self, m) -> None:
        if self.plant is None or self.session is None:
            self.refused["bad_value"] += 1     # no session open
            return
        if self.fading:
            self.stats["ignored_while_fading"] += 1
            return
        self.stats["setpoints"] += 1
        k = int(round(m.time_boot_ms * self.rate_hz / 1000.0))
        if k < self.next_k:
            self.stats["duplicate_or_late"] += 1
            return
        if k - self.next_k > MAX_AHEAD_S * self.rate_hz:
            self.refused["bad_value"] += 1
            return
        roll, pitch, yaw = _quat_to_euler(m.q)
        cmd = [math.degrees(pitch), math.degrees(roll), math.degrees(yaw)]
        # set-points lost: ride through ride_frames on the commands' linear extrapolation, then hold
        rate = self.cmd_rate_dps
        dt = 1.0 / self.rate_hz
        held = self.cmd_deg
        for j in range(1, k - self.next_k + 1):
            if j <= self.ride_frames:
                held = [c + r * dt for c, r in zip(held, rate)]
                self.stats["frames_extrapolated"] += 1
            else:
                self.stats["frames_held_over"] += 1
            self._step(held)
        if self._last_set_k >= 0:
            span_s = (k - self._last_set_k) * dt
            self.cmd_rate_dps = [(c - p) / span_s for c, p in zip(cmd, self._set_deg)]
        self._last_set_k, self._set_deg = k, cmd
        self._step(cmd)
        self._send_sample()

    def poll(self) -> None:
        """Handle every datagram waiting; fade and watch the owner's link."""
        link = self.link
        for _ in range(POLL_MAX_DATAGRAMS):     # a flood cannot starve the fade and the heartbeats
            got, addr = link.recv()
            if got is None:
                break
            for m in got:
                self.handle(m, addr)
        if self.owner is not None:
            link.keep_floor()
        now = time.monotonic()
        if (self.owner is not None and self.pending is None and self.last_message_s is not None
                and now - self.last_message_s > self.link_timeout_s):
            self._request(("FREE", f"no message from the owner for {self.link_timeout_s:g} s: its link is lost"))
        if self.fading:
            self._fade(now)

    def serve(self, until=None) -> None:
        """Answer messages, fade, send heartbeats until ``until()`` is true (never, by default)."""
        link = self.link
        while until is None or not until():
            now = time.monotonic()
            if now >= self._next_hb:
                link.mav.heartbeat_send(mavlink.MAV_TYPE_GIMBAL, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                        mavlink.MAV_STATE_ACTIVE)
                self._next_hb = now + 1.0 / HEARTBEAT_HZ
                self._say_floor_error()
            self.poll()
            due = min(self._next_hb, self._next_fade_s if self.fading else math.inf, now + 0.05)
            link.wait(due - time.monotonic())

    def refused_text(self) -> str:
        return refused_text(self.refused)

    def _say_floor_error(self) -> None:
        ff = self.link.floor_file
        if ff is not None and ff.error:
            self.log(ff.error)
            ff.error = None

    def close(self) -> None:
        self.link.close()
        self._say_floor_error()


def refused_text(refused: dict) -> str:
    """``'3 unsigned, 1 replayed'`` (the kinds with a count), or ``'none'``."""
    return ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in refused.items() if n) or "none"


# ---------------------------------------------------------------- the frame loop's side (client)

@dataclass
class LinkReport:
    """What the link did during a run."""

    signed: bool = False
    frames: int = 0
    frames_without_feedback: int = 0      # frames whose sample had not come
    frames_predicted: int = 0             # of those, ridden through on the plant model's prediction
    frames_unhealthy: int = 0             # frames while heartbeat or feedback had timed out
    samples_duplicate: int = 0
    samples_late: int = 0                 # arrived after their frame had gone
    messages_sent: int = 0
    refused: dict = field(default_factory=lambda: dict.fromkeys(REFUSAL_KINDS, 0))   # by kind, this side's
    events: list[tuple[float, str]] = field(default_factory=list)   # (t_s, what)
    faults: list[dict] = field(default_factory=list)   # {"t_s", "why", "frames"}: the core's latched fault

    def as_dict(self, dt_s: float) -> dict:
        return {"signed": self.signed, "frames": self.frames, "frames_without_feedback": self.frames_without_feedback,
                "frames_predicted": self.frames_predicted, "frames_unhealthy": self.frames_unhealthy,
                "samples_duplicate": self.samples_duplicate, "samples_late": self.samples_late,
                "messages_sent": self.messages_sent, "refused": dict(self.refused),
                "events": [{"t_s": t, "event": e} for t, e in self.events],
                "faults": [{**f, "duration_s": f["frames"] * dt_s} for f in self.faults]}


class NetworkedPlant:
    """The networked base (``NETWORKED_BASE``, a host plant) for one configuration, driven by
    ``cueing.host.HostPlantLoop`` (:func:`flown_by`): :meth:`sample` gives the loop the sample the
    base sent for frame k, :meth:`hold` sends the set-point. The fidelity sums take the measured
    accelerometer as the cab's a_z (a remote base reports no truth), on received samples only
    (``metrics`` ``n`` counts those frames).

    Ride-through: a copy of the configuration's plant model steps on the
    algorithm's commands alongside the base. A frame whose sample is lost, up to
    ``ride_through_frames(rate)`` (``RIDE_THROUGH_S``) in a row while the
    link is healthy, hands the algorithm the model's sample plus the last received
    sample's offset from the model's (``y = y_model,k + (y_j - y_model,j)``).
    Beyond that, or while the link is unhealthy, the algorithm gets NaN: its
    envelope holds, then latches a fault and fades. Call :meth:`connect`
    first, :meth:`close` after (it ends the session: the base fades and is free).
    """

    def __init__(self, url: str, cfg, dt_s: float, wait_s: float = 0.1, feedback_timeout_s: float = 0.5,
                 heartbeat_timeout_s: float = 3.0, connect_timeout_s: float = 10.0, key: bytes | None = None,
                 floor: FloorFile | None = None):
        for name, v in (("wait_s", wait_s), ("feedback_timeout_s", feedback_timeout_s),
                        ("heartbeat_timeout_s", heartbeat_timeout_s), ("connect_timeout_s", connect_timeout_s)):
            if not (math.isfinite(v) and v >= 0.0):
                raise FlightsimError(f"platform link: {name} must be zero or positive, got {v!r}")
        self.url, self.cfg, self.dt_s = url, cfg, dt_s
        self.rate_hz = 1.0 / dt_s
        self.wait_s, self.fb_timeout, self.hb_timeout = wait_s, feedback_timeout_s, heartbeat_timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.key, self.floor = key, floor
        self.sensor = cfg.plant.sensor
        self.report = LinkReport(signed=key is not None)
        self.link = None
        self.ride_frames = ride_through_frames(self.rate_hz)
        self._att: dict[int, tuple] = {}
        self._imu: dict[int, float] = {}
        self._have = -1              # newest complete sample
        self._want = 0
        self._missing = 0            # frames in a row without their sample
        self._last_fb = self._last_hb = 0.0
        self._last_fb_t = 0.0        # flight time of the newest sample
        self._healthy = True
        self._fault = None           # the report's entry of the fault in force
        self._sample = np.full(N_OUT, math.nan)
        model = build_plant(cfg.plant, dt_s)
        self._mpp, self._mps = model.params, model.initial_state()
        self._my = np.zeros(N_OUT)   # the model's sample of the coming frame
        self._offset = np.zeros(N_OUT)
        plant_output(self._mpp, self._mps, 0, self._my)
        self._next_hb = 0.0

    # -- link
    def connect(self) -> None:
        """Load the ride-through model's kernel, then shake hands with the base: its frame rate, a
        new session, sample 0."""
        plant_step(self._mpp, self._mps.copy(), 0.0, 0.0, 0.0, 0, np.zeros(N_OUT))
        self.link = link = Link(self.url, SYSTEM_ID, CLIENT_COMPONENT, self.key, CLIENT_LINK_ID, self.floor)
        try:
            link.save_floor(FLOOR_LEAD_TICKS)    # reserved before the first message goes out
        except FlightsimError:
            link.sock.close()
            self.link = None
            raise
        self.report.refused = link.refused
        mav = link.mav
        self._nonce = nonce = float(random.randrange(1, 1 << 24))
        got_rate = got_session = False
        deadline = time.monotonic() + self.connect_timeout_s
        resend = 0.0
        while not (got_rate and got_session and self._have >= 0):
            now = time.monotonic()
            if now > deadline:
                self.close()
                why = ("is 'flightsim platform --listen' running there, with the same --key-file? a base "
                       "refuses unsigned and wrongly signed messages, and every client but its owner")
                raise FlightsimError(f"--platform {self.url}: no motion base answered within "
                                     f"{self.connect_timeout_s:g} s ({why})")
            if now >= resend:
                mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                   mavlink.MAV_STATE_ACTIVE)
                mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"FRAME_HZ", self.rate_hz, 9)
                if got_rate:
                    mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"SESSION", nonce, 9)
                resend = now + 0.2
            got, _ = link.recv()
            if got is None:
                link.wait(0.02)
                continue
            for m in got:
                if not self._from_base(m):
                    continue
                if m.get_type() == "PARAM_VALUE":
                    name = m.param_id
                    if name == "FRAME_HZ":
                        if abs(m.param_value - np.float32(self.rate_hz)) > 1e-6 * self.rate_hz:
                            continue
                        if not got_rate:
                            resend = 0.0
                        got_rate = True
                    elif name == "SESSION" and m.param_value == nonce:
                        got_session = True
                elif got_session:
                    self._take(m, time.monotonic())
        link.keep_floor()                    # the base's timestamps, taken on, may be ahead of this clock
        self._last_fb = self._last_hb = time.monotonic()

    def _from_base(self, m) -> bool:
        if (m.get_srcSystem(), m.get_srcComponent()) == (SYSTEM_ID, BASE_COMPONENT):
            return True
        self.link.refused["not_owner"] += 1       # another system on the base's address
        return False

    def _take(self, m, now: float) -> None:
        kind = m.get_type()
        if kind == "HEARTBEAT":
            self._last_hb = now
            return
        if kind == "ATTITUDE":
            n = int(round(m.time_boot_ms * self.rate_hz / 1000.0))
            self._att[n] = (m.pitch, m.roll, m.yaw)
        elif kind == "HIGHRES_IMU":
            n = int(round(m.time_usec * self.rate_hz / 1e6))
            self._imu[n] = m.zacc
        else:
            return
        if n <= self._have:          # a duplicate, or older than a sample already taken
            self.report.samples_duplicate += kind == "ATTITUDE"
            self._att.pop(n, None)
            self._imu.pop(n, None)
            return
        if n in self._att and n in self._imu:
            self.report.samples_late += n < self._want
            th, ph, ps = self._att.pop(n)
            zacc = self._imu.pop(n)
            s = self._sample
            s[OUT_THETA_MEAS_DEG] = math.degrees(th)
            s[OUT_PHI_MEAS_DEG] = math.degrees(ph)
            s[OUT_PSI_MEAS_DEG] = math.degrees(ps)
            s[OUT_ACCEL_MEAS_V] = zacc_to_accel(zacc, self.sensor)
            s[OUT_AZ_CAB_FPS2] = zacc * FPS2_PER_MPS2
            self._have = n
            self._last_fb = now
            self._last_fb_t = n * self.dt_s
            for d in (self._att, self._imu):
                for old in [j for j in d if j <= n]:
                    del d[old]

    def _poll(self, until_sample: int, wait_s: float) -> None:
        deadline = time.monotonic() + wait_s
        link = self.link
        while True:
            got, _ = link.recv()
            now = time.monotonic()
            if got is not None:
                for m in got:
                    if self._from_base(m):
                        self._take(m, now)
                continue
            if self._have >= until_sample or now >= deadline:
                return
            link.wait(deadline - now)

    def _health(self, t_s: float) -> bool:
        """Healthy: a heartbeat within ``heartbeat_timeout_s`` of wall time, and a sample within
        ``feedback_timeout_s`` of wall time or of flight time (frames that wait for lost samples
        outrun the wall clock: a feedback timeout is one of both)."""
        now = time.monotonic()
        hb_ok = now - self._last_hb <= self.hb_timeout
        fb_ok = now - self._last_fb <= self.fb_timeout or t_s - self._last_fb_t <= self.fb_timeout
        healthy = hb_ok and fb_ok
        if healthy != self._healthy:
            what = ("link back" if healthy else "no heartbeat from the base" if not hb_ok
                    else f"no feedback from the base for {self.fb_timeout:g} s")
            self.report.events.append((t_s, what))
            self._healthy = healthy
        return healthy

    # -- the frame (cueing.host.HostPlantLoop: sample, the algorithm, hold)
    def sample(self, k: int, y: np.ndarray) -> int:
        """Sample k into ``y``: the base's, else the ride-through's prediction, else NaN (see the class doc)."""
        t_s = k * self.dt_s
        self._want = k
        self._poll(k, self.wait_s if self._healthy else 0.0)
        healthy = self._health(t_s)
        rep = self.report
        rep.frames += 1
        if not healthy:
            rep.frames_unhealthy += 1
        if self._have == k and healthy:
            self._missing = 0
            y[:] = self._sample
            np.subtract(y, self._my, out=self._offset)
            return MEASURED
        rep.frames_without_feedback += 1
        self._missing += 1
        if healthy and self._have >= 0 and self._missing <= self.ride_frames:
            np.add(self._my, self._offset, out=y)
            rep.frames_predicted += 1
            return PREDICTED
        y[:] = math.nan
        return MISSING

    def hold(self, cmd: np.ndarray, k: int) -> None:
        """The set-point of frame k to the base (``NETWORKED_BASE.inputs``: the angles it flies, the
        volts its ride-through model steps on, the algorithm's fault latch for the report)."""
        theta, phi, psi, pitch_v, roll_v, yaw_v, fault = cmd
        self._watch_fault(fault, k * self.dt_s)
        q = _euler_to_quat(math.radians(phi), math.radians(theta), math.radians(psi))
        link = self.link
        link.mav.set_attitude_target_send(int(round(k * 1000.0 / self.rate_hz)), SYSTEM_ID, BASE_COMPONENT,
                                          TYPE_MASK, q, 0.0, 0.0, 0.0, 0.0)
        # the model steps on the command the base steps on: its sample of frame k + 1
        plant_step(self._mpp, self._mps, pitch_v, roll_v, yaw_v, k, self._my)
        now = time.monotonic()
        if now >= self._next_hb:
            link.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mavlink.MAV_STATE_ACTIVE)
            self._next_hb = now + 1.0 / HEARTBEAT_HZ
            link.keep_floor()
            self._floor_event(k * self.dt_s)

    def _watch_fault(self, fault: float, t_s: float) -> None:
        """A latched fault gets its own entry: when, why (the link's state), for how many frames."""
        if fault:
            if self._fault is None:
                if not self._healthy:
                    why = self.report.events[-1][1]
                else:
                    why = (f"{self._missing} samples lost in a row ({self.ride_frames} ridden through on the "
                           f"model's prediction, then held)" if self._missing else "an input outside the envelope")
                self._fault = {"t_s": t_s, "why": why, "frames": 0}
                self.report.faults.append(self._fault)
            self._fault["frames"] += 1
        else:
            self._fault = None

    def _floor_event(self, t_s: float) -> None:
        ff = self.link.floor_file
        if ff is not None and ff.error:
            self.report.events.append((t_s, ff.error))
            ff.error = None

    def close(self) -> None:
        """End the session (the base fades and is free for a new owner) and close the link (its floor
        written exact)."""
        if self.link is not None:
            self.link.mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"SESSION", SESSION_END, 9)
            self.report.messages_sent = self.link.mav.total_packets_sent
            self.link.close()
            self._floor_event(self.report.frames * self.dt_s)
            self.link = None


def flown_by(base: NetworkedPlant, P: np.ndarray) -> HostPlantLoop:
    """The loop of ``base``'s configuration (its parameter rows ``P`` for the thesis core) on the base,
    its kernels loaded: its ``closed_loop_chunk`` is a flight's ``plant_step``."""
    loop = HostPlantLoop(NETWORKED_BASE, base, base.cfg, base.dt_s, NETWORKED_WIRING)
    loop.warm_up(P)
    return loop
