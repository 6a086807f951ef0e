"""The MPC's quadratic program of one axis and its solvers (daqp, OSQP, ProxSuite).

Decision vector z = [u (the ``moves`` blocked command accelerations, deg/s^2), s (slack, >= 0)].
With the condensed prediction Y_k = Phi_k z0 + G_k u of each output k (``cueing.mpc.model``),

    J = sum_k w_k |Phi_k z0 + G_k u - r_k|^2 + w_e |M u|^2 + rho (s^2 + s)
      = 1/2 z' H z + f' z + const,
    H = 2 [sum_k w_k G_k'G_k + w_e M'M, 0; 0, rho],   f = [2 sum_k w_k G_k'(Phi_k z0 - r_k); rho],

subject to  -a_max <= u <= a_max  (hard: always feasible),  0 <= s,  and for every constrained
output k at every sample  lo_k - s <= Phi_k z0 + G_k u <= hi_k + s  (softened: a solve never
meets an infeasible problem; the linear term makes the penalty exact for a large rho).
H and the constraint matrix are fixed at construction; a frame changes f and the bounds only.

Solvers (``mpc.solver``), each set up once, warm-started from the last frame's solution and
bounded to ``mpc.max_iter`` iterations; ``solve(f, lower, upper)`` returns (z, ok, iterations):
* ``daqp``: dual active set (dense); its workspace keeps the last working set (hot start);
* ``osqp``: ADMM (sparse), warm start from the last primal and dual iterates;
* ``proxsuite``: proximal augmented Lagrangian (dense ProxQP), warm start from the last result.
"""

from __future__ import annotations

from typing import get_args

import numpy as np

from cueing.errors import ConfigError
from cueing.mpc.config import Solver
from cueing.mpc.model import blocking_matrix

INF = 1e30  # "no bound", as daqp and OSQP spell infinity

SOLVERS = get_args(Solver)
PROX_INF = 1e20  # ProxSuite's infinity: a larger bound upsets its infeasibility test


class AxisQp:
    """The QP of one axis. ``terms``: (output name, weight, referenced) for the cost,
    ``bounds``: (output name, lo, hi) for the soft constraints, on ``pred`` (a Prediction)."""

    def __init__(self, pred, terms, bounds, effort_weight: float, slack_weight: float, accel_max_dps2: float):
        m = pred.moves
        self.m, self.nz = m, m + 1
        bm = blocking_matrix(pred.steps, m)
        h = np.zeros((self.nz, self.nz))
        h[:m, :m] = 2.0 * effort_weight * bm.T @ bm
        h[m, m] = 2.0 * slack_weight
        fz = np.zeros((m, pred.phi["cmd_deg"].shape[1]))
        self.f_ref = []  # (matrix on r, term index) of each referenced term
        for name, w, referenced in terms:
            g, phi = pred.gamma[name], pred.phi[name]
            h[:m, :m] += 2.0 * w * g.T @ g
            fz += 2.0 * w * g.T @ phi
            if referenced:
                self.f_ref.append(-2.0 * w * g.T)
        self.h = h
        self.f_z0 = fz
        self.f_slack = slack_weight
        rows, phis, lo, hi = [], [], [], []
        for name, b_lo, b_hi in bounds:
            g = pred.gamma[name]
            rows.append(g)
            phis.append(pred.phi[name])
            lo.append(np.full(g.shape[0], b_lo))
            hi.append(np.full(g.shape[0], b_hi))
        g_all = np.vstack(rows)
        nc = g_all.shape[0]
        self.nc = nc
        # rows: G u - s <= hi - Phi z0, then G u + s >= lo - Phi z0
        a = np.zeros((2 * nc, self.nz))
        a[:nc, :m], a[:nc, m] = g_all, -1.0
        a[nc:, :m], a[nc:, m] = g_all, 1.0
        self.a = a
        self.phi_c = np.vstack(phis)
        self.lo_c, self.hi_c = np.concatenate(lo), np.concatenate(hi)
        self.box_lo = np.r_[np.full(m, -accel_max_dps2), 0.0]
        self.box_hi = np.r_[np.full(m, accel_max_dps2), INF]
        # per-frame buffers (no allocation in the frame)
        self.f = np.zeros(self.nz)
        self.f[m] = slack_weight
        self.lower = np.r_[self.box_lo, np.full(nc, -INF), np.zeros(nc)]
        self.upper = np.r_[self.box_hi, np.zeros(nc), np.full(nc, INF)]
        self._pz = np.zeros(nc)
        self._fm, self._fr = np.zeros(m), np.zeros(m)

    def data(self, z0: np.ndarray, refs) -> None:
        """Fill ``f``, ``lower``, ``upper`` for state ``z0`` and the references ``refs`` (one
        vector per referenced term, in the order of ``terms``)."""
        m, nc = self.m, self.nc
        np.dot(self.f_z0, z0, out=self._fm)
        for mat, r in zip(self.f_ref, refs):
            np.dot(mat, r, out=self._fr)
            self._fm += self._fr
        self.f[:m] = self._fm
        np.dot(self.phi_c, z0, out=self._pz)
        b = self.nz
        np.subtract(self.hi_c, self._pz, out=self.upper[b:b + nc])
        np.subtract(self.lo_c, self._pz, out=self.lower[b + nc:])

    def unconstrained(self) -> np.ndarray:
        """-H^-1 f of the moves (no constraint active), for checks."""
        return -np.linalg.solve(self.h[:self.m, :self.m], self.f[:self.m])


