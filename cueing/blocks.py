"""The discrete blocks of the cueing algorithm.

Each block is a numba-compiled scalar function (what the frame kernel calls,
inlined, no allocation) plus a small class with frozen parameters, explicit
state, ``reset`` and ``step`` (what tests and users drive one block with). The
s-domain definition sits in the docstring; the discretisation is the listing's
where the thesis-faithful path uses it (forward Euler, two-step Adams-Bashforth)
and Tustin for the higher-order washouts, which the thesis does not have.
"""

from __future__ import annotations

import math

import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
import numba as nb
import numpy as np

from cueing.errors import ConfigError
from cueing.layout import (N_SOS_COEFS, N_SOS_STATES, SOS_BQ_A1, SOS_BQ_A2, SOS_BQ_B0, SOS_BQ_B1, SOS_BQ_B2, SOS_FO_A1,
                           SOS_FO_B0, SOS_FO_B1, TABLE_F, TABLE_N, TABLE_X)
from cueing.params import table_params, washout_sos

# ---------------------------------------------------------------- kernels

# numba options of the inlined scalar kernels: the numpy error model leaves no
# zero-division branch that would stop the compiler vectorising a frame loop
LANE = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**LANE)
def clamp(x, lo, hi):
    """Saturation: ``x`` limited to [lo, hi] (a NaN passes), written as two
    selects: numba's min/max carry NaN tests that stop the vectoriser."""
    m = hi if x > hi else x
    return lo if m < lo else m


@nb.njit(**LANE)
def euler_lag(x, u, tau_s, dt_s):
    """First-order lag, forward Euler (listing eqs. 2.5-2.17 as coded).

    dx/dt = (u - x)/tau  ->  x[k+1] = x[k] + (u - x[k])/tau * dt.
    Low-pass 1/(tau s + 1) has output x; high-pass tau s/(tau s + 1) has output
    u - x evaluated with the *updated* x (as the listing does).
    """
    return x + (u - x) / tau_s * dt_s


@nb.njit(**LANE)
def ab2(y, ydot, ydot_prev, dt_s):
    """Two-step Adams-Bashforth integration of dy/dt = ydot (1/s):
    y[k+1] = y[k] + dt/2 (3 ydot[k] - ydot[k-1])."""
    return y + dt_s / 2.0 * (3.0 * ydot - ydot_prev)


@nb.njit(**LANE)
def ab2_lag(x, u, w_rad_s, d_prev, dt_s):
    """First-order low-pass w/(s + w) integrated by Adams-Bashforth 2 (the
    accelerometer and reference filters of Section 4.2.2):
    d = (u - x) w;  x[k+1] = x[k] + dt/2 (3 d - d_prev). Returns (x[k+1], d)."""
    d = (u - x) * w_rad_s
    return x + dt_s / 2.0 * (3.0 * d - d_prev), d


@nb.njit(**LANE)
def rate_limit_toward(y, target, limit_per_s, dt_s):
    """Move ``y`` toward ``target`` at no more than ``limit_per_s`` (listing form):
    r = (target - y)/dt;  y += sign(r) limit dt if |r| > limit else r dt."""
    r = (target - y) / dt_s
    return y + (math.copysign(limit_per_s, r) if abs(r) > limit_per_s else r) * dt_s


@nb.njit(**LANE)
def stop_speed(d, delta, dt_s):
    """Largest speed that can still stop within distance ``d`` (a negative d
    counts as 0) when each frame moves v dt and then slows by at most
    ``delta`` = a_max dt: the v = delta (m + f) whose steps v, v - delta, ...
    (down to 0) sum to d/dt. With D = d/(dt delta):
    m = floor((sqrt(1 + 8 D) - 1)/2), f = min(1, (D - m(m + 1)/2)/(m + 1)).
    The discrete form of v = sqrt(2 a_max d); straight-line, so it vectorises."""
    big_d = (d if d > 0.0 else 0.0) / (dt_s * delta)
    m = np.floor((np.sqrt(1.0 + 8.0 * big_d) - 1.0) / 2.0)
    f = (big_d - m * (m + 1.0) / 2.0) / (m + 1.0)
    return delta * (m + (f if f < 1.0 else 1.0))


@nb.njit(**LANE)
def brake(x, v, lo, hi, delta, dt_s):
    """Braking toward the limits [lo, hi]: the rate ``v`` at position ``x``
    limited to the speed that can still stop inside them slowing by ``delta``
    a frame (``stop_speed``), and whether the limit acted. Applied every frame,
    an axis that runs toward a limit decelerates at a_max = delta/dt and comes
    to rest on it, and leaves it with the rate its own input gives (no step)."""
    v_up = stop_speed(hi - x, delta, dt_s)
    v_dn = stop_speed(x - lo, delta, dt_s)
    braked = (v > v_up) | (v < -v_dn)
    return clamp(v, -v_dn, v_up), braked


@nb.njit(**LANE)
def sos_step(c, co, stride, z0, z1, z2, x):
    """Higher-order washout, Tustin-discretised, transposed direct form II:
    a biquad (b0 b1 b2 a1 a2, states z0 z1) followed by a first-order section
    (b0 b1 a1, state z2); coefficient ``SOS_<name>`` at c[co + SOS_<name> stride]. Returns
    (output, z0, z1, z2) with the states of the next frame."""
    y1 = c[co + SOS_BQ_B0 * stride] * x + z0
    n0 = c[co + SOS_BQ_B1 * stride] * x - c[co + SOS_BQ_A1 * stride] * y1 + z1
    n1 = c[co + SOS_BQ_B2 * stride] * x - c[co + SOS_BQ_A2 * stride] * y1
    y2 = c[co + SOS_FO_B0 * stride] * y1 + z2
    n2 = c[co + SOS_FO_B1 * stride] * y1 - c[co + SOS_FO_A1 * stride] * y2
    return y2, n0, n1, n2


