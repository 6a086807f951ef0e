"""Flying qualities measured on a JSBSim aircraft, from simulation.

Two independent routes, so each checks the other where both apply:

* **Linearisation** (bare airframe): JSBSim's own finite-difference Jacobian
  (``FGLinearization``) at the trimmed point; the eigenvalues of its
  longitudinal block [Vt, alpha, theta, q] give the short period and the
  phugoid, those of its lateral block [beta, phi, p, r] the Dutch roll, roll
  and spiral modes. FCS states are not in that state vector, so this route
  is for the bare airframe only.
* **Time responses** (bare airframe and with the FCS): a stick doublet fitted
  with the low-order equivalent system (LOES) of MIL-F-8785C / MIL-STD-1797,
  a long free response for the phugoid, a lateral-stick step for the roll
  mode, a pull step for the steady load factor per stick and full aft stick
  held for the maximum load factor.

Pitch LOES, fitted jointly to alpha and q (deviations from trim, stick u in
normalised units, alpha and q in deg and deg/s)::

    alpha/u = K e^{-tau s} / (s^2 + 2 zeta w s + w^2)
    q/u     = K (s + 1/T_theta2) e^{-tau s} / (s^2 + 2 zeta w s + w^2)

(the short-period approximation, in which q = alpha_dot + alpha / T_theta2).
For the bare airframe both are fitted with 1/T_theta2 free; for the
augmented aircraft q alone is fitted with 1/T_theta2 held at the bare
airframe's value (the equivalent-system practice), the joint free fit being
kept as a sensitivity check. The normal-acceleration sensitivity follows as n/alpha = V / (g T_theta2)
and the control anticipation parameter as CAP = w^2 / (n/alpha).

Roll mode, fitted to p after a lateral-stick step of size u::

    p/u = K_p e^{-tau s} / (T_R s + 1)

Phugoid, fitted to the free response of theta long after a perturbation::

    theta(t) = c + A e^{-zeta w t} cos(w sqrt(1 - zeta^2) t + phi)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jsbsim
import numpy as np
from scipy import optimize, signal

from flightsim.errors import FlightsimError
from cueing.constants import G_FPS2, RAD2DEG
from flightsim.aero.fdm import FDM

# MIL-F-8785C (5 Nov 1980) limits used here, Level 1.
SP_ZETA_CAT_A = (0.35, 1.30)        # Table IV, Categories A and C
CAP_CAT_A = (0.28, 3.6)             # Figure 1 (Category A), rad^2/s^2 per g
SP_OMEGA_MIN_CAT_A_RAD_S = 1.0      # Figure 1 (Category A), lower frequency bound
PHUGOID_ZETA_MIN = 0.04             # 3.2.1.2
ROLL_TAU_MAX_CLASS_IV_CAT_A_S = 1.0  # Table IX
DUTCH_ROLL_CLASS_IV_CAT_A = (0.19, 0.35, 1.0)  # Table VI: zeta_d, zeta_d*w_d, w_d (non-CO/GA)

# Properties that switch an aircraft's FCS out (bare airframe: stick straight
# to the surfaces), for the aircraft this module knows.
BARE_AIRFRAME = {"f18": ("fcs/cas-enable", 0.0), "f16": ("fcs/fbw-override", 1.0)}
FCS_ON = {"f18": ("fcs/cas-enable", 1.0), "f16": ("fcs/fbw-override", 0.0)}

# Recorded signals: name -> (property, scale).
SIGNALS = {
    "q_dps": ("velocities/q-rad_sec", RAD2DEG),
    "alpha_deg": ("aero/alpha-deg", 1.0),
    "theta_deg": ("attitude/theta-deg", 1.0),
    "nz_g": ("accelerations/Nz", 1.0),
    "az_fps2": ("accelerations/a-pilot-z-ft_sec2", 1.0),
    "p_dps": ("velocities/p-rad_sec", RAD2DEG),
    "phi_deg": ("attitude/phi-deg", 1.0),
    "beta_deg": ("aero/beta-deg", 1.0),
    "vt_fps": ("velocities/vt-fps", 1.0),
    "h_ft": ("position/h-sl-ft", 1.0),
    "qbar_psf": ("aero/qbar-psf", 1.0),
    "stab_deg": ("fcs/elevator-pos-deg", 1.0),
}


@dataclass(frozen=True)
class Mode:
    """A second-order mode: natural frequency and damping ratio."""

    omega_rad_s: float
    zeta: float

    @property
    def period_s(self) -> float:
        wd = self.omega_rad_s * math.sqrt(max(0.0, 1.0 - self.zeta**2))
        return 2.0 * math.pi / wd if wd > 0 else math.inf

    @classmethod
    def from_eig(cls, lam: complex) -> "Mode":
        w = abs(lam)
        return cls(w, -lam.real / w if w > 0 else 0.0)


@dataclass(frozen=True)
class LinearModes:
    """Modes of the linearised (bare) airframe at one trim point.

    ``short_period``/``phugoid``/``dutch_roll`` are None where the
    eigenvalues are not a complex pair (e.g. an unstable relaxed-stability
    airframe); ``long_eigs``/``lat_eigs`` hold the raw eigenvalues.
    ``n_per_alpha_g_rad`` = -(V/g) * d(alpha_dot)/d(alpha), i.e. V/(g T_theta2).
    """

    short_period: Mode | None
    phugoid: Mode | None
    dutch_roll: Mode | None
    roll_tau_s: float | None
    spiral_tau_s: float | None
    n_per_alpha_g_rad: float
    long_eigs: tuple
    lat_eigs: tuple


@dataclass(frozen=True)
class PitchLoes:
    """Fitted pitch LOES (see module docstring) and its fit quality."""

    mode: Mode
    k_deg_per_norm: float
    inv_t_theta2_per_s: float
    tau_s: float
    n_per_alpha_g_rad: float
    cap: float
    fit_rms_frac: float


@dataclass(frozen=True)
class RollFit:
    """First-order roll fit (module docstring) and the time to 30 deg bank."""

    tau_r_s: float
    p_per_norm_dps: float
    tau_s: float
    t_bank_30_s: float
    fit_rms_frac: float


# --------------------------------------------------------------------------
# Setting up and running.

def set_fcs(fdm: FDM, on: bool) -> None:
    """Switch the FCS in (``on``) or out (bare airframe) where known."""
    table = FCS_ON if on else BARE_AIRFRAME
    if fdm.name not in table:
        if on:
            return
        raise FlightsimError(f"aircraft {fdm.name!r}: no known way to switch its FCS out"
                             f" (known: {', '.join(BARE_AIRFRAME)})")
    prop, value = table[fdm.name]
    fdm[prop] = value


def trimmed(name: str, ktas: float, alt_ft: float, fcs_on: bool, rate_hz: float = 120.0) -> FDM:
    """A new FDM with the FCS in or out, trimmed in level flight."""
    f = FDM(name, rate_hz)
    set_fcs(f, fcs_on)
    f.trim(ktas, alt_ft)
    return f


def simulate(fdm: FDM, prop: str, u_of_t, t_end_s: float,
             extra: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Drive ``prop`` = u_of_t(t) (deviation from its trim value) and record.

    Returns arrays of SIGNALS (and of the ``extra`` properties, by property
    name) plus ``t_s`` and ``u``; sample 0 is the trimmed state at t = 0 and
    ``u[i]`` is held over the step from sample i to i + 1.
    """
    n = int(round(t_end_s * fdm.rate_hz))
    sigs = dict(SIGNALS, **{p: (p, 1.0) for p in extra})
    getters = [(k, fdm.node(p).get_double_value, s) for k, (p, s) in sigs.items()]
    out = {k: np.empty(n + 1) for k in sigs}
    t = np.arange(n + 1) * fdm.dt_s
    u = np.array([u_of_t(ti) for ti in t])
    node = fdm.node(prop)
    u0 = node.get_double_value()
    for k, g, s in getters:
        out[k][0] = g() * s
    for i in range(n):
        node.set_double_value(u0 + u[i])
        fdm.step()
        for k, g, s in getters:
            out[k][i + 1] = g() * s
    node.set_double_value(u0)
    out["t_s"] = t
    out["u"] = u
    return out


