"""A motion base across the network: a plant-model server and the frame loop's client.

Messages (MAVLink common dialect):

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
  rest at neutral, a repeated one is only acknowledged); ``PARAM_VALUE`` answers.
- ``HEARTBEAT`` both ways at ``HEARTBEAT_HZ``.

Sample n of the base is its sensors at t_n = n / FRAME_HZ. The client sends
the set-point of frame k after reading sample k; the base holds it over
[t_k, t_k+1) (one ``plant_step``) and answers with sample k + 1, so the loop is
the in-process closed loop's (``cueing.batch.closed_loop_frame``) cut at the
plant. A set-point for a later frame than the next (set-points lost) first
steps the missed frames on the last command (the base holds its set-point).

The accelerometer crosses the link in physical units: the base turns its
volts into m/s^2 by its sensor's nominal sensitivity and offset, the client
back into the volts the core reads by the same configuration's numbers.

Link health (client): a frame waits at most ``wait_s`` for its sample; a frame
without its sample, or any frame while the link is unhealthy (no heartbeat
for ``heartbeat_timeout_s``, no feedback for ``feedback_timeout_s``), hands the
core NaN feedback, which its safety envelope holds at the last good value and,
after ``safety.hold_timeout_s``, answers by latching a fault and fading every
axis to neutral: the core's own fade, not a second one. While unhealthy the
frames stop waiting (a dead peer costs no time); events are reported.
"""

from __future__ import annotations

import math
import random
import select
import time
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from pymavlink.quaternion import QuaternionBase

from cueing.batch import reset_batch, step_batch
from cueing.constants import D2R, G_FPS2
from cueing.layout import (M_FRAMES_FAULT, M_FRAMES_PITCH_CLAMPED, M_MAX_ABS_THETA_CMD_DEG, M_N, M_SUM_THETA_CMD_SQ,
                           M_SUM_X, M_SUM_XX, M_SUM_XY, M_SUM_Y, M_SUM_YY, N_INPUTS, N_OUTPUTS, N_STATE, O_FAULT,
                           O_PHI_CMD_DEG, O_PSI_CMD_DEG, O_THETA_CMD_DEG, P_PITCH_MAX_DEG, P_PITCH_MIN_DEG,
                           U_ACCEL_MEAS_V, U_AZ_FPS2, U_PHI_MEAS_DEG, U_PSI_MEAS_DEG, U_THETA_MEAS_DEG)
from cueing.plant import (OUT_ACCEL_MEAS_V, OUT_AZ_CAB_FPS2, OUT_PHI_MEAS_DEG, OUT_PSI_MEAS_DEG, OUT_THETA_MEAS_DEG,
                          S_PHI_DOT_DPS, S_PSI_DOT_DPS, S_THETA_DOT_DPS, build_plant, plant_output, plant_step)
from flightsim.errors import FlightsimError
from flightsim.mavlink import G0_MPS2, M_PER_FT

FPS2_PER_MPS2 = 1.0 / M_PER_FT
SYSTEM_ID = 1
BASE_COMPONENT = 154        # MAV_COMP_ID_GIMBAL: the standard id nearest a motion base (an attitude device)
CLIENT_COMPONENT = 191      # MAV_COMP_ID_ONBOARD_COMPUTER: the simulator host
HEARTBEAT_HZ = 1.0
TYPE_MASK = 1 | 2 | 4 | 64  # SET_ATTITUDE_TARGET: ignore body roll, pitch, yaw rates and thrust
IMU_FIELDS = 4 | 8 | 16 | 32  # HIGHRES_IMU fields_updated: zacc, xgyro, ygyro, zgyro
MAX_AHEAD_S = 10.0          # a set-point further ahead than this is refused (a bogus time)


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


def _wait_readable(conn, timeout_s: float) -> None:
    if timeout_s > 0.0:
        select.select([conn.port], [], [], timeout_s)


# ---------------------------------------------------------------- the base (server)