@nb.njit(**LANE)
def sos_settle(c, co, stride, x):
    """The washout states (z0, z1, z2) of steady state for a constant input
    ``x`` (output 0: a high-pass passes no DC), for a bumpless first frame."""
    return -c[co + SOS_BQ_B0 * stride] * x, c[co + SOS_BQ_B2 * stride] * x, 0.0


@nb.njit(**LANE)
def table_factor(c, o, stride, pos):
    """Soft-limit factor: piecewise-linear table of n = c[o + TABLE_N stride] points, positions
    at c[o + (TABLE_X + k) stride], factors at c[o + (TABLE_F + k) stride];
    1.0 when n = 0; held constant beyond the ends."""
    n = int(c[o + TABLE_N * stride])
    if n == 0:
        return 1.0
    xs = o + TABLE_X * stride
    ys = o + TABLE_F * stride
    if pos <= c[xs]:
        return c[ys]
    for k in range(1, n):
        if pos <= c[xs + k * stride]:
            x0 = c[xs + (k - 1) * stride]
            y0 = c[ys + (k - 1) * stride]
            f = (pos - x0) / (c[xs + k * stride] - x0)
            return y0 + f * (c[ys + k * stride] - y0)
    return c[ys + (n - 1) * stride]


# ---------------------------------------------------------------- block classes


class FirstOrderLag:
    """Forward-Euler first-order lag with low- and high-pass outputs.

    Low-pass  y_lp = 1/(tau s + 1) u;  high-pass y_hp = tau s/(tau s + 1) u.
    x[k+1] = x[k] + (u[k] - x[k]) dt/tau;  y_lp = x[k+1], y_hp = u[k] - x[k+1].
    ``reset(u0)`` starts the state at the input (bumpless: y_hp = 0).
    """

    def __init__(self, tau_s: float, dt_s: float):
        if not tau_s > 0 or not dt_s > 0:
            raise ConfigError("tau_s", f"time constant and frame time must be positive, got {tau_s}, {dt_s}")
        self.tau_s = float(tau_s)
        self.dt_s = float(dt_s)
        self.x = 0.0

    def reset(self, u0: float = 0.0) -> None:
        self.x = float(u0)

    def step(self, u: float) -> tuple[float, float]:
        """Returns (low-pass, high-pass) outputs of this frame."""
        self.x = euler_lag(self.x, u, self.tau_s, self.dt_s)
        return self.x, u - self.x


class AB2LowPass:
    """Low-pass w/(s + w) by two-step Adams-Bashforth (accelerometer filter)."""

    def __init__(self, w_rad_s: float, dt_s: float):
        if not w_rad_s > 0 or not dt_s > 0:
            raise ConfigError("w_rad_s", f"break frequency and frame time must be positive, got {w_rad_s}, {dt_s}")
        self.w_rad_s = float(w_rad_s)
        self.dt_s = float(dt_s)
        self.x = 0.0
        self.d_prev = 0.0

    def reset(self, x0: float = 0.0) -> None:
        self.x = float(x0)
        self.d_prev = 0.0

    def step(self, u: float) -> float:
        self.x, self.d_prev = ab2_lag(self.x, u, self.w_rad_s, self.d_prev, self.dt_s)
        return self.x


class AB2Integrator:
    """Integrator 1/s by two-step Adams-Bashforth: y += dt/2 (3 u - u_prev)."""

    def __init__(self, dt_s: float):
        self.dt_s = float(dt_s)
        self.y = 0.0
        self.u_prev = 0.0

    def reset(self, y0: float = 0.0) -> None:
        self.y = float(y0)
        self.u_prev = 0.0

    def step(self, u: float) -> float:
        self.y = ab2(self.y, u, self.u_prev, self.dt_s)
        self.u_prev = u
        return self.y


class Washout:
    """High-pass washout of order 1 (thesis, forward Euler), 2 or 3 (Tustin).

    Order 1: tau s/(tau s + 1); orders 2, 3: see ``washout_sos``.
    ``reset(u0)`` settles the state for a constant input u0 (output 0).
    """

    def __init__(self, order: int, tau_s: float, dt_s: float, zeta: float = 1.0, wb_rad_s: float = 0.0):
        self.order = int(order)
        self.lag = FirstOrderLag(tau_s, dt_s)
        self.c = washout_sos(order, tau_s, zeta, wb_rad_s, dt_s) if order > 1 else np.zeros(N_SOS_COEFS)
        self.z = np.zeros(N_SOS_STATES)

    def reset(self, u0: float = 0.0) -> None:
        self.lag.reset(u0)
        self.z[:] = sos_settle(self.c, 0, 1, float(u0))

    def step(self, u: float) -> float:
        if self.order == 1:
            return self.lag.step(u)[1]
        y, z0, z1, z2 = sos_step(self.c, 0, 1, self.z[0], self.z[1], self.z[2], float(u))
        self.z[:] = (z0, z1, z2)
        return y


class SoftLimit:
    """Factor in [0, 1] against position: piecewise-linear, held past the ends."""

    def __init__(self, table):
        self.c = table_params(table)

    def __call__(self, pos_deg: float) -> float:
        return table_factor(self.c, 0, 1, float(pos_deg))
