"""Acceleration-feedback gain design by root locus (thesis Section 4.2, App. B ClassicalPI.m).

The open loop of eq. 4.6, from aircraft a_z to the filtered accelerometer, is

    L(s) = [HP filter] [integrators] [scaling, unit conversions] [H_xy(s)] [LP filter]

which for the thesis's own numbers (eq. 4.7, ClassicalPI.m) is

    L(s) = 0.15 s/(0.15 s + 1) * 1/s^2 * K1 K2 K3 K4 K5 * 6500 s/(s^4 + 99 s^3 + 6500 s^2 + 200500 s + 4101000)
           * 1/(0.333 s + 1),     K1..K5 = 0.1/50, -180/(12 pi), -0.04, 2, 32.174.

Exact pole-zero pairs are cancelled (``control.minreal``: the two integrators
against the zeros of the high-pass and of H_xy) and the loop is divided by its
final value (eq. 4.8, lim s->0 of L(s)) so that it has unit DC gain (eq. 4.9).
P control: the gain at which the locus of 1 + K L(s) = 0 crosses the ray of
damping ratio zeta. PI control (eq. 4.10, Stevens & Lewis): the same on the
locus of (s - z)/s * L(s) for the compensator zero z, then K_I = -z K_P.

For a configuration the loop is the one the core runs (docs/cueing-frame-spec.md,
steps 3-15) per unit KP:

    L(s) = Sc1 g Sc2 * tau s/(tau s + 1) * (-R2D/XMP) * 1/s^2 * (V/deg) * G_plant(s) * (-g/V) * LPBF/(s + LPBF)

with G_plant the plant's in-band model, pitch command volts -> accelerometer
volts (``design_plant_tf``: the identified H_id of eq. 3.4 for the rigid beam and
the identified plant, as the thesis designed; an lti plant itself). When its
final value is finite and nonzero the design is done on L/L(0) as in the thesis
and the configuration's gains are K/L(0); when a zero at the origin remains (a
plant whose s^2 cancels both integrators and leaves the high-pass zero: the
rigid beam's own loop, an lti fit with two origin zeros) there is no final
value to normalise by and the design is done on L itself. ``plant_poles`` then
closes the configured plant's own full loop at the designed gain, with the
core's neutral return of the position integrators (options.neutral_return_rad_s,
0.15 rad/s: below the band, like the plants' low-frequency behaviour).

python-control (the field's library, with MATLAB's tf/minreal/feedback/rlocus
semantics) builds the loops, cancels the pairs and closes them; the gain at a
given damping is solved exactly rather than picked with the mouse (rlocfind):
on the ray s = r (-zeta + j sqrt(1 - zeta^2)) the gain K = -D(s)/N(s) is real
where Im(D(s) conj N(s)) = 0, a real polynomial in r.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cueing.constants import G_FPS2, RAD2DEG
from flightsim.errors import FlightsimError

THESIS_ZETA = 0.707  # Sec. 4.2.4: "a damping ratio of 0.707"
THESIS_PI_ZERO = -3.1  # Sec. 4.2.4: "A compensator zero at s = -3.1 yielded the best response"
THESIS_PI_ZEROS = (-10.0, -2.0)  # the iterations before it (Figs. 4.8, 4.9)
SINE_HZ = (0.2, 0.75)  # Figs. 4.11, 4.12
STEP_T_S = 5.0  # ClassicalPI.m: T = 0:0.01:5
SINE_T_S = 12.0  # ClassicalPI.m: T2 = 0:0.01:12
T_STEP_S = 0.01
MINREAL_TOL = 1e-6  # relative distance at which a pole and a zero count as one exact pair
RAY_IM_TOL = 1e-7  # relative imaginary part below which a root r of the ray polynomial is real

# ClassicalPI.m, as printed
THESIS_K = (0.1 / 50.0, -RAD2DEG / 12.0, -0.04, 2.0, G_FPS2)
THESIS_HP = ([0.15, 0.0], [0.15, 1.0])
THESIS_HXY = ([6500.0, 0.0], [1.0, 99.0, 6500.0, 200500.0, 4101000.0])
THESIS_LP = ([1.0], [0.333, 1.0])


def _control():
    """python-control, imported on first use (it costs ~0.5 s; the CLI starts without it)."""
    import control

    return control


@dataclasses.dataclass(frozen=True)
class Loop:
    """The open loop: ``raw`` as assembled, ``reduced`` after cancelling exact pairs, ``normalised`` (eq. 4.9)."""

    raw: object
    reduced: object
    normalised: object
    final_value: float  # lim s->0 of reduced (eq. 4.8); 0 when a zero at the origin remains
    normalisation: str  # "final value" or "none (...)"
    source: str
    plant_model: str = "H_xy of App. B tf4, as printed"  # the plant model the loop is built on
    plant_tf: tuple | None = None  # its (num, den), pitch command volts -> accelerometer volts


def thesis_loop() -> Loop:
    """ClassicalPI.m's tftot, its cancellations and its final-value normalisation."""
    ct = _control()
    k1, k2, k3, k4, k5 = THESIS_K
    integ = ct.tf([1.0], [1.0, 0.0])
    raw = (k1 * ct.tf(*THESIS_HP) * k2 * integ * integ * k3 * ct.tf(*THESIS_HXY) * ct.tf(*THESIS_LP) * k4 * k5)
    loop = _normalise(raw, "thesis (App. B ClassicalPI.m, eq. 4.7)")
    return dataclasses.replace(loop, plant_tf=tuple(np.asarray(c, float) for c in THESIS_HXY))