def doublet(amp: float, t0_s: float, width_s: float):
    """+amp for width_s from t0_s, then -amp for width_s, then 0."""
    def u(t: float) -> float:
        if t0_s <= t < t0_s + width_s:
            return amp
        if t0_s + width_s <= t < t0_s + 2 * width_s:
            return -amp
        return 0.0
    return u


def step(amp: float, t0_s: float):
    return lambda t: amp if t >= t0_s else 0.0


def pulse(amp: float, t0_s: float, width_s: float):
    return lambda t: amp if t0_s <= t < t0_s + width_s else 0.0


# --------------------------------------------------------------------------
# Linearisation.

LONG_IDX = (0, 1, 2, 3, 11)  # Vt, Alpha, Theta, Q, Alt in FGLinearization's state vector
LAT_IDX = (4, 5, 6, 8)    # Beta, Phi, P, R


def linear_modes(fdm: FDM) -> LinearModes:
    """Modes from JSBSim's linearisation at the current (trimmed) state.

    FGLinearization leaves the integration suspended (dt = 0); the time step
    is restored here so the FDM can be flown on from the same state.
    """
    lin = jsbsim.FGLinearization(fdm.exec)
    names = tuple(lin.x_names)
    a = np.array(lin.system_matrix)
    fdm.exec.set_dt(fdm.dt_s)
    if names[:9] != ("Vt", "Alpha", "Theta", "Q", "Beta", "Phi", "P", "Psi", "R"):
        raise FlightsimError(f"unexpected JSBSim linearisation states {names}")
    a_long = a[np.ix_(LONG_IDX, LONG_IDX)]
    a_lat = a[np.ix_(LAT_IDX, LAT_IDX)]
    le = np.linalg.eigvals(a_long)
    la = np.linalg.eigvals(a_lat)
    pairs = sorted([l for l in le if l.imag > 1e-6], key=abs)
    sp = Mode.from_eig(pairs[-1]) if len(pairs) == 2 else None
    ph = Mode.from_eig(pairs[0]) if len(pairs) == 2 else None
    if len(pairs) == 1:  # one pair only: short period if fast, phugoid if slow
        if abs(pairs[0]) > 0.5:
            sp = Mode.from_eig(pairs[0])
        else:
            ph = Mode.from_eig(pairs[0])
    lat_pairs = [l for l in la if l.imag > 1e-6]
    dr = Mode.from_eig(lat_pairs[0]) if lat_pairs else None
    reals = sorted([l.real for l in la if abs(l.imag) <= 1e-6], key=abs)
    roll_tau = -1.0 / reals[-1] if len(reals) == 2 and reals[-1] < 0 else None
    spiral_tau = -1.0 / reals[0] if len(reals) == 2 and reals[0] != 0 else None
    vt_fps = fdm["velocities/vt-fps"]
    return LinearModes(sp, ph, dr, roll_tau, spiral_tau, -vt_fps / G_FPS2 * a_long[1, 1],
                       tuple(complex(x) for x in le), tuple(complex(x) for x in la))


