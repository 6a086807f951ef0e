"""Prediction model of the MPC cueing algorithm, per axis, from the plant's own servo models.

Each axis (pitch, roll) is the command generator and the plant's servo (``cueing.plant.build``):
the commanded angle c (deg) is a double integrator of the decision variable v (deg/s^2, held
over each MPC step), and the servo follows c,

    c' = c_dot,  c_dot' = v,  x' = A x + B c,
    pitch:  theta/c = wn^4/(s^2 + 2 zeta wn s + wn^2)^2   (``pitch_servo4``, x: y1, y1', theta, theta'),
    roll:   phi/c   = wn^2/(s^2 + 2 zeta wn s + wn^2)     (``servo2``, x: phi, phi'),

so that the state z = [c, c_dot, x] steps exactly (``zoh``) at the MPC step h = horizon_s/steps:
z_{j+1} = Ad z_j + Bd v_j. Outputs (rows of ``OUTPUTS``, each a row vector on z):

    cmd_deg = c,  cmd_rate_dps = c_dot,  angle_deg,  rate_dps,  accel_dps2 (the servo's angular
    acceleration: pitch C_alpha x; roll wn^2 (c - phi) - 2 zeta wn phi'),
    cue_fps2: pitch  a_z,cab - a_z,trim = -L alpha D2R  (z down; the plant kernel's
              -(L alpha D2R - h w^2 + g cos theta cos phi) less its trim -g, to first order),
              roll   a_y,cab = g phi D2R  (the tilt, first order in phi; the thesis core's sign:
              a_y > 0 is cued by phi > 0),
    (roll only) p_dps = phi' (the cab roll rate cue).

Perception (``mpc.perception``, ``perceive``): an output y = C_y z through a perception model
H(s) (``cueing.perception``; realisation x_f' = A_f x_f + B_f y, y_p = C_f x_f + D_f y) appends x_f
to the state. Its input is held over each step like the reference it is compared with, so at the
step h (and at the frame dt, for the observer) x_f steps with (A_fd, B_fd) = ZOH(A_f, B_f):

    [z; x_f]_{j+1} = [Ad 0; B_fd C_y A_fd] [z; x_f]_j + [Bd; 0] v_j,   y_p = D_f C_y z + C_f x_f,

the discrete filter H_d(q) of H(s) applied to the sampled y.

Move blocking: ``moves`` free values of v over the ``steps`` steps, block b holding v over steps
edges[b] .. edges[b+1]-1 (``block_edges``: the first blocks one step long, the later ones longer).
Condensed over the horizon, every output y at samples j = 1 .. N is Y = Phi z0 + Gamma M u with
u the moves, M (N x m) the blocking matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cueing.constants import D2R, G_FPS2
from cueing.perception import state_space
from cueing.plant.build import pitch_servo4, servo2, zoh
from cueing.plant.config import PlantConfig

OUTPUTS = ("cmd_deg", "cmd_rate_dps", "angle_deg", "rate_dps", "accel_dps2", "cue_fps2", "p_dps")


def block_edges(steps: int, moves: int) -> np.ndarray:
    """Step indices where each of ``moves`` blocks starts, then ``steps``: block lengths grow
    (edges near steps (b/moves)^2), every block at least one step."""
    edges = np.zeros(moves + 1, dtype=np.int64)
    for b in range(1, moves + 1):
        edges[b] = min(max(edges[b - 1] + 1, round(steps * (b / moves) ** 2)), steps - (moves - b))
    return edges


def blocking_matrix(steps: int, moves: int) -> np.ndarray:
    """M (steps x moves): M[j, b] = 1 when step j lies in block b."""
    e = block_edges(steps, moves)
    m = np.zeros((steps, moves))
    for b in range(moves):
        m[e[b]:e[b + 1], b] = 1.0
    return m


@dataclass(frozen=True)
class AxisModel:
    """One axis: the continuous model (a, b: input v), its output rows ``c`` (name -> row vector
    on z), the servo's own continuous (a_servo, b_servo: input c), and the perception filters
    appended to the state (``filters``: (source row on the state before the filter, (A_f, B_f))),
    in order."""

    name: str
    a: np.ndarray
    b: np.ndarray
    c: dict
    a_servo: np.ndarray
    b_servo: np.ndarray
    filters: tuple = ()

    @property
    def n(self) -> int:
        return self.a.shape[0] + sum(af.shape[0] for _, (af, _) in self.filters)

    def discrete(self, h_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(Ad, Bd) of z at step ``h_s`` (exact ZOH of v; the filters' inputs held over the step)."""
        return self._filtered(*zoh(self.a, self.b, h_s), h_s, 0)

    def servo_discrete(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(Ad, Bd) of the state after [c, c_dot] (the servo, then the filters) with the command c held
        over a frame ``dt_s``: the plant kernel's own step (``plant_step`` within its limits)."""
        return self._filtered(*zoh(self.a_servo, self.b_servo, dt_s), dt_s, 2)

    def _filtered(self, ad, bd, step_s, skip):
        for row, (af, bf) in self.filters:
            afd, bfd = zoh(af, bf, step_s)
            n, k = ad.shape[0], af.shape[0]
            a = np.zeros((n + k, n + k))
            a[:n, :n], a[n:, n:] = ad, afd
            a[n:, :n] = np.outer(bfd[:, 0], row[skip:])
            ad, bd = a, np.vstack([bd, np.zeros((k, bd.shape[1]))])
        return ad, bd


def perceive(model: AxisModel, source: str, tf, name: str) -> AxisModel:
    """``model`` with output ``source`` through the perception model ``tf`` = (num, den) in s
    (``cueing.perception``): the filter's state appended, the perceived output as row ``name``."""
    row = model.c[source]
    if row[:2].any():
        raise ValueError(f"{model.name}: the perceived output {source} must not read the command c, c_dot")
    af, bf, cf, df = state_space(tf)
    k = af.shape[0]
    rows = {key: np.r_[r, np.zeros(k)] for key, r in model.c.items()}
    rows[name] = np.r_[df[0, 0] * row, cf[0]]
    return AxisModel(model.name, model.a, model.b, rows, model.a_servo, model.b_servo,
                     model.filters + ((row, (af, bf)),))


def _augment(a_s: np.ndarray, b_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ns = a_s.shape[0]
    a = np.zeros((ns + 2, ns + 2))
    a[0, 1] = 1.0
    a[2:, 2:] = a_s
    a[2:, 0] = b_s[:, 0]
    b = np.zeros((ns + 2, 1))
    b[1, 0] = 1.0
    return a, b


def pitch_model(pc: PlantConfig) -> AxisModel:
    a_s, b_s, c_alpha = pitch_servo4(pc.pitch_wn_rad_s, pc.pitch_zeta)
    a, b = _augment(a_s, b_s)
    n = a.shape[0]
    rows = {name: np.zeros(n) for name in OUTPUTS}
    rows["cmd_deg"][0] = rows["cmd_rate_dps"][1] = 1.0
    rows["angle_deg"][4] = rows["rate_dps"][5] = 1.0
    rows["accel_dps2"][2:] = c_alpha
    rows["cue_fps2"][2:] = -pc.arm_ft * D2R * c_alpha
    return AxisModel("pitch", a, b, rows, a_s, b_s)


def roll_model(pc: PlantConfig) -> AxisModel:
    wn, zeta = pc.roll_wn_rad_s, pc.roll_zeta
    a_s, b_s = servo2(wn, zeta)
    a, b = _augment(a_s, b_s)
    n = a.shape[0]
    rows = {name: np.zeros(n) for name in OUTPUTS}
    rows["cmd_deg"][0] = rows["cmd_rate_dps"][1] = 1.0
    rows["angle_deg"][2] = rows["rate_dps"][3] = 1.0
    rows["accel_dps2"][0], rows["accel_dps2"][2], rows["accel_dps2"][3] = wn * wn, -wn * wn, -2.0 * zeta * wn
    rows["cue_fps2"][2] = G_FPS2 * D2R
    rows["p_dps"][3] = 1.0
    return AxisModel("roll", a, b, rows, a_s, b_s)


@dataclass(frozen=True)
class Prediction:
    """Condensed prediction of one axis over ``steps`` samples: for each output name,
    (Phi (N x n), G (N x m)) with Y = Phi z0 + G u; ``ad``, ``bd`` the step matrices."""

    h_s: float
    steps: int
    moves: int
    ad: np.ndarray
    bd: np.ndarray
    phi: dict
    gamma: dict


def predict(model: AxisModel, horizon_s: float, steps: int, moves: int) -> Prediction:
    """Phi[j-1] = C Ad^j, Gamma[j-1, i] = C Ad^(j-1-i) Bd (i < j), then G = Gamma M."""
    h = horizon_s / steps
    ad, bd = model.discrete(h)
    n = model.n
    powers = np.zeros((steps + 1, n, n))
    powers[0] = np.eye(n)
    for j in range(1, steps + 1):
        powers[j] = ad @ powers[j - 1]
    impulse = np.array([powers[j] @ bd[:, 0] for j in range(steps)])  # Ad^j Bd
    m = blocking_matrix(steps, moves)
    phi, gamma = {}, {}
    for name, c in model.c.items():
        phi[name] = np.array([c @ powers[j] for j in range(1, steps + 1)])
        g = np.zeros((steps, steps))
        for j in range(1, steps + 1):
            for i in range(j):
                g[j - 1, i] = c @ impulse[j - 1 - i]
        gamma[name] = g @ m
    return Prediction(h, steps, moves, ad, bd, phi, gamma)