def design_plant_tf(plant_cfg) -> tuple[np.ndarray, np.ndarray, str]:
    """The in-band model of the plant the design runs on: (num, den, what it is).

    The thesis designed on its identified model (eq. 3.4) of the band it measured
    (0.1-25 Hz): ``identified`` and ``rigid-beam`` design on that model, H_id
    calibrated to this plant's beam at 1 Hz (``cueing.plant.build.identified_band_tf``),
    without the identified model's low-frequency extension (its second zero at the
    origin below 0.0628 rad/s) or the beam's s^2, either of which leaves the washout's
    zero at s = 0 and no final value; ``lti`` (a user's or ``sysid``'s fit) designs on
    itself.
    """
    from cueing.plant import build_plant
    from cueing.plant.build import identified_band_tf

    if plant_cfg.model == "lti":
        num, den = build_plant(plant_cfg, 1.0 / 60.0).pitch_accel_tf()
        return np.asarray(num, float), np.asarray(den, float), "the plant's own lti model"
    num, den = identified_band_tf(plant_cfg)
    return num, den, "the identified in-band model H_id (eq. 3.4, calibrated to this beam at 1 Hz)"


def config_loop(cfg, in_band: bool = True) -> Loop:
    """The core's AF loop per unit KP for ``cfg`` (a ``CueingConfig``) on its plant.

    ``in_band``: the plant enters as its in-band model (``design_plant_tf``) and the
    position integrators as the thesis's 1/s^2; else the plant as its full
    small-signal pitch command volts -> accelerometer volts (``Plant.pitch_accel_tf``)
    and the integrators as the core runs them, with the neutral return
    1/(s^2 + 2 z_r w_r s + w_r^2) when ``options.neutral_return_rad_s`` w_r > 0
    (docs/cueing-frame-spec.md, "Neutral return"): the loop at every frequency.
    Both continuous, whatever the frame time.
    """
    ct = _control()
    from cueing.constants import R2D
    from cueing.plant import build_plant

    if in_band:
        num, den, what = design_plant_tf(cfg.plant)
    else:
        num, den = build_plant(cfg.plant, 1.0 / 60.0).pitch_accel_tf()
        what = "the plant's own model"
    h, lim, acc = cfg.heave, cfg.limits, cfg.accel
    gain = h.sc1 * G_FPS2 * h.sc2 * (-R2D / lim.xmp_ft) * lim.pitch_v_per_deg * (-acc.g_per_v)
    if gain == 0.0:
        raise FlightsimError(f"configuration '{cfg.name}': heave.sc2 = 0 opens the feedback loop; nothing to design")
    wr, zr = cfg.options.neutral_return_rad_s, cfg.options.neutral_return_zeta
    if in_band or wr == 0.0:
        integrators = ct.tf([1.0], [1.0, 0.0, 0.0])
    else:
        integrators = ct.tf([1.0], [1.0, 2.0 * zr * wr, wr * wr])
    hp = ct.tf([h.tau_il_s, 0.0], [h.tau_il_s, 1.0])
    lp = ct.tf([h.accel_lp_rad_s], [1.0, h.accel_lp_rad_s])
    plant = ct.tf(np.asarray(num, float), np.asarray(den, float))
    raw = gain * hp * integrators * plant * lp
    loop = _normalise(raw, f"configuration '{cfg.name}', plant '{cfg.plant.model}'")
    return dataclasses.replace(loop, plant_model=what, plant_tf=(np.asarray(num, float), np.asarray(den, float)))