# --------------------------------------------------------------------------
# Fits.

def _second_order_states(w, z, dt, ud):
    """x and x_dot of x'' + 2 z w x' + w^2 x = u, ZOH-discretised, from rest."""
    a = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
    # e^{A dt} by Sylvester's formula on the two eigenvalues of A.
    disc = complex(z * z - 1.0) ** 0.5
    l1, l2 = -z * w + w * disc, -z * w - w * disc
    eye = np.eye(2)
    if abs(l1 - l2) > 1e-9 * w:
        phi = ((np.exp(l1 * dt) * (a - l2 * eye) - np.exp(l2 * dt) * (a - l1 * eye)) / (l1 - l2)).real
    else:
        phi = np.exp(l1.real * dt) * (eye + (a - l1.real * eye) * dt)
    gam = np.linalg.solve(a, (phi - eye) @ np.array([0.0, 1.0]))
    # x[k+1] = phi x[k] + gam u[k]: one shared denominator, two numerators.
    den = np.array([1.0, -np.trace(phi), np.linalg.det(phi)])
    adj = np.array([[phi[1, 1], -phi[0, 1]], [-phi[1, 0], phi[0, 0]]])  # adj(phi)
    # (zI - phi)^-1 gam = (z gam - adj(phi) gam) / den, delayed one step.
    n = np.stack([np.array([0.0, gam[i], -(adj @ gam)[i]]) for i in range(2)])
    return signal.lfilter(n[0], den, ud), signal.lfilter(n[1], den, ud)


