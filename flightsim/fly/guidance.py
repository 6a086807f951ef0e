"""The scripted formation pilot: guidance to the formation point, flown through
three human-operator loops (``flightsim.fly.pilot``) on stick and throttle.

Guidance (formation frame: x along the tanker's track, y right, z down;
errors dx, dy, dz = receiver less formation point, feet; rates from the
velocity difference):

  vertical   hdot_cmd = hdot_tanker + clamp(K_z dz, -V sin(gamma_max), +V sin(gamma_max))
             gamma_cmd = asin(hdot_cmd / V);  theta_cmd = gamma_cmd + alpha_lp
             stick_pitch = Y_pitch(theta_cmd - theta)            (attitude flying, aft negative)
  closure    vx_cmd = -sign(dx) min(K_x |dx|, sqrt(2 a_close |dx|), v_close_max)
             throttle = throttle_trim + Y_throttle(vx_cmd - vx) + K_ti integral(vx_cmd - vx) dt
  lateral    phi_cmd = clamp(-K_y dy - K_yd vy, +-phi_max);  stick_roll = Y_roll(phi_cmd - phi)

The closure law is a pilot's: a constant overtake far out, a speed that lets
the throttle stop the closure by the point (a = a_close), then a proportional
hold. alpha_lp is the angle of attack through 1/(T_a s + 1), T_a = 2 s: the
pilot knows the attitude that holds a flight path. The pitch and roll loops
close on attitude through the CAS (rate command, Y_c ~ K/s); the throttle loop
on speed (Y_c ~ K/s through the engines' lag). All gains are scenario data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numba as nb
import numpy as np

from cueing.constants import RAD2DEG
from cueing.core import KERNEL
from cueing.typedconfig import POSITIVE, setting, validate
from flightsim.fly.pilot import Operator, OperatorParams, operator_step



@dataclass(frozen=True)
class GuidanceParams:
    """The formation task's guidance gains and limits (units in the names), each positive."""

    SECTION: ClassVar[str] = "pilot.guidance"
    k_z_per_s: float = setting(0.25, POSITIVE)  # vertical-speed command per ft of height error
    gamma_max_deg: float = setting(6.0, POSITIVE)  # climb/descent flight-path limit
    k_x_per_s: float = setting(0.15, POSITIVE)  # closure speed per ft of along-track error
    accel_close_fps2: float = setting(1.5, POSITIVE)  # deceleration the closure profile plans for
    closure_max_fps: float = setting(60.0, POSITIVE)  # largest overtake speed
    k_y_deg_per_ft: float = setting(0.05, POSITIVE)  # bank per ft of lateral error
    k_yd_deg_per_fps: float = setting(0.5, POSITIVE)  # bank per ft/s of lateral rate
    bank_max_deg: float = setting(15.0, POSITIVE)
    k_ti_per_ft: float = setting(0.002, POSITIVE)  # throttle re-trim per ft of speed error integrated
    alpha_lag_s: float = setting(5.0, POSITIVE)

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class PilotParams:
    """The scripted pilot: guidance plus one human-operator loop per control."""

    guidance: GuidanceParams = field(default_factory=GuidanceParams)
    pitch: OperatorParams = field(default_factory=lambda: OperatorParams(gain=0.05, delay_s=0.25, neuromuscular_s=0.1,
                                                                         remnant_std=0.004))
    roll: OperatorParams = field(default_factory=lambda: OperatorParams(gain=0.012, delay_s=0.25, neuromuscular_s=0.1,
                                                                        remnant_std=0.002))
    throttle: OperatorParams = field(default_factory=lambda: OperatorParams(gain=0.025, delay_s=0.3,
                                                                            neuromuscular_s=0.2, remnant_std=0.003))


# the guidance's coefficients and state in one float array
(K_Z, SIN_GAMMA_MAX, K_X, A_CLOSE, V_CLOSE_MAX, K_Y, K_YD, BANK_MAX, K_TI, K_ALPHA, DT,
 ALPHA_LP, THR_I, THETA_CMD, PHI_CMD, VX_CMD) = range(16)
N_GUIDANCE = 16
PITCH, ROLL, THROTTLE = range(3)