def _normalise(raw, source: str) -> Loop:
    ct = _control()
    reduced = ct.minreal(raw, tol=MINREAL_TOL, verbose=False)
    num, den = tf_coeffs(reduced)
    if abs(den[-1]) <= 1e-12 * np.max(np.abs(den)):
        raise FlightsimError(f"{source}: the loop keeps a pole at the origin after cancellation, so it has no "
                             "final value (eq. 4.8); a fitted plant needs its zeros at s = 0 exactly "
                             "(flightsim sysid --origin-zeros)")
    fv = float(num[-1] / den[-1])
    if fv != 0.0 and abs(num[-1]) > 1e-12 * np.max(np.abs(num)):
        return Loop(raw, reduced, reduced / fv, fv, "final value (eq. 4.8)", source)
    return Loop(raw, reduced, reduced, 0.0, "none: a zero at the origin remains, the final value is 0", source)


def tf_coeffs(sys) -> tuple[np.ndarray, np.ndarray]:
    num = np.atleast_1d(np.squeeze(np.asarray(sys.num[0][0], float)))
    den = np.atleast_1d(np.squeeze(np.asarray(sys.den[0][0], float)))
    return np.trim_zeros(num, "f"), np.trim_zeros(den, "f")


def gains_at_damping(sys, zeta: float) -> list[tuple[float, complex]]:
    """Every K > 0 at which a root of D(s) + K N(s) lies on the ray of damping ``zeta``, ascending.

    On s = r u, u = -zeta + j sqrt(1 - zeta^2), K = -D(s)/N(s) is real exactly
    where Im(D(r u) conj(N(r u))) = 0; that polynomial in r is solved and the
    positive real roots with K > 0 kept.
    """
    num, den = tf_coeffs(sys)
    u = complex(-zeta, math.sqrt(1.0 - zeta * zeta))
    n, m = len(den) - 1, len(num) - 1
    d_r = np.array([den[i] * u ** (n - i) for i in range(n + 1)])
    n_r = np.array([num[i] * u ** (m - i) for i in range(m + 1)])
    poly = np.imag(np.polymul(d_r, np.conj(n_r)))
    poly = np.trim_zeros(poly, "f")
    out = []
    if poly.size < 2:
        return out
    for r in np.roots(poly):
        if r.real <= 0.0 or abs(r.imag) > RAY_IM_TOL * max(abs(r), 1.0):
            continue
        s = r.real * u
        k = -np.polyval(den, s) / np.polyval(num, s)
        if k.real > 0.0 and abs(k.imag) <= 1e-6 * abs(k):
            out.append((float(k.real), s))
    return sorted(out, key=lambda t: t[0])


@dataclasses.dataclass(frozen=True)
class Design:
    """P and PI designs on ``loop.normalised`` for damping ``zeta`` and PI zero ``pi_zero``."""

    loop: Loop
    zeta: float
    pi_zero: float
    kp_p: float
    kp_pi: float
    ki_pi: float
    closed_p: object
    closed_pi: object
    crossings_p: list[float]
    crossings_pi: list[float]

    @property
    def closed_loop_dc(self) -> float:
        return float(_control().dcgain(self.closed_p))

    @property
    def closed_loop_dc_pi(self) -> float:
        return float(_control().dcgain(self.closed_pi))

    def config_gains(self) -> dict:
        """The gains as the configuration's heave.kp / heave.ki_per_s (the normalisation undone)."""
        fv = self.loop.final_value or 1.0
        return {"kp_p": self.kp_p / fv, "kp_pi": self.kp_pi / fv, "ki_pi": self.ki_pi / fv}


def _pick(sys, zeta: float, what: str) -> tuple[float, list[float]]:
    ct = _control()
    crossings = gains_at_damping(sys, zeta)
    if not crossings:
        poles = ct.poles(sys)
        raise FlightsimError(
            f"{what}: the root locus never reaches damping ratio {zeta:g} for any gain K > 0 (open-loop poles "
            f"{', '.join(_pole_text(p) for p in _upper(poles))}); choose another --zeta or --pi-zero")
    k = crossings[0][0]
    cl_poles = ct.poles(ct.feedback(k * sys, 1))
    if np.any(cl_poles.real >= 0.0):
        raise FlightsimError(f"{what}: the lowest gain reaching damping {zeta:g} (K = {k:.4g}) leaves the loop "
                             f"unstable (pole {_pole_text(cl_poles[np.argmax(cl_poles.real)])})")
    return k, [c[0] for c in crossings]