def pitch_loes(t, u, alpha_dev_deg, q_dps, vt_fps: float, guess: Mode | None = None,
               inv_t_theta2: float | None = None) -> PitchLoes:
    """Fit the pitch LOES (module docstring) to alpha and q deviations.

    ``u`` is the input deviation the equivalent system is referred to: the
    pilot's command for the augmented aircraft, the surface for the bare
    airframe. With ``inv_t_theta2`` None, alpha and q are fitted jointly and
    1/T_theta2 is free (right for the bare airframe, where the short-period
    approximation holds). Given ``inv_t_theta2`` (the airframe's value), only
    q is fitted, with 1/T_theta2 held: the usual equivalent-system practice
    for an augmented aircraft, whose FCS adds slow poles and zeros that a free
    1/T_theta2 and alpha would otherwise absorb.
    """
    sa = max(np.std(alpha_dev_deg), 1e-9)
    sq = max(np.std(q_dps), 1e-9)
    dt = t[1] - t[0]
    fixed = inv_t_theta2 is not None

    def unpack(x):
        return (x[0], inv_t_theta2, *x[1:]) if fixed else tuple(x)

    def model(x):
        k, inv_t2, w, z, tau = unpack(x)
        ud = np.interp(t - tau, t, u, left=0.0)
        x1, x2 = _second_order_states(w, z, dt, ud)
        return k * x1, k * (x2 + inv_t2 * x1)

    def resid(x):
        a, q = model(x)
        if fixed:
            return (q - q_dps) / sq
        return np.concatenate([(a - alpha_dev_deg) / sa, (q - q_dps) / sq])

    w0 = guess.omega_rad_s if guess else 3.0
    z0 = min(max(guess.zeta, 0.1), 1.5) if guess else 0.6
    starts = [inv_t_theta2] if fixed else [0.5, 1.5]
    best = None
    for inv_t2_0 in starts:
        # Gain guess: least-squares scale of a unit-gain model.
        _, q1 = model([1.0, w0, z0, 0.02] if fixed else [1.0, inv_t2_0, w0, z0, 0.02])
        k0 = float(q1 @ q_dps / max(q1 @ q1, 1e-12))
        x0 = [k0, w0, z0, 0.02] if fixed else [k0, inv_t2_0, w0, z0, 0.02]
        lo = [-np.inf, 0.2, 0.02, 0.0] if fixed else [-np.inf, 0.01, 0.2, 0.02, 0.0]
        hi = [np.inf, 30.0, 4.0, 0.4] if fixed else [np.inf, 10.0, 30.0, 4.0, 0.4]
        r = optimize.least_squares(resid, x0, bounds=(lo, hi), x_scale="jac", max_nfev=300)
        if best is None or r.cost < best.cost:
            best = r
    k, inv_t2, w, z, tau = unpack(best.x)
    rms = math.sqrt(np.mean(best.fun**2))
    n_alpha = vt_fps * inv_t2 / G_FPS2
    return PitchLoes(Mode(w, z), k, inv_t2, tau, n_alpha, w * w / n_alpha, rms)


def roll_fit(t, u, p_dps, phi_deg, t_fit_s: float = 3.0) -> RollFit:
    """First-order roll-mode fit (with delay) over the first t_fit_s after the step."""
    t0 = t[np.argmax(np.abs(u) > 0)]
    m = (t >= t0) & (t <= t0 + t_fit_s)
    tt, uu, pp = t[m] - t0, u[m], p_dps[m]
    amp = uu[-1]

    def model(x):
        kp, tr, tau = x
        return np.where(tt > tau, kp * amp * (1.0 - np.exp(-(tt - tau) / tr)), 0.0)

    sp = max(np.std(pp), 1e-9)
    r = optimize.least_squares(lambda x: (model(x) - pp) / sp, [pp[-1] / amp, 0.5, 0.02],
                               bounds=([-np.inf, 0.02, 0.0], [np.inf, 10.0, 0.5]))
    kp, tr, tau = r.x
    bank = np.abs(np.degrees(np.unwrap(np.radians(phi_deg))) - phi_deg[0])
    hit = np.nonzero(bank >= 30.0)[0]
    t30 = float(t[hit[0]] - t0) if len(hit) else math.inf
    return RollFit(tr, kp, tau, t30, math.sqrt(np.mean(r.fun**2)))