class DaqpSolver:
    def __init__(self, qp: AxisQp, max_iter: int, warm: bool = True):
        import daqp

        self.qp, self.warm = qp, warm
        self.sense = np.zeros(qp.nz + 2 * qp.nc, dtype=np.int32)
        self.model = daqp.Model()
        self.model.setup(qp.h, qp.f, qp.a, qp.upper, qp.lower, self.sense)
        self.model.settings = {"iter_limit": max_iter}

    def solve(self, f, lower, upper):
        if self.warm:
            self.model.update(f=f, bupper=upper, blower=lower)
        else:  # cold: every constraint inactive at the start
            self.model.update(f=f, bupper=upper, blower=lower, sense=self.sense)
        x, _fval, flag, info = self.model.solve()
        return x, flag in (1, 2), int(info["iterations"])


class OsqpSolver:
    def __init__(self, qp: AxisQp, max_iter: int, warm: bool = True):
        import osqp
        import scipy.sparse as sp

        self.qp = qp
        a = sp.csc_matrix(np.vstack([np.eye(qp.nz), qp.a]))
        self.prob = osqp.OSQP()
        self.prob.setup(sp.csc_matrix(np.triu(qp.h)), qp.f, a, qp.lower, qp.upper, verbose=False,
                        warm_starting=warm, max_iter=max_iter, eps_abs=1e-6, eps_rel=1e-6, polishing=True)

    def solve(self, f, lower, upper):
        self.prob.update(q=f, l=lower, u=upper)
        res = self.prob.solve()
        return res.x, res.info.status_val == 1, int(res.info.iter)


class ProxSolver:
    def __init__(self, qp: AxisQp, max_iter: int, warm: bool = True):
        from proxsuite import proxqp

        self.qp = qp
        n_in = qp.nz + 2 * qp.nc
        self.c = np.vstack([np.eye(qp.nz), qp.a])
        self.prob = proxqp.dense.QP(qp.nz, 0, n_in)
        self.prob.settings.max_iter = max_iter
        self.prob.settings.eps_abs = 1e-9  # the late moves are weakly determined: a tight residual
        self.prob.settings.eps_primal_inf = 1e-12  # the problem is feasible by construction (the slack)
        self.prob.settings.eps_dual_inf = 1e-12
        self.prob.settings.verbose = False
        self.prob.settings.initial_guess = (proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT if warm
                                            else proxqp.InitialGuess.NO_INITIAL_GUESS)
        self._lo, self._hi = np.maximum(qp.lower, -PROX_INF), np.minimum(qp.upper, PROX_INF)
        self.prob.init(qp.h, qp.f, np.zeros((0, qp.nz)), np.zeros(0), self.c, self._lo, self._hi)
        self.prob.solve()  # a previous result for the warm start (an update before any solve crashes 0.8)
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED

    def solve(self, f, lower, upper):
        np.maximum(lower, -PROX_INF, out=self._lo)
        np.minimum(upper, PROX_INF, out=self._hi)
        self.prob.update(g=f, l=self._lo, u=self._hi)
        self.prob.solve()
        r = self.prob.results
        return r.x, r.info.status == self._solved, int(r.info.iter)


def make_solver(name: str, qp: AxisQp, max_iter: int, warm: bool = True):
    """The solver ``name`` (``SOLVERS``) set up on ``qp``."""
    kinds = dict(daqp=DaqpSolver, osqp=OsqpSolver, proxsuite=ProxSolver)
    if name not in kinds:
        raise ConfigError("mpc.solver", f"unknown solver {name!r} (choose from {', '.join(SOLVERS)})")
    return kinds[name](qp, max_iter, warm)