@nb.njit(**KERNEL)
def pilot_step(g, opp, ops, buf, noise, dx, dy, dz, vx, vy, hdot_tanker_fps, v_fps, alpha_deg, theta_deg, phi_deg):
    """One frame of guidance and hands (the laws above): -> (pitch stick, roll stick, throttle).
    ``g``: guidance row (layout above); ``opp``, ``ops``, ``buf``, ``noise``: the three
    operators' rows (pitch, roll, throttle) as ``flightsim.fly.pilot.operator_step`` takes them."""
    # vertical: height error to flight path to attitude
    vs_max = v_fps * g[SIN_GAMMA_MAX]
    hdot_cmd = hdot_tanker_fps + max(-vs_max, min(vs_max, g[K_Z] * dz))
    g[ALPHA_LP] += g[K_ALPHA] * (alpha_deg - g[ALPHA_LP])
    g[THETA_CMD] = math.asin(max(-1.0, min(1.0, hdot_cmd / v_fps))) * RAD2DEG + g[ALPHA_LP]
    stick_pitch = -operator_step(opp[PITCH], ops[PITCH], buf[PITCH], noise[PITCH], g[THETA_CMD] - theta_deg)
    # closure: along-track error to closure speed to throttle
    ax = abs(dx)
    v_close = min(g[K_X] * ax, math.sqrt(2.0 * g[A_CLOSE] * ax), g[V_CLOSE_MAX])
    g[VX_CMD] = -math.copysign(v_close, dx)
    ev = g[VX_CMD] - vx
    g[THR_I] += g[K_TI] * ev * g[DT]
    throttle = operator_step(opp[THROTTLE], ops[THROTTLE], buf[THROTTLE], noise[THROTTLE], ev) + g[THR_I]
    # lateral: offset to bank to roll stick
    g[PHI_CMD] = max(-g[BANK_MAX], min(g[BANK_MAX], -g[K_Y] * dy - g[K_YD] * vy))
    stick_roll = operator_step(opp[ROLL], ops[ROLL], buf[ROLL], noise[ROLL], g[PHI_CMD] - phi_deg)
    return max(-1.0, min(1.0, stick_pitch)), max(-1.0, min(1.0, stick_roll)), max(0.0, min(1.0, throttle))


class FormationPilot:
    """Guidance plus hands; ``step(...)`` maps the situation to (pitch stick, roll stick, throttle).

    ``g``, ``opp``, ``ops``, ``buf``, ``noise`` are the arrays :func:`pilot_step` runs on."""

    def __init__(self, params: PilotParams, dt_s: float, n_frames: int, seed: int,
                 throttle_trim: float, alpha_trim_deg: float) -> None:
        self.p = params
        gp = params.guidance
        ops = [Operator(params.pitch, dt_s, n_frames, seed * 3 + 0, "pilot.pitch"),
               Operator(params.roll, dt_s, n_frames, seed * 3 + 1, "pilot.roll"),
               Operator(params.throttle, dt_s, n_frames, seed * 3 + 2, "pilot.throttle")]
        ops[THROTTLE].reset(throttle_trim)
        self.opp = np.stack([o.prm for o in ops])
        self.ops = np.stack([o.st for o in ops])
        self.buf = np.zeros((3, max(len(o.buf) for o in ops)))
        self.noise = np.stack([o.noise for o in ops])
        self.g = np.zeros(N_GUIDANCE)
        self.g[[K_Z, SIN_GAMMA_MAX, K_X, A_CLOSE, V_CLOSE_MAX, K_Y, K_YD, BANK_MAX, K_TI, K_ALPHA, DT]] = (
            gp.k_z_per_s, math.sin(gp.gamma_max_deg / RAD2DEG), gp.k_x_per_s, gp.accel_close_fps2, gp.closure_max_fps,
            gp.k_y_deg_per_ft, gp.k_yd_deg_per_fps, gp.bank_max_deg, gp.k_ti_per_ft,
            1.0 - math.exp(-dt_s / gp.alpha_lag_s), dt_s)
        self.g[ALPHA_LP] = alpha_trim_deg

    @property
    def theta_cmd_deg(self) -> float:
        return float(self.g[THETA_CMD])

    @property
    def phi_cmd_deg(self) -> float:
        return float(self.g[PHI_CMD])

    @property
    def vx_cmd_fps(self) -> float:
        return float(self.g[VX_CMD])

    def step(self, dx, dy, dz, vx, vy, hdot_tanker_fps, v_fps, alpha_deg, theta_deg, phi_deg):
        return pilot_step(self.g, self.opp, self.ops, self.buf, self.noise, float(dx), float(dy), float(dz),
                          float(vx), float(vy), float(hdot_tanker_fps), float(v_fps), float(alpha_deg),
                          float(theta_deg), float(phi_deg))