def phugoid_fit(t, theta_deg, t_start_s: float) -> Mode | None:
    """Damped-sinusoid fit of theta after t_start_s; None if not oscillatory."""
    m = t >= t_start_s
    tt, y = t[m] - t_start_s, theta_deg[m]
    y = y - y.mean()
    # Initial frequency from zero crossings.
    zc = np.nonzero(np.diff(np.sign(y)))[0]
    if len(zc) < 3:
        return None
    wd0 = math.pi / np.mean(np.diff(tt[zc]))
    amp0 = np.max(np.abs(y))

    def model(x):
        a, sig, wd, ph, c = x
        return c + a * np.exp(-sig * tt) * np.cos(wd * tt + ph)

    best = None
    for ph0 in (0.0, math.pi / 2, math.pi, -math.pi / 2):
        r = optimize.least_squares(lambda x: model(x) - y, [amp0, 0.01, wd0, ph0, 0.0],
                                   bounds=([0, -0.5, 0.2 * wd0, -4 * math.pi, -np.inf],
                                           [np.inf, 0.5, 5 * wd0, 4 * math.pi, np.inf]))
        if best is None or r.cost < best.cost:
            best = r
    _, sig, wd, _, _ = best.x
    w = math.hypot(sig, wd)
    return Mode(w, sig / w)


def full_aft_pull(name: str, ktas: float, alt_ft: float, fcs_on: bool = True, t_s: float = 6.0,
                  throttle: float | None = 2.0) -> dict:
    """Full aft stick held from trim for t_s (throttle set to ``throttle`` first, None = as
    trimmed; 2.0 is the f18's full afterburner). Returns the :func:`simulate` record; its
    ``nz_g.max()`` and ``alpha_deg.max()`` are the load factor and alpha the aircraft reaches."""
    f = trimmed(name, ktas, alt_ft, fcs_on)
    if throttle is not None:
        for i in range(f.n_engines):
            f[f"fcs/throttle-cmd-norm[{i}]"] = throttle
    return simulate(f, STICK_PITCH, step(-1.0 - f[STICK_PITCH], 0.0), t_s)


def steady_load_factor_per_stick(resp: dict, t0_s: float, window_s=(3.0, 5.0)) -> float:
    """Change of load factor per unit of (pull) stick, averaged over a window
    after the step at t0_s: dn_z / du [g per normalised stick]."""
    t = resp["t_s"]
    m = (t >= t0_s + window_s[0]) & (t <= t0_s + window_s[1])
    du = resp["u"][m].mean()
    return float((resp["nz_g"][m].mean() - resp["nz_g"][0]) / du)


# --------------------------------------------------------------------------
# MIL-F-8785C checks.

def short_period_level1_cat_a(mode: Mode, n_per_alpha_g_rad: float) -> dict:
    """Category A, Level 1: damping 0.35-1.30, CAP 0.28-3.6, omega_sp >= 1 rad/s."""
    cap = mode.omega_rad_s**2 / n_per_alpha_g_rad
    checks = {
        "zeta": SP_ZETA_CAT_A[0] <= mode.zeta <= SP_ZETA_CAT_A[1],
        "cap": CAP_CAT_A[0] <= cap <= CAP_CAT_A[1],
        "omega_min": mode.omega_rad_s >= SP_OMEGA_MIN_CAT_A_RAD_S,
    }
    return {"cap": cap, **checks, "level1": all(checks.values())}


EQUIV_DELAY_MAX_L1_S = 0.10  # 3.5.3, Level 1 equivalent time delay

# The input the pitch LOES is referred to. With the FCS: the pilot's command
# after the stick shaping where the aircraft has one (the f18 shapes pull and
# push differently, so the stick itself is not a linear input); bare: the
# pitch surface.
PITCH_FIT_INPUT_FCS = {"f18": "fcs/pitch-cstar-cmd-g"}
PITCH_FIT_INPUT_BARE = "fcs/elevator-pos-deg"

STICK_PITCH = "fcs/elevator-cmd-norm"
STICK_ROLL = "fcs/aileron-cmd-norm"