class PlatformServer:
    """A plant model behind a MAVLink link, emulating a motion base's controller.

    ``cfg`` a ``CueingConfig`` (its plant, its command scaling ``limits``, its
    sensor); the plant is (re)built at the frame rate a client sets.
    """

    def __init__(self, url: str, cfg, log=None):
        self.url = url
        self.cfg = cfg
        self.log = log or (lambda text: None)
        self.conn = _connection(url, BASE_COMPONENT)
        self.rate_hz = 0.0
        self.session = None
        self.plant = None
        self.ps = None
        self.y = np.zeros(5)
        self.next_k = 0              # the frame whose set-point steps the plant next
        self.cmd_v = (0.0, 0.0, 0.0)
        self.stats = {"setpoints": 0, "duplicate_or_late": 0, "frames_held_over": 0, "refused": 0}
        self.last_message_s = None   # monotonic time of the last message handled
        self._next_hb = 0.0
        # load the step kernel now, on scratch state (the first call compiles or loads it: seconds
        # on a cold cache, with the GIL held), so that a client's handshake is answered on time
        scratch = build_plant(cfg.plant, 1.0 / 60.0)
        plant_step(scratch.params, scratch.initial_state(), 0.0, 0.0, 0.0, 0, np.zeros(5))

    def _build(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.plant = build_plant(self.cfg.plant, 1.0 / rate_hz)
        self._volts(_euler_to_quat(0.0, 0.0, 0.0))
        self._reset()

    def _reset(self) -> None:
        self.ps = self.plant.initial_state()
        plant_output(self.plant.params, self.ps, 0, self.y)
        self.next_k = 0
        self.cmd_v = (0.0, 0.0, 0.0)

    def _send_sample(self) -> None:
        n = self.next_k
        mav, y, ps = self.conn.mav, self.y, self.ps
        th, ph, ps_ = y[OUT_THETA_MEAS_DEG] * D2R, y[OUT_PHI_MEAS_DEG] * D2R, y[OUT_PSI_MEAS_DEG] * D2R
        q, p, r = ps[S_THETA_DOT_DPS] * D2R, ps[S_PHI_DOT_DPS] * D2R, ps[S_PSI_DOT_DPS] * D2R
        mav.attitude_send(int(round(n * 1000.0 / self.rate_hz)), ph, th, ps_, p, q, r)
        zacc = accel_to_zacc(float(y[OUT_ACCEL_MEAS_V]), self.cfg.plant.sensor)
        mav.highres_imu_send(int(round(n * 1e6 / self.rate_hz)), 0.0, 0.0, zacc, p, q, r, 0.0, 0.0, 0.0,
                             0.0, 0.0, 0.0, 0.0, IMU_FIELDS)

    def _step(self, volts) -> None:
        pv, rv, yv = volts
        plant_step(self.plant.params, self.ps, pv, rv, yv, self.next_k, self.y)
        self.next_k += 1

    def _volts(self, q) -> tuple[float, float, float]:
        """Commanded angles -> servo volts, as the core's step 17 scales and clamps them."""
        roll, pitch, yaw = _quat_to_euler(q)
        lim = self.cfg.limits
        vl = lim.volt_limit_v
        clamp = lambda x: max(min(x, vl), -vl)  # noqa: E731
        return (clamp(math.degrees(pitch) * lim.pitch_v_per_deg), clamp(math.degrees(roll) * lim.roll_v_per_deg),
                clamp(math.degrees(yaw) * lim.yaw_v_per_deg))

    def handle(self, m) -> None:
        kind = m.get_type()
        mav = self.conn.mav
        if kind == "PARAM_SET":
            name = m.param_id   # pymavlink hands char arrays over as str, trailing NULs cut
            if name == "FRAME_HZ":
                if not (math.isfinite(m.param_value) and 0.0 < m.param_value <= 1000.0):
                    self.stats["refused"] += 1
                    return
                if m.param_value != self.rate_hz:
                    self._build(float(m.param_value))
                    self.session = None
                    self.log(f"frame rate {self.rate_hz:g} Hz")
                mav.param_value_send(b"FRAME_HZ", self.rate_hz, 9, 2, 0)
            elif name == "SESSION" and self.plant is not None:
                if m.param_value != self.session:
                    self.session = m.param_value
                    self._reset()
                    self.log(f"session {int(self.session)}: at rest at neutral")
                mav.param_value_send(b"SESSION", self.session, 9, 2, 1)
                if self.next_k == 0:
                    self._send_sample()
        elif kind == "SET_ATTITUDE_TARGET" and self.plant is not None and self.session is not None:
            self.stats["setpoints"] += 1
            x = m.time_boot_ms * self.rate_hz / 1000.0
            k = int(round(x))
            if k < self.next_k:
                self.stats["duplicate_or_late"] += 1
                return
            if k - self.next_k > MAX_AHEAD_S * self.rate_hz:
                self.stats["refused"] += 1
                return
            while self.next_k < k:      # set-points lost: the base held the last one
                self._step(self.cmd_v)
                self.stats["frames_held_over"] += 1
            self.cmd_v = self._volts(m.q)
            self._step(self.cmd_v)
            self._send_sample()

    def serve(self, until=None) -> None:
        """Answer messages and send heartbeats until ``until()`` is true (never, by default)."""
        conn = self.conn
        while until is None or not until():
            now = time.monotonic()
            if now >= self._next_hb:
                conn.mav.heartbeat_send(mavlink.MAV_TYPE_GIMBAL, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                        mavlink.MAV_STATE_ACTIVE)
                self._next_hb = now + 1.0 / HEARTBEAT_HZ
            m = conn.recv_msg()
            if m is None:
                _wait_readable(conn, min(0.05, max(self._next_hb - time.monotonic(), 0.0)))
                continue
            self.handle(m)
            self.last_message_s = time.monotonic()

    def close(self) -> None:
        self.conn.close()


# ---------------------------------------------------------------- the frame loop's side (client)

@dataclass
class LinkReport:
    """What the link did during a run."""

    frames: int = 0
    frames_without_feedback: int = 0      # frames whose sample had not come (NaN to the core)
    frames_unhealthy: int = 0             # frames while heartbeat or feedback had timed out
    samples_duplicate: int = 0
    samples_late: int = 0                 # arrived after their frame had gone
    events: list[tuple[float, str]] = field(default_factory=list)   # (t_s, what)

    def as_dict(self) -> dict:
        return {"frames": self.frames, "frames_without_feedback": self.frames_without_feedback,
                "frames_unhealthy": self.frames_unhealthy, "samples_duplicate": self.samples_duplicate,
                "samples_late": self.samples_late, "events": [{"t_s": t, "event": e} for t, e in self.events]}


class NetworkedPlant:
    """The networked base in place of the in-process plant, for one configuration.

    :meth:`closed_loop_chunk` has ``cueing.batch.run_closed_loop_chunk``'s
    signature for a chunk of one frame: the core runs here (``reset_batch`` /
    ``step_batch``) on the sample the base sent for frame k, the set-point goes
    out, and ``Y`` becomes what the loop records as the plant's output. The
    fidelity sums take the measured accelerometer as the cab's a_z (a remote
    base reports no truth). Call :meth:`connect` first, :meth:`close` after.
    """

    def __init__(self, url: str, cfg, dt_s: float, wait_s: float = 0.1, feedback_timeout_s: float = 0.5,
                 heartbeat_timeout_s: float = 3.0, connect_timeout_s: float = 5.0):
        for name, v in (("wait_s", wait_s), ("feedback_timeout_s", feedback_timeout_s),
                        ("heartbeat_timeout_s", heartbeat_timeout_s), ("connect_timeout_s", connect_timeout_s)):
            if not (math.isfinite(v) and v >= 0.0):
                raise FlightsimError(f"platform link: {name} must be zero or positive, got {v!r}")
        self.url, self.cfg, self.dt_s = url, cfg, dt_s
        self.rate_hz = 1.0 / dt_s
        self.wait_s, self.fb_timeout, self.hb_timeout = wait_s, feedback_timeout_s, heartbeat_timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.sensor = cfg.plant.sensor
        self.report = LinkReport()
        self.conn = None
        self._att: dict[int, tuple] = {}
        self._imu: dict[int, float] = {}
        self._have = -1              # newest complete sample
        self._want = 0
        self._last_fb = self._last_hb = 0.0
        self._healthy = True
        self._u = np.zeros((1, N_INPUTS))
        self._out = np.zeros((1, N_OUTPUTS))
        self._sample = np.full(5, math.nan)
        self._last_y = np.zeros(5)
        self._next_hb = 0.0

    # -- link
    def connect(self, P=None) -> None:
        """Load the core's live kernels (on scratch state of parameter rows ``P``), then shake hands
        with the base: its frame rate, a new session, sample 0."""
        if P is not None:
            scratch = np.zeros((1, N_STATE))
            reset_batch(P[:1], scratch, self._u)
            step_batch(P[:1], scratch, self._u, self._out)
        self.conn = _connection(self.url, CLIENT_COMPONENT)
        nonce = float(random.randrange(1, 1 << 24))
        got_rate = got_session = False
        deadline = time.monotonic() + self.connect_timeout_s
        resend = 0.0
        while not (got_rate and got_session and self._have >= 0):
            now = time.monotonic()
            if now > deadline:
                self.conn.close()
                raise FlightsimError(f"--platform {self.url}: no motion base answered within "
                                     f"{self.connect_timeout_s:g} s (is 'flightsim platform --listen' running there?)")
            if now >= resend:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                             mavlink.MAV_STATE_ACTIVE)
                self.conn.mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"FRAME_HZ", self.rate_hz, 9)
                if got_rate:
                    self.conn.mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"SESSION", nonce, 9)
                resend = now + 0.2
            m = self.conn.recv_msg()
            if m is None:
                _wait_readable(self.conn, 0.02)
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
        self._last_fb = self._last_hb = time.monotonic()

    def _take(self, m, now: float) -> None:
        kind = m.get_type()
        if kind == "HEARTBEAT":
            if m.get_srcComponent() == BASE_COMPONENT:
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
            for d in (self._att, self._imu):
                for old in [j for j in d if j <= n]:
                    del d[old]

    def _poll(self, until_sample: int, wait_s: float) -> None:
        deadline = time.monotonic() + wait_s
        conn = self.conn
        while True:
            m = conn.recv_msg()
            now = time.monotonic()
            if m is not None:
                self._take(m, now)
                continue
            if self._have >= until_sample or now >= deadline:
                return
            _wait_readable(conn, deadline - now)

    def _health(self, t_s: float) -> bool:
        now = time.monotonic()
        hb_ok = now - self._last_hb <= self.hb_timeout
        fb_ok = now - self._last_fb <= self.fb_timeout
        healthy = hb_ok and fb_ok
        if healthy != self._healthy:
            what = "link back" if healthy else ("no heartbeat from the base" if not hb_ok else "no feedback from the base")
            self.report.events.append((t_s, what))
            self._healthy = healthy
        return healthy

    # -- the frame
    def closed_loop_chunk(self, P, PP, S, PS, Y, inputs, out, fb, metrics, k0) -> None:
        """Frame ``k0`` (a chunk of one frame, one configuration): see the class doc."""
        if inputs.shape[0] != 1:
            raise ValueError(f"a networked base steps one frame a call, got {inputs.shape[0]}")
        t_s = k0 * self.dt_s
        self._want = k0
        if self._healthy:
            self._poll(k0, self.wait_s)
        else:
            self._poll(k0, 0.0)
        healthy = self._health(t_s)
        rep = self.report
        rep.frames += 1
        fresh = self._have == k0 and healthy
        y = self._sample if fresh else None
        if not healthy:
            rep.frames_unhealthy += 1
        if y is None:
            rep.frames_without_feedback += 1
        u = self._u[0]
        u[:inputs.shape[1]] = inputs[0]     # the aircraft inputs lead the layout
        if y is None:
            u[U_THETA_MEAS_DEG] = u[U_PHI_MEAS_DEG] = u[U_PSI_MEAS_DEG] = u[U_ACCEL_MEAS_V] = math.nan
        else:
            u[U_THETA_MEAS_DEG] = y[OUT_THETA_MEAS_DEG]
            u[U_PHI_MEAS_DEG] = y[OUT_PHI_MEAS_DEG]
            u[U_PSI_MEAS_DEG] = y[OUT_PSI_MEAS_DEG]
            u[U_ACCEL_MEAS_V] = y[OUT_ACCEL_MEAS_V]
            self._last_y[:] = y
        u = self._u
        # the recorded plant output: the sample the core read (the last received one when it had none)
        Y[0] = self._last_y
        if out.shape[1] == 1:
            fb[0, 0] = self._last_y
        if k0 == 0:
            metrics[0] = 0.0
            reset_batch(P, S, u)
        step_batch(P, S, u, self._out)
        o = self._out[0]
        if out.shape[1] == 1:
            out[0, 0] = o
        self._metrics(metrics[0], u[0], o, P)
        q = _euler_to_quat(math.radians(o[O_PHI_CMD_DEG]), math.radians(o[O_THETA_CMD_DEG]), math.radians(o[O_PSI_CMD_DEG]))
        conn = self.conn
        conn.mav.set_attitude_target_send(int(round(k0 * 1000.0 / self.rate_hz)), SYSTEM_ID, BASE_COMPONENT,
                                          TYPE_MASK, q, 0.0, 0.0, 0.0, 0.0)
        now = time.monotonic()
        if now >= self._next_hb:
            conn.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mavlink.MAV_STATE_ACTIVE)
            self._next_hb = now + 1.0 / HEARTBEAT_HZ

    def _metrics(self, m, u, o, P) -> None:
        """``closed_loop_frame``'s fidelity sums, the cab's a_z the last measured one."""
        xa = u[U_AZ_FPS2] + G_FPS2
        ya = self._last_y[OUT_AZ_CAB_FPS2] + G_FPS2
        th = o[O_THETA_CMD_DEG]
        m[M_N] += 1.0
        m[M_SUM_X] += xa
        m[M_SUM_Y] += ya
        m[M_SUM_XX] += xa * xa
        m[M_SUM_YY] += ya * ya
        m[M_SUM_XY] += xa * ya
        m[M_MAX_ABS_THETA_CMD_DEG] = max(m[M_MAX_ABS_THETA_CMD_DEG], abs(th))
        m[M_SUM_THETA_CMD_SQ] += th * th
        m[M_FRAMES_PITCH_CLAMPED] += 1.0 if th <= P[0, P_PITCH_MIN_DEG] or th >= P[0, P_PITCH_MAX_DEG] else 0.0
        m[M_FRAMES_FAULT] += o[O_FAULT]

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
            self.conn = None