def design(loop: Loop, zeta: float = THESIS_ZETA, pi_zero: float = THESIS_PI_ZERO) -> Design:
    """P gain and PI gains (compensator zero ``pi_zero`` < 0) for damping ``zeta`` on the normalised loop.

    The gain chosen is the lowest K > 0 at which a closed-loop pole reaches the
    zeta ray: the dominant pair formed by the filter poles (Fig. 4.6).
    """
    ct = _control()
    if not 0.0 < zeta < 1.0:
        raise FlightsimError(f"--zeta {zeta:g}: a damping ratio of a complex pair lies in (0, 1)")
    if not pi_zero < 0.0:
        raise FlightsimError(f"--pi-zero {pi_zero:g}: the compensator zero s = -K_I/K_P must be negative")
    ol = loop.normalised
    kp, cross_p = _pick(ol, zeta, "P control")
    comp = ct.tf([1.0, -pi_zero], [1.0, 0.0])
    kp2, cross_pi = _pick(comp * ol, zeta, f"PI control, zero at {pi_zero:g}")
    closed_p = ct.feedback(kp * ol, 1)
    closed_pi = ct.feedback(kp2 * comp * ol, 1)
    return Design(loop, zeta, pi_zero, kp, kp2, -pi_zero * kp2, closed_p, closed_pi, cross_p, cross_pi)


def plant_poles(cfg, kp: float) -> list[dict]:
    """Closed-loop poles (``pole_table``) of ``cfg``'s own plant, its full model at every frequency, in the
    continuous AF loop as the core runs it (``config_loop(in_band=False)``) at configuration gain
    ``heave.kp = kp`` (P control)."""
    ct = _control()
    return pole_table(ct.feedback(kp * config_loop(cfg, in_band=False).reduced, 1))


def _upper(poles) -> list[complex]:
    return sorted((complex(p) for p in poles if p.imag >= -1e-12), key=lambda p: abs(p))


def _pole_text(p: complex) -> str:
    return f"{p.real:.4g}" if abs(p.imag) < 1e-9 else f"{p.real:.4g} ± {abs(p.imag):.4g}j"


def pole_table(sys) -> list[dict]:
    """Closed-loop poles (one per pair) with wn (rad/s) and zeta."""
    ct = _control()
    out = []
    for p in _upper(ct.poles(sys)):
        wn = abs(p)
        out.append({"re": p.real, "im": abs(p.imag), "wn_rad_s": wn, "zeta": -p.real / wn if wn else float("nan")})
    return out


def responses(d: Design) -> dict:
    """Step (Figs. 4.7-4.10) and sine (Figs. 4.11, 4.12) responses: open loop, P and PI closed loops."""
    ct = _control()
    t = np.arange(0.0, STEP_T_S + T_STEP_S / 2, T_STEP_S)
    systems = {"open loop": d.loop.normalised, "P": d.closed_p, "PI": d.closed_pi}
    out = {"step": {"t": t}, "sine": {}}
    for name, sys in systems.items():
        out["step"][name] = np.squeeze(ct.step_response(sys, t).outputs)
    t2 = np.arange(0.0, SINE_T_S + T_STEP_S / 2, T_STEP_S)
    for f in SINE_HZ:
        u = np.sin(2.0 * np.pi * f * t2)
        row = {"t": t2, "command": u}
        for name, sys in systems.items():
            row[name] = np.squeeze(ct.forced_response(sys, t2, u).outputs)
        out["sine"][f] = row
    return out


def locus_points(sys, k_max: float, n: int = 600) -> np.ndarray:
    """Closed-loop roots of D + K N on a gain grid 0..k_max, one row per gain (``control.root_locus_map``)."""
    ct = _control()
    gains = np.concatenate([[0.0], np.geomspace(k_max * 1e-4, k_max, n)])
    return ct.root_locus_map(sys, gains=gains).loci


def plot(d: Design, file, title: str, config_units: bool = True) -> None:
    """Root loci (Figs. 4.5, 4.6 and the PI locus), step (Figs. 4.7, 4.10) and sines (Figs. 4.11, 4.12)."""
    import matplotlib.pyplot as plt

    fig = figure(d, title, config_units)
    fig.savefig(file, dpi=100, format="png")
    plt.close(fig)