def _pitch_doublet_fit(name, ktas, alt_ft, fcs_on, amp, lin):
    """Stick doublet from trim; returns (response, fit input, joint alpha/q LOES)."""
    f = trimmed(name, ktas, alt_ft, fcs_on)
    fit_in = PITCH_FIT_INPUT_FCS.get(name) if fcs_on else PITCH_FIT_INPUT_BARE
    extra = (fit_in,) if fit_in else ()
    r = simulate(f, STICK_PITCH, doublet(amp, 0.5, 0.5), 6.0, extra)
    # The recorded input at sample i + 1 is what acted over step i.
    u = r["u"] if not fit_in else np.r_[r[fit_in][1:] - r[fit_in][0], 0.0]
    loes = pitch_loes(r["t_s"], u, r["alpha_deg"] - r["alpha_deg"][0], r["q_dps"],
                      r["vt_fps"][0], guess=lin.short_period if lin else None)
    return r, u, loes


def measure(name: str, ktas: float, alt_ft: float, fcs_on: bool, *, pitch_amp: float = 0.05,
            roll_amp: float = 0.2, pull_amp: float = 0.05, phugoid_s: float = 300.0) -> dict:
    """Every flying-qualities measurement at one condition, FCS in or out.

    Returns numbers (``trim``, ``linear`` for the bare airframe, ``loes``,
    ``level1``, ``phugoid``, ``roll``, ``n_per_pull_g``, ``n_max_g`` and
    ``alpha_max_deg`` at full aft stick) and the time responses behind them
    (``doublet``, ``phugoid_resp``, ``roll_resp``, ``pull_resp``,
    ``full_aft_resp``) for plotting.
    """
    out: dict = {"aircraft": name, "ktas": ktas, "alt_ft": alt_ft, "fcs_on": fcs_on}
    f = trimmed(name, ktas, alt_ft, fcs_on)
    out["trim"] = f.state(ktas, alt_ft, 0.0).to_dict()
    lin = linear_modes(f) if not fcs_on else None
    out["linear"] = lin
    # Pitch doublet -> LOES. The bare airframe's fit (free 1/T_theta2) is
    # needed for the augmented one, which holds 1/T_theta2 at that value.
    bare = _pitch_doublet_fit(name, ktas, alt_ft, False, pitch_amp, lin)
    if fcs_on:
        r, u, joint = _pitch_doublet_fit(name, ktas, alt_ft, True, pitch_amp, None)
        loes = pitch_loes(r["t_s"], u, r["alpha_deg"] - r["alpha_deg"][0], r["q_dps"],
                          r["vt_fps"][0], guess=joint.mode,
                          inv_t_theta2=bare[2].inv_t_theta2_per_s)
        out["loes_joint"] = joint
    else:
        r, u, loes = bare
        out["loes_joint"] = loes
    out["doublet"], out["doublet_fit_input"], out["loes"] = r, u, loes
    chk = short_period_level1_cat_a(loes.mode, loes.n_per_alpha_g_rad)
    chk["delay"] = loes.tau_s <= EQUIV_DELAY_MAX_L1_S
    chk["level1"] = chk["level1"] and chk["delay"]
    out["level1"] = chk
    # Phugoid: a 2 s pull pulse, then hands off.
    f = trimmed(name, ktas, alt_ft, fcs_on)
    rp = simulate(f, STICK_PITCH, pulse(-pitch_amp, 1.0, 2.0), phugoid_s)
    out["phugoid_resp"] = rp
    out["phugoid"] = phugoid_fit(rp["t_s"], rp["theta_deg"], t_start_s=20.0)
    # Roll: lateral-stick step.
    f = trimmed(name, ktas, alt_ft, fcs_on)
    rr = simulate(f, STICK_ROLL, step(roll_amp, 0.5), 4.0)
    out["roll_resp"] = rr
    out["roll"] = roll_fit(rr["t_s"], rr["u"], rr["p_dps"], rr["phi_deg"])
    # Steady load factor per stick: a pull step.
    f = trimmed(name, ktas, alt_ft, fcs_on)
    rn = simulate(f, STICK_PITCH, step(-pull_amp, 0.5), 6.0)
    out["pull_resp"] = rn
    out["n_per_pull_g"] = -steady_load_factor_per_stick(rn, 0.5)
    # Maximum load factor: full aft stick held, full afterburner.
    ra = full_aft_pull(name, ktas, alt_ft, fcs_on)
    out["full_aft_resp"] = ra
    out["n_max_g"], out["alpha_max_deg"] = float(ra["nz_g"].max()), float(ra["alpha_deg"].max())
    return out
