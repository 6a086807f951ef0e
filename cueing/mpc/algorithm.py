"""The MPC cueing algorithm (``algorithm = "mpc"``), a host algorithm (``cueing.systems.HostAlgorithm``).

Per frame k (frame time dt), for each of the pitch and roll axes, with z0 = [c, c_dot, servo
state] of the axis (``cueing.mpc.model``: the command generator c'' = v and the plant's servo),
solve the axis's QP (``cueing.mpc.qp``) for the blocked moves u, apply the first,

    c_{k+1} = c_k + c_dot_k dt + v0 dt^2/2,   c_dot_{k+1} = c_dot_k + v0 dt,

and send c_{k+1} as the angle command (volts = angle x plant.*_v_per_deg, clamped to
limits.volt_limit_v) held over [t_k, t_k+1); the servo state then steps with the plant's own
frame ZOH (the model's open-loop observer: the plant is deterministic inside its limits, which the
constraints keep it off). Yaw is held at neutral.

References (cab cues wanted), over the horizon's samples j = 1 .. steps (t_k + j h):
    pitch  r_az = az_gain HP(a_z - a_ref),  HP(s) = s/(s + w_w), w_w = mpc.az_washout_rad_s
           (forward Euler, as the thesis's washouts; w_w = 0: no high-pass), a_ref = 1/(tau_ref s + 1) a_z
           from the engage value (the thesis core's options.reference = "engage": the first good
           a_z, re-centred by forward Euler with options.reference_tau_s);
    roll   r_ay = ay_gain a_y,  r_p = p_gain p.
Perception (``mpc.perception``): the pitch a_z error and the roll p error are weighed after the
metrics' perception models (``cueing.perception``): the otolith H_oto on the cab's predicted a_z
deviation (the model's state augmented, ``cueing.mpc.model.perceive``) and on r_az; the canal H_scc
on p_cab and on r_p. A reference's filter state steps each frame with its value now held over the
frame; over the horizon it is H's ZOH discretisation at the MPC step on [r now, r_1 .. r_steps]
(``_PerceivedReference``), the same discrete filter as the cab's.
Causal prediction: the inputs held from this frame on, so r_ay and r_p are held and r_az is the
high-pass's free response r_az(t_k) exp(-w_w j h). With ``mpc.preview_s > 0`` and ``future``
given (a replay), the history's own future through the same high-pass, up to preview_s ahead
(then its last value held).

Safety, as the thesis core (``SafetyConfig``, the same bounds as ``cueing.params.compile_params``):
an input outside its range or further than its per-frame jump (times the frames held + 1) from
its last good value is replaced by that value (``input_held``); held longer than
safety.hold_timeout_s the fault latches and every axis fades to neutral at fade_rate_dps within
fade_accel_dps2 (the core's time-optimal profile) until reset. A solve that fails (status not
optimal, or a non-finite solution: ``failures``) or, with ``realtime`` True, lasts longer than
mpc.budget_ms (``overruns``) holds the last command (c kept, c_dot = 0); failed or overrun frames
in a row for longer than safety.hold_timeout_s latch the same fade.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cueing.blocks import stop_speed
from cueing.constants import D2R, G_FPS2
from cueing.errors import ConfigError
from cueing.layout import CORE_PARAMS, LANES, O, P, U
from cueing.mpc.model import perceive, pitch_model, predict, roll_model
from cueing.mpc.qp import AxisQp, make_solver
from cueing.params import compile_params
from cueing.perception import CANAL, OTOLITH, state_space
from cueing.plant.build import zoh
from cueing.systems import HostAlgorithm, register
from cueing.tables import AIRCRAFT_INPUTS, COMMANDS, INPUTS, OUTPUTS, Region

MPC_PARAMS = Region("P", (
    ("dt_s", 1, "frame time"),
    ("pitch_min_deg", 1, "command envelope (cfg.command_limits, within the volt limit)"),
    ("pitch_max_deg", 1, ""),
    ("roll_max_deg", 1, ""),
    ("yaw_max_deg", 1, ""),
    ("pitch_v_per_deg", 1, "command volts per degree (the plant's wiring)"),
    ("roll_v_per_deg", 1, ""),
    ("yaw_v_per_deg", 1, ""),
    ("volt_limit_v", 1, "command volt clamp"),
    ("step_s", 1, "MPC step, horizon_s / steps"),
    ("steps", 1, "prediction samples"),
    ("moves", 1, "free moves (move blocking)"),
    ("preview_s", 1, "reference preview (replay)"),
    ("az_gain", 1, "wanted cab / aircraft a_z deviation"),
    ("ay_gain", 1, "wanted cab / aircraft a_y"),
    ("p_gain", 1, "wanted cab / aircraft roll rate"),
    ("accel_max_dps2", 1, "cab angular acceleration bound"),
    ("hold_timeout_s", 1, "held input (or failed solves) this long, then the fade"),
    ("fade_rate_dps", 1, ""),
    ("fade_accel_dps2", 1, ""),
    ("tau_ref_s", 1, "engage reference re-centring time constant"),
), "MpcParamOffsets")

BASES = dict(params=P[0] // LANES, inputs=U[0] // LANES, outputs=O[0] // LANES)  # the thesis core's

_U = INPUTS.row
_O = OUTPUTS.row
_AZ_IN, _AY_IN, _P_IN, _ACCV_IN = (_U[n] for n in ("az_fps2", "ay_fps2", "p_dps", "accel_meas_v"))
_ANGLE_OUT = tuple(_O[n] for n in ("theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg"))
_VOLT_OUT = tuple(_O[n] for n in ("pitch_cmd_v", "roll_cmd_v", "yaw_cmd_v"))
(_AZHF, _AMOTZ, _ERR, _KP, _SC2, _AZOL, _ACCF, _TH_TILT, _PH_TILT, _HELD, _FAULT) = (_O[n] for n in (
    "azhf_fps2", "amotz_fps2", "err_fps2", "kp", "sc2", "azol_g", "accel_filt_g", "theta_tilt_deg", "phi_tilt_deg",
    "input_held", "fault"))
assert OUTPUTS.names == COMMANDS + ("azhf_fps2", "amotz_fps2", "err_fps2", "kp", "sc2", "azol_g", "accel_filt_g",
                                    "theta_tilt_deg", "phi_tilt_deg", "input_held", "fault"), "frame writes every slot"
_AZ, _AY, _P = (AIRCRAFT_INPUTS.index(n) for n in ("az_fps2", "ay_fps2", "p_dps"))
_BOUNDS = [CORE_PARAMS.row[n] for n in ("u_min", "u_max", "u_jump")]
_N_IN = INPUTS.size


class _Axis:
    """One axis: its QP, solver, plan state (c, c_dot) and servo state, frame ZOH."""

    def __init__(self, model, m, dt_s, lo_deg, hi_deg, rate_dps, terms):
        self.model = model
        self.pred = predict(model, m.horizon_s, m.steps, m.moves)
        bounds = [("cmd_deg", lo_deg, hi_deg), ("angle_deg", lo_deg, hi_deg),
                  ("cmd_rate_dps", -rate_dps, rate_dps), ("rate_dps", -rate_dps, rate_dps),
                  ("accel_dps2", -m.accel_max_dps2, m.accel_max_dps2)]
        self.qp = AxisQp(self.pred, terms, bounds, m.effort_weight, m.slack_weight, m.accel_max_dps2)
        self.solver = make_solver(m.solver, self.qp, m.max_iter)
        self.ad_f, bd = model.servo_discrete(dt_s)
        self.bd_f = bd[:, 0]
        self.z = np.zeros(model.n)  # [c, c_dot, servo state]
        self.x = np.zeros(self.qp.nz)  # the last solution [u, s]
        self.iterations = 0
        self._next = np.zeros(model.n - 2)
        self._push = np.zeros(model.n - 2)

    def solve(self, refs) -> float:
        """The first move v0 (deg/s^2), or NaN when the solve fails."""
        qp = self.qp
        qp.data(self.z, refs)
        x, ok, self.iterations = self.solver.solve(qp.f, qp.lower, qp.upper)
        self.x[:] = x
        v0 = x[0] if ok else math.nan
        return v0 if v0 - v0 == 0.0 else math.nan

    def advance(self, v0: float, dt: float, lo: float, hi: float) -> float:
        """Apply v0 over a frame (v0 NaN: hold c, stop its rate); returns the command c."""
        z = self.z
        if v0 != v0:
            z[1] = 0.0
        else:
            c = z[0] + z[1] * dt + 0.5 * v0 * dt * dt
            z[1] += v0 * dt
            if c > hi or c < lo:  # the soft constraints' last guard
                c = min(max(c, lo), hi)
                z[1] = 0.0
            z[0] = c
        return z[0]

    def servo_step(self, angle_deg: float) -> None:
        """The servo state over the frame with ``angle_deg`` held (the plant kernel's step)."""
        x = self.z[2:]
        np.dot(self.ad_f, x, out=self._next)
        np.multiply(self.bd_f, angle_deg, out=self._push)
        np.add(self._next, self._push, out=x)


class _PerceivedReference:
    """A reference r through the perception model ``tf`` = (num, den) in s, with its filter state x
    (realisation x' = A x + B r, y = C x + D r, ``cueing.perception.state_space``). Over the
    horizon, with (Ah, Bh) = ZOH(A, B) at the step h and r_0 the reference now:
    y_j = C x_j + D r_j, x_{j+1} = Ah x_j + Bh r_j, condensed to Y = Phi x + T [r_0, r_1 .. r_N];
    each frame x steps with ZOH(A, B) at dt and r_0 held."""

    def __init__(self, tf, h_s: float, steps: int, dt_s: float):
        a, b, c, d = state_space(tf)
        ah, bh = zoh(a, b, h_s)
        k = a.shape[0]
        powers = [np.eye(k)]
        for _ in range(steps):
            powers.append(ah @ powers[-1])
        self.phi = np.array([c[0] @ powers[j] for j in range(1, steps + 1)])
        self.t = np.zeros((steps, steps + 1))
        for j in range(1, steps + 1):
            for i in range(j):
                self.t[j - 1, i] = c[0] @ powers[j - 1 - i] @ bh[:, 0]
            self.t[j - 1, j] = d[0, 0]
        self.ad, bd = zoh(a, b, dt_s)
        self.bd = bd[:, 0]
        self.x = np.zeros(k)
        self.out = np.zeros(steps)  # the perceived reference over the horizon
        self._r, self._tmp = np.zeros(steps + 1), np.zeros(steps)
        self._next, self._push = np.zeros(k), np.zeros(k)

    def horizon(self, r_now: float, r: np.ndarray) -> None:
        """``out`` = the perceived reference at samples 1 .. N from ``r_now`` and ``r`` (samples 1 .. N)."""
        self._r[0] = r_now
        self._r[1:] = r
        np.dot(self.phi, self.x, out=self.out)
        np.dot(self.t, self._r, out=self._tmp)
        self.out += self._tmp

    def step(self, r_now: float) -> None:
        np.dot(self.ad, self.x, out=self._next)
        np.multiply(self.bd, r_now, out=self._push)
        np.add(self._next, self._push, out=self.x)


class MpcCueing:
    """One configuration's MPC instance (``HostAlgorithm`` protocol: ``params_row``, ``reset``, ``frame``)."""

    def __init__(self, cfg, dt_s: float):
        m, pl, lim, sf = cfg.mpc, cfg.plant, cfg.limits, cfg.safety
        self.cfg, self.dt = cfg, float(dt_s)
        pmin, pmax, rmax, ymax = cfg.command_limits()
        vl = lim.volt_limit_v
        pmin, pmax = max(pmin, -vl / abs(pl.pitch_v_per_deg)), min(pmax, vl / abs(pl.pitch_v_per_deg))
        rmax, ymax = min(rmax, vl / abs(pl.roll_v_per_deg)), min(ymax, vl / abs(pl.yaw_v_per_deg))
        self.limits = (pmin, pmax, rmax, ymax)
        self.v_per_deg = (pl.pitch_v_per_deg, pl.roll_v_per_deg, pl.yaw_v_per_deg)
        self.volt_limit_v = vl
        core = compile_params(cfg, self.dt)
        n = _N_IN
        self.u_min, self.u_max, self.u_jump = (core[r:r + n].copy() for r in _BOUNDS)
        self.params_row = np.zeros(MPC_PARAMS.size)
        for name, v in dict(
                dt_s=self.dt, pitch_min_deg=pmin, pitch_max_deg=pmax, roll_max_deg=rmax, yaw_max_deg=ymax,
                pitch_v_per_deg=pl.pitch_v_per_deg, roll_v_per_deg=pl.roll_v_per_deg, yaw_v_per_deg=pl.yaw_v_per_deg,
                volt_limit_v=vl, step_s=m.horizon_s / m.steps, steps=m.steps, moves=m.moves, preview_s=m.preview_s,
                az_gain=m.az_gain, ay_gain=m.ay_gain, p_gain=m.p_gain, accel_max_dps2=m.accel_max_dps2,
                hold_timeout_s=sf.hold_timeout_s, fade_rate_dps=sf.fade_rate_dps, fade_accel_dps2=sf.fade_accel_dps2,
                tau_ref_s=cfg.options.reference_tau_s).items():
            self.params_row[MPC_PARAMS.row[name]] = v
        g = m.limit_margin_deg
        if not (pmin + g < 0.0 < pmax - g and rmax - g > 0.0):
            raise ConfigError("mpc.limit_margin_deg", f"{g} deg leaves no travel around neutral")
        pitch, roll, az_term, p_term = pitch_model(pl), roll_model(pl), "cue_fps2", "p_dps"
        h = m.horizon_s / m.steps
        self.perception = m.perception
        if m.perception:
            az_term, p_term = "cue_perceived_fps2", "p_perceived_dps"
            pitch, roll = perceive(pitch, "cue_fps2", OTOLITH, az_term), perceive(roll, "p_dps", CANAL, p_term)
            self.az_perceived = _PerceivedReference(OTOLITH, h, m.steps, self.dt)
            self.p_perceived = _PerceivedReference(CANAL, h, m.steps, self.dt)
        self.pitch = _Axis(pitch, m, self.dt, pmin + g, pmax - g, pl.pitch_rate_max_dps - m.rate_margin_dps,
                           [(az_term, m.az_weight, True), ("angle_deg", m.neutral_weight, False),
                            ("cmd_rate_dps", m.rate_weight, False)])
        self.roll = _Axis(roll, m, self.dt, -rmax + g, rmax - g, pl.roll_rate_max_dps - m.rate_margin_dps,
                          [("cue_fps2", m.ay_weight, True), (p_term, m.p_weight, True),
                           ("angle_deg", m.neutral_weight, False), ("cmd_rate_dps", m.rate_weight, False)])
        # the references over the horizon and where a preview reads them in ``future``
        self.r_az, self.r_ay, self.r_p = (np.zeros(m.steps) for _ in range(3))
        if m.perception:
            self.pitch_refs, self.roll_refs = (self.az_perceived.out,), (self.r_ay, self.p_perceived.out)
        else:
            self.pitch_refs, self.roll_refs = (self.r_az,), (self.r_ay, self.r_p)
        ahead = np.arange(1, m.steps + 1) * h
        self.washout_decay = np.exp(-m.az_washout_rad_s * ahead)  # the high-pass's free response
        self.washout_step = m.az_washout_rad_s * self.dt  # Euler: lag += (x - lag) w_w dt
        # the measured cab a_z as the thesis core reports it (accel_filt_g: g, down positive, its
        # heave.accel_lp_rad_s low-pass, accel.g_per_v), from the accelerometer at engage as the bias
        self.g_per_v = cfg.accel.g_per_v
        self.acc_lp_step = 1.0 - math.exp(-cfg.heave.accel_lp_rad_s * self.dt)
        self.preview_at = np.maximum(np.rint(ahead / self.dt).astype(np.int64) - 1, 0)[ahead <= m.preview_s + 1e-9]
        if self.preview_at.size:
            from scipy.signal import lfilter  # a preview only (its import costs ~0.5 s)

            self._lfilter = lfilter
        self.hold_timeout_s, self.tau_ref_s = sf.hold_timeout_s, cfg.options.reference_tau_s
        self.az_gain, self.p_gain, self.cue_per_dps2 = m.az_gain, m.p_gain, -pl.arm_ft * D2R  # cab a_z deviation per deg/s^2
        self.fade_rate_dps, self.fade_accel_dps2 = sf.fade_rate_dps, sf.fade_accel_dps2
        self.realtime = False
        self.budget_s = m.budget_ms * 1e-3
        self.clock = time.perf_counter
        self.good = np.zeros(n)
        self.held_n = np.zeros(n)
        self._ok, self._within = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        self._tmp, self._allowed = np.zeros(n), np.zeros(n)
        self.overruns = self.failures = 0
        self.reset_state()

    def reset_state(self) -> None:
        self.pitch.z[:] = 0.0
        self.roll.z[:] = 0.0
        self.a_ref = -G_FPS2
        self.az_lag = 0.0  # the a_z high-pass's low-passed part
        self.az_hp = 0.0
        self.acc_filt_g = 0.0
        if self.perception:
            self.az_perceived.x[:] = 0.0
            self.p_perceived.x[:] = 0.0
        self.bad_s = self.fail_s = 0.0
        self.fault = False
        self.fade_deg = [0.0, 0.0, 0.0]
        self.fade_dps = [0.0, 0.0, 0.0]
        self.parked = [False, False, False]
        self.cmd = [0.0, 0.0, 0.0]
        self.cmd_dps = [0.0, 0.0, 0.0]
        self.held_n[:] = 0.0

    def reset(self, u: np.ndarray) -> None:
        """Engage: state at neutral, the last good inputs from ``u`` (an implausible one: level flight)."""
        self.reset_state()
        self.overruns = self.failures = 0
        self.good[:] = 0.0
        self.good[_U["az_fps2"]] = -G_FPS2
        self.good[_U["accel_meas_v"]] = 1.0 / self.cfg.accel.g_per_v
        ok = (u >= self.u_min) & (u <= self.u_max)
        self.good[ok] = u[ok]
        self.a_ref = self.good[_U["az_fps2"]]
        self.acc_bias_v = self.good[_ACCV_IN]

    # ---------------------------------------------------------------- the frame

    def _hold_inputs(self, u) -> bool:
        """The core's input envelope; True when an input was held this frame."""
        ok, within, t, allowed = self._ok, self._within, self._tmp, self._allowed
        np.subtract(u, self.good, out=t)
        np.abs(t, out=t)
        np.add(self.held_n, 1.0, out=allowed)
        np.multiply(allowed, self.u_jump, out=allowed)
        np.less_equal(t, allowed, out=ok)  # every comparison with NaN is false: non-finite is held too
        np.greater_equal(u, self.u_min, out=within)
        ok &= within
        np.less_equal(u, self.u_max, out=within)
        ok &= within
        np.copyto(self.good, u, where=ok)
        self.held_n += 1.0
        np.copyto(self.held_n, 0.0, where=ok)
        return not ok.all()

    def _references(self, future) -> None:
        m = self.cfg.mpc
        np.multiply(self.washout_decay, m.az_gain * self.az_hp, out=self.r_az)
        self.r_ay[:] = m.ay_gain * self.good[_AY_IN]
        self.r_p[:] = m.p_gain * self.good[_P_IN]
        at = self.preview_at
        if future is None or at.size == 0 or future.shape[0] == 0:
            return
        k = int(np.searchsorted(at, future.shape[0]))  # the samples the future reaches
        rows = future[at[:k]]
        if k == 0 or not np.isfinite(rows).all():
            return
        self.r_az[:k] = m.az_gain * self._preview_hp(future[:at[k - 1] + 1, _AZ] - self.a_ref)[at[:k]]
        self.r_ay[:k] = m.ay_gain * rows[:, _AY]
        self.r_p[:k] = m.p_gain * rows[:, _P]
        for r in (self.r_az, self.r_ay, self.r_p):
            r[k:] = r[k - 1]

    def _preview_hp(self, dev: np.ndarray) -> np.ndarray:
        """The a_z high-pass over the future deviations ``dev`` from its state now (the Euler lag
        y[n] = a x[n] + (1 - a) y[n-1] as a filter)."""
        a = self.washout_step
        lag, _ = self._lfilter([a], [1.0, a - 1.0], dev, zi=[(1.0 - a) * self.az_lag])
        return dev - lag

    def frame(self, u: np.ndarray, out: np.ndarray, future) -> None:
        dt = self.dt
        held = self._hold_inputs(u)
        self.bad_s = self.bad_s + dt if held else 0.0
        timeout = self.hold_timeout_s
        if not self.fault and self.bad_s > timeout:
            self._latch()
        if self.fault:
            self._fade(out, held)
            return
        if self.tau_ref_s != math.inf:
            self.a_ref += (self.good[_AZ_IN] - self.a_ref) / self.tau_ref_s * dt
        dev = self.good[_AZ_IN] - self.a_ref
        accz_g = -(self.good[_ACCV_IN] - self.acc_bias_v) * self.g_per_v
        self.acc_filt_g += (accz_g - self.acc_filt_g) * self.acc_lp_step
        self.az_lag += (dev - self.az_lag) * self.washout_step
        self.az_hp = dev - self.az_lag
        self._references(future)
        if self.perception:
            r_az_now, r_p_now = self.az_gain * self.az_hp, self.p_gain * self.good[_P_IN]
            self.az_perceived.horizon(r_az_now, self.r_az)
            self.p_perceived.horizon(r_p_now, self.r_p)
            self.az_perceived.step(r_az_now)
            self.p_perceived.step(r_p_now)
        t0 = self.clock()
        v_pitch = self.pitch.solve(self.pitch_refs)
        v_roll = self.roll.solve(self.roll_refs)
        overrun = self.realtime and self.clock() - t0 > self.budget_s
        failed = (v_pitch != v_pitch) or (v_roll != v_roll)
        if overrun:
            self.overruns += 1
        elif failed:
            self.failures += 1
        if overrun or failed:
            v_pitch = v_roll = math.nan  # hold the last command
            self.fail_s += dt
        else:
            self.fail_s = 0.0
        pmin, pmax, rmax, _ = self.limits
        pitch = self.pitch.advance(v_pitch, dt, pmin, pmax)
        roll = self.roll.advance(v_roll, dt, -rmax, rmax)
        self._commands(out, pitch, roll, 0.0)
        azhf = 0.0 if v_pitch != v_pitch else self.cue_per_dps2 * v_pitch
        out[_AZHF] = azhf
        out[_AMOTZ] = self.r_az[0]
        out[_ERR] = self.r_az[0] - azhf
        out[_KP] = 0.0
        out[_SC2] = self.az_gain
        out[_ACCF] = self.acc_filt_g
        out[_AZOL] = out[_TH_TILT] = out[_PH_TILT] = 0.0
        out[_HELD] = 1.0 if held else 0.0
        out[_FAULT] = 0.0
        if self.fail_s > timeout:
            self._latch()

    def _commands(self, out, pitch, roll, yaw) -> None:
        """Angles, their volts (clamped), the servo model's frame, the command rates (for a fade)."""
        vl = self.volt_limit_v
        angles = (pitch, roll, yaw)
        for axis in range(3):
            out[_ANGLE_OUT[axis]] = angles[axis]
            out[_VOLT_OUT[axis]] = min(max(angles[axis] * self.v_per_deg[axis], -vl), vl)
            self.cmd_dps[axis] = (angles[axis] - self.cmd[axis]) / self.dt
            self.cmd[axis] = angles[axis]
        self.pitch.servo_step(out[_VOLT_OUT[0]] / self.v_per_deg[0])
        self.roll.servo_step(out[_VOLT_OUT[1]] / self.v_per_deg[1])

    # ---------------------------------------------------------------- the fault path (the core's)

    def _axis_limits(self, axis):
        pmin, pmax, rmax, ymax = self.limits
        return ((pmin, pmax), (-rmax, rmax), (-ymax, ymax))[axis]

    def _latch(self) -> None:
        """Start the fade at the last command, at its last rate within the fade rate and slow enough
        to stop at neutral (moving toward it) or before the envelope (moving outward)."""
        self.fault = True
        dt, vmax = self.dt, self.fade_rate_dps
        delta = self.fade_accel_dps2 * dt
        for axis in range(3):
            x = self.cmd[axis]
            v = min(max(self.cmd_dps[axis], -vmax), vmax)
            v = v if math.isfinite(v) else 0.0
            lo, hi = self._axis_limits(axis)
            if v > 0.0:
                v = min(v, stop_speed(-x if x < 0.0 else hi - x, delta, dt))
            elif v < 0.0:
                v = -min(-v, stop_speed(x if x > 0.0 else x - lo, delta, dt))
            self.fade_deg[axis], self.fade_dps[axis] = x, v

    def _fade(self, out, held: bool) -> None:
        """Each axis to 0 with |rate| <= fade_rate_dps, |rate change| <= fade_accel_dps2 dt, landing
        exactly on 0 (then parked), inside the envelope (``cueing.core._fade``)."""
        dt, vmax = self.dt, self.fade_rate_dps
        delta = self.fade_accel_dps2 * dt
        for axis in range(3):
            if self.parked[axis]:
                continue
            x, v = self.fade_deg[axis], self.fade_dps[axis]
            if x == 0.0 and abs(v) <= delta:
                self.fade_dps[axis], self.parked[axis] = 0.0, True
                continue
            v_des = -math.copysign(min(vmax, stop_speed(abs(x), delta, dt)), x)
            v_new = min(max(v_des, v - delta), v + delta)
            x_new = x + v_new * dt
            toward = v_new != 0.0 and (v_new < 0.0) != (x < 0.0)
            if toward and abs(v_new) * dt >= abs(x) * (1.0 - 1e-9):
                x_new, v_new, self.parked[axis] = 0.0, 0.0, True
            lo, hi = self._axis_limits(axis)
            if x_new > hi or x_new < lo:
                x_new, v_new = min(max(x_new, lo), hi), 0.0
            self.fade_deg[axis], self.fade_dps[axis] = x_new, v_new
        self._commands(out, *self.fade_deg)
        for slot in (_AZHF, _AMOTZ, _ERR, _KP, _SC2, _AZOL, _ACCF, _TH_TILT, _PH_TILT):
            out[slot] = 0.0
        out[_HELD] = 1.0 if held else 0.0
        out[_FAULT] = 1.0


def make(cfg, dt_s: float) -> MpcCueing:
    return MpcCueing(cfg, dt_s)


MPC = register(HostAlgorithm("mpc", params=MPC_PARAMS, inputs=INPUTS, outputs=OUTPUTS, bases=BASES, make=make))
"""Model-predictive cueing: pitch (heave through the beam) and roll (a_y tilt and p), QP per frame."""