def figure(d: Design, title: str, config_units: bool = True):
    """The figure ``plot`` writes (a matplotlib Figure, Agg), its gains and normalisation in a footer."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ct = _control()
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.5))
    comp = ct.tf([1.0, -d.pi_zero], [1.0, 0.0])
    for ax, sys, k, label in ((axes[0, 0], d.loop.normalised, d.kp_p, "P"),
                              (axes[0, 1], comp * d.loop.normalised, d.kp_pi, f"PI, zero at {d.pi_zero:g}")):
        loci = locus_points(sys, 20.0 * k)
        ax.plot(loci.real, loci.imag, "k-", lw=0.8)
        ol_p = ct.poles(sys)
        ol_z = ct.zeros(sys)
        ax.plot(ol_p.real, ol_p.imag, "kx", ms=7)
        if len(ol_z):
            ax.plot(ol_z.real, ol_z.imag, "ko", mfc="none", ms=7)
        cl = ct.poles(ct.feedback(k * sys, 1))
        ax.plot(cl.real, cl.imag, "rs", ms=5, label=f"K_p = {k:.3g}")
        r = np.linspace(0.0, 40.0, 2)
        ang = math.acos(d.zeta)
        for sgn in (1, -1):
            ax.plot(-r * math.cos(ang), sgn * r * math.sin(ang), color="gray", ls=":", lw=0.8)
        span = 3.0 * max(abs(p) for p in cl if abs(p) < 15.0) if np.any(np.abs(cl) < 15.0) else 15.0
        ax.set_xlim(-span, 0.3 * span)
        ax.set_ylim(-span, span)
        ax.set_title(f"root locus ({label}); dotted: ζ = {d.zeta:g}", fontsize=9)
        ax.set_xlabel("real axis (1/s)")
        ax.set_ylabel("imaginary axis (1/s)")
        ax.legend(fontsize=8, loc="upper left")
        ax.grid(True, lw=0.3)
    r = responses(d)
    ax = axes[0, 2]
    styles = {"open loop": "k-", "P": "k:", "PI": "k-."}
    for name, style in styles.items():
        ax.plot(r["step"]["t"], r["step"][name], style, label=f"{name}" if name == "open loop" else f"CL with {name}")
    ax.set_title("step response (Figs. 4.7, 4.10)", fontsize=9)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("y(t)")
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3)
    for ax, f in zip(axes[1, :2], SINE_HZ):
        row = r["sine"][f]
        ax.plot(row["t"], row["command"], "k-", lw=1.2, label="commanded")
        for name, style in (("open loop", "k:"), ("P", "k-."), ("PI", "k--")):
            ax.plot(row["t"], row[name], style, label=name if name == "open loop" else f"CL with {name}")
        ax.set_xlim(0, 4 if f > 0.5 else 12)
        ax.set_title(f"sine {f:g} Hz (Fig. 4.{11 if f < 0.5 else 12})", fontsize=9)
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=7, loc="lower left")
        ax.grid(True, lw=0.3)
    ax = axes[1, 2]
    t = r["step"]["t"]
    for z, style in zip(sorted(set(THESIS_PI_ZEROS + (d.pi_zero,))), ("k:", "k-.", "k-", "k--")):
        try:
            dz = d if z == d.pi_zero else design(d.loop, d.zeta, z)
        except FlightsimError:  # this zero reaches no zeta on this loop
            continue
        ax.plot(t, np.squeeze(ct.step_response(dz.closed_pi, t).outputs), style,
                label=f"zero {z:g}: K_p {dz.kp_pi:.3g}, K_i {dz.ki_pi:.3g}")
    ax.set_title("PI step responses by compensator zero (Figs. 4.8-4.10)", fontsize=9)
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, lw=0.3)
    g = d.config_gains()
    gains = [f"P: K_p = {d.kp_p:.4g}, closed-loop DC {d.closed_loop_dc:.3f}",
             f"PI: K_p = {d.kp_pi:.4g}, K_i = {d.ki_pi:.4g} (zero {d.pi_zero:g})"]
    if config_units:
        gains.append(f"configuration: heave.kp {g['kp_p']:.4g} (P); heave.kp {g['kp_pi']:.4g}, "
                     f"heave.ki_per_s {g['ki_pi']:.4g} (PI)")
    footer = [f"plant model: {d.loop.plant_model}; {d.loop.normalisation}; final value {d.loop.final_value:.5g}",
              "   |   ".join(gains)]
    fig.suptitle(title, fontsize=10)
    fig.text(0.01, 0.005, "\n".join(footer), fontsize=8, family="monospace", va="bottom")
    fig.tight_layout(rect=(0.0, 0.045, 1.0, 1.0))
    return fig
