"""Objective motion cueing test (OMCT) of a configuration and its plant.

The OMCT (Hosman & Advani; ICAO Doc 9625, 4th edition) drives the complete
motion system, cueing algorithm and platform, with one sine at a time at
twelve frequencies, five per decade from 0.1 to 15.85 rad/s, and reports gain
and phase of the simulator's response against the aircraft motion that sine
stands for. This 3-DOF beam (pitch, roll, yaw) with its cueing inputs a_x,
a_y, a_z, p admits four of the OMCT's tests (``TESTS``): heave (a_z -> cab
specific force), roll (p -> cab roll), and the tilt-coordination paths surge
-> pitch and sway -> roll, the tilt expressed as the specific force it gives
the pilot. The base has no pitch-rate or yaw-rate input, so the pitch and yaw
tests do not apply.

Measurement: the configuration and plant run closed loop at 60 Hz
(``flightsim.replay.run_configs``) on trimmed level flight plus the sine,
which starts at ``SINE_START_S`` (after the accelerometer calibration); after
the transient (``settle_s``) the input and the response are each fitted over
whole periods by least squares with a cos wt + b sin wt + c + d t (a
single-frequency Fourier coefficient), and H = Y/U from the two fitted phasors.
The sensor runs without noise, drift or quantisation: the test measures the
linear response (the amplitudes keep every axis off its limits).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cueing.config import CueingConfig
from cueing.constants import D2R, G_FPS2
from flightsim.fidelity.metrics import OMEGA_1RAD_S

OMCT_FREQUENCIES_RAD_S = tuple(10.0 ** (k / 5.0) for k in range(-5, 7))
"""0.100, 0.158, 0.251, 0.398, 0.631, 1.000, 1.585, 2.512, 3.981, 6.310, 10.00, 15.85 rad/s."""

DT_S = 1.0 / 60.0  # the listing's frame rate
SINE_START_S = 3.0  # after the accelerometer calibration (frame 85, 1.4 s)
FADE_PERIODS = 2
"""The sine fades in over two periods (raised cosine): an abrupt start leaves the
pitch and yaw double integrators a velocity offset, a ramp into the stops."""
SETTLE_MIN_S = 30.0  # five of the slowest time constants the presets use (tau_LP 5 s, tau_IL up to 6 s)
SETTLE_PERIODS = 2
MEASURE_MIN_S = 20.0
MEASURE_PERIODS = 2

ACCEL_AMPLITUDE_FPS2 = 0.01 * G_FPS2
"""Translational input amplitude (0.01 g) at and above ``OMEGA_CORNER_RAD_S``: small, because the
cab's gravity projection g(1 - cos theta) about any pitch offset theta_0 adds g theta_0 theta to the
heave response, an error that grows with the amplitude and as 1/w^2."""
OMEGA_CORNER_RAD_S = 1.0
"""Below it the heave and sway amplitudes fall as w^2 (a constant 0.32 ft displacement): the
double-integrated pitch and yaw washouts would otherwise drive the cab into its stops."""
ROLL_AMPLITUDE_DEG = 1.0
"""Aircraft roll-angle amplitude of the roll test (the roll-rate input is w times it)."""


@dataclass(frozen=True)
class OmctTest:
    """One OMCT test: the aircraft input it drives, the cab response it reads, and what H compares."""

    name: str
    channel: str  # the aircraft input column driven by the sine
    title: str
    response: str  # what the gain compares
    gain_label: str  # the gain as a ratio, with the units of its two amplitudes


TESTS = (
    OmctTest("heave", "az_fps2", "heave: a_z -> cab specific force",
             "cab a_z increment over aircraft a_z increment (az_cab_fps2 + g over az_fps2 + g)",
             "cab / aircraft a_z (ft/s² per ft/s²)"),
    OmctTest("roll", "p_dps", "roll: p -> cab roll",
             "cab roll angle over aircraft roll angle (phi_meas_deg over the integral of p_dps)",
             "cab / aircraft roll angle φ (deg per deg)"),
    OmctTest("surge_pitch", "ax_fps2", "surge -> pitch (tilt coordination)",
             "tilt specific force g sin(theta_meas) over aircraft a_x",
             "tilt force / aircraft a_x (ft/s² per ft/s²)"),
    OmctTest("sway_roll", "ay_fps2", "sway -> roll (tilt coordination)",
             "tilt specific force -g sin(phi_meas) cos(theta_meas) over aircraft a_y (body y, right positive)",
             "tilt force / aircraft a_y (ft/s² per ft/s²)"),
)
TEST_NAMES = tuple(t.name for t in TESTS)


def input_amplitude(test: OmctTest, omega_rad_s: float) -> float:
    """The sine's amplitude in the input's unit (ft/s^2 or deg/s) at ``omega_rad_s``."""
    if test.name == "roll":
        return ROLL_AMPLITUDE_DEG * omega_rad_s
    if test.name in ("heave", "sway_roll"):
        return ACCEL_AMPLITUDE_FPS2 * min(1.0, (omega_rad_s / OMEGA_CORNER_RAD_S) ** 2)
    return ACCEL_AMPLITUDE_FPS2


def fade_s(omega_rad_s: float) -> float:
    """Length of the fade-in: two periods."""
    return FADE_PERIODS * 2.0 * math.pi / omega_rad_s


def settle_s(omega_rad_s: float) -> float:
    """Transient skipped after the fade-in, before the fit: at least 30 s and two periods."""
    return max(SETTLE_MIN_S, SETTLE_PERIODS * 2.0 * math.pi / omega_rad_s)


def measure_frames(omega_rad_s: float, dt_s: float = DT_S) -> int:
    """Frames fitted: the fewest whole periods covering 20 s, at least two."""
    period_s = 2.0 * math.pi / omega_rad_s
    periods = max(MEASURE_PERIODS, math.ceil(MEASURE_MIN_S / period_s))
    return int(round(periods * period_s / dt_s))


def phasor(y: np.ndarray, omega_rad_s: float, dt_s: float) -> complex:
    """Complex amplitude Y of y(t) ~ Re(Y e^{jwt}) + c + d t, least squares over the samples (t = k dt)."""
    t = np.arange(y.shape[0]) * dt_s
    basis = np.stack((np.cos(omega_rad_s * t), np.sin(omega_rad_s * t), np.ones_like(t), t - t.mean()), axis=1)
    (a, b, _, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(a, -b)


def quiet(cfg: CueingConfig) -> CueingConfig:
    """``cfg`` with a noiseless, drift-free, unquantised accelerometer."""
    sensor = dataclasses.replace(cfg.plant.sensor, noise_v_rms=0.0, drift_v_per_sqrt_s=0.0, adc_bits=0)
    return dataclasses.replace(cfg, plant=dataclasses.replace(cfg.plant, sensor=sensor))


def _run(cfg: CueingConfig, test: OmctTest, omega_rad_s: float, qbar_psf: float, dt_s: float):
    """Closed-loop run of one sine; returns (input signal, cab response signal) over the fitted window."""
    from cueing.layout import N_OUTPUTS, OUTPUT_NAMES
    from cueing.plant import build_plant
    from maneuvers.frames import INPUT_COLUMNS
    from flightsim.fidelity.metrics import Limits, limit_time_frac
    from flightsim.replay import FEEDBACK_OUT, run_configs

    k0 = int(round(SINE_START_S / dt_s))
    k1 = k0 + int(round((fade_s(omega_rad_s) + settle_s(omega_rad_s)) / dt_s))
    n = k1 + measure_frames(omega_rad_s, dt_s)
    t = np.arange(n) * dt_s - k0 * dt_s  # 0 where the sine starts
    fade = 0.5 * (1.0 - np.cos(math.pi * np.clip(t / fade_s(omega_rad_s), 0.0, 1.0)))
    sine = np.where(t >= 0.0, fade * input_amplitude(test, omega_rad_s) * np.sin(omega_rad_s * t), 0.0)
    aircraft = INPUT_COLUMNS[1:]  # ax, ay, az, p, qbar
    u = np.zeros((n, len(aircraft)))
    u[:, aircraft.index("az_fps2")] = -G_FPS2
    u[:, aircraft.index("qbar_psf")] = qbar_psf
    u[:, aircraft.index(test.channel)] += sine
    plant = build_plant(cfg.plant, dt_s)
    out = np.zeros((1, n, N_OUTPUTS))
    fb = np.zeros((1, n, len(FEEDBACK_OUT)))
    run_configs([cfg], dt_s, u, plant.params[None, :], plant.initial_state(), out, fb)  # u known: a preview sees it
    y = {name: fb[0, k1:, c] for c, name in enumerate(FEEDBACK_OUT)}
    cols = {name: out[0, k1:, c] for c, name in enumerate(OUTPUT_NAMES)}
    cols.update(y)
    limited = bool(limit_time_frac(cols, Limits.from_configs([cfg])) > 0.0)
    if test.name == "heave":
        resp = y["az_cab_fps2"] + G_FPS2
    elif test.name == "roll":
        resp = y["phi_meas_deg"]
    elif test.name == "surge_pitch":
        resp = G_FPS2 * np.sin(y["theta_meas_deg"] * D2R)
    else:
        resp = -G_FPS2 * np.sin(y["phi_meas_deg"] * D2R) * np.cos(y["theta_meas_deg"] * D2R)
    return sine[k1:], resp, limited


def response(cfg: CueingConfig, test: OmctTest, omega_rad_s: float, qbar_psf: float,
             dt_s: float = DT_S) -> tuple[complex, bool]:
    """H(jw) of one test at one frequency (``cfg`` run as given: see :func:`quiet`), and
    whether any axis touched a command clamp or a travel stop while it was measured."""
    u, y, limited = _run(cfg, test, omega_rad_s, qbar_psf, dt_s)
    h = phasor(y, omega_rad_s, dt_s) / phasor(u, omega_rad_s, dt_s)
    if test.name == "roll":  # aircraft roll angle = (1/jw) p
        h *= 1j * omega_rad_s
    return h, limited


def run_omct(cfg: CueingConfig, tests=TEST_NAMES, qbar_psf: float | None = None,
             frequencies=OMCT_FREQUENCIES_RAD_S) -> list[dict]:
    """Rows (test, omega_rad_s, input_amplitude, gain, gain_db, phase_deg, limited) of every test and frequency.

    ``qbar_psf`` sets the gain schedule's operating point (default its lower
    breakpoint, where the scheduled gain is highest). The sensor is made
    quiet (:func:`quiet`). A response of exactly zero (tilt coordination
    off) has gain 0 and phase nan; ``limited`` marks a run that touched a
    clamp or stop (its gain is then not the linear response).
    """
    by_name = {t.name: t for t in TESTS}
    q = cfg.schedule.qbar_lo_psf if qbar_psf is None else qbar_psf
    cfg = quiet(cfg)
    rows = []
    for name in tests:
        test = by_name[name]
        for w in frequencies:
            h, limited = response(cfg, test, w, q)
            gain = abs(h)
            rows.append({"test": name, "omega_rad_s": w, "input_amplitude": input_amplitude(test, w),
                         "gain": gain, "gain_db": 20.0 * math.log10(gain) if gain > 0.0 else float("-inf"),
                         "phase_deg": math.degrees(math.atan2(h.imag, h.real)) if gain > 0.0 else float("nan"),
                         "limited": limited})
    return rows


CSV_COLUMNS = ("test", "omega_rad_s", "input_amplitude", "gain", "gain_db", "phase_deg", "limited")


def to_csv(rows: list[dict]) -> str:
    """The rows as CSV text (full float precision)."""
    lines = [",".join(CSV_COLUMNS)]
    for r in rows:
        lines.append(",".join(str(r[c]).lower() if c in ("test", "limited") else repr(float(r[c])) for c in CSV_COLUMNS))
    return "\n".join(lines) + "\n"


def bode_compare(series: dict, file, test: str = "heave", title: str = "") -> None:
    """Gain (top) and phase (bottom) of one test for several configurations (``series``: label ->
    ``run_omct`` rows) on one pair of axes, into ``file`` (PNG); a frequency measured at a clamp or
    stop is drawn hollow (its gain is not the linear response)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matplotlib.ticker import MultipleLocator

    spec = {t.name: t for t in TESTS}[test]
    fig, (ax_g, ax_p) = plt.subplots(2, 1, figsize=(6.4, 6), sharex=True, constrained_layout=True)
    for label, rows in series.items():
        sel = [r for r in rows if r["test"] == test]
        w = np.array([r["omega_rad_s"] for r in sel])
        g = np.array([r["gain"] if r["gain"] > 0.0 else np.nan for r in sel])
        # unwrapped from the highest frequency down (a washout's lead passes +180 deg below its break)
        ph = np.degrees(np.unwrap(np.radians([r["phase_deg"] for r in sel])[::-1]))[::-1]
        lim = np.array([r["limited"] for r in sel], dtype=bool)
        (line,) = ax_g.loglog(w, g, "o-", lw=1.2, label=label)
        ax_p.semilogx(w, ph, "o-", lw=1.2, color=line.get_color())
        if lim.any():
            for ax, v in ((ax_g, g), (ax_p, ph)):
                ax.plot(w[lim], v[lim], "o", mfc="white", color=line.get_color())
    ax_g.set_title(spec.title, fontsize=10)
    ax_g.set_ylabel(f"gain: {spec.gain_label}", fontsize=8)
    ax_g.legend(fontsize=8)
    ax_p.yaxis.set_major_locator(MultipleLocator(90))
    ax_p.set_ylabel("phase (deg, unwrapped)")
    ax_p.set_xlabel("frequency (rad/s)")
    for ax in (ax_g, ax_p):
        ax.grid(True, which="both", alpha=0.3)
        ax.axvline(OMEGA_1RAD_S, color="0.5", lw=0.8, ls=":")
    if title:
        fig.suptitle(title, fontsize=9)
    try:
        fig.savefig(file, dpi=100, format="png")
    finally:
        plt.close(fig)


def bode_plot(rows: list[dict], file, title: str = "") -> None:
    """Gain (top) and phase (bottom) against frequency, one column per test, into ``file`` (PNG).

    No ICAO reference band is drawn: its boundary values were not available
    to this project (docs/metrics.md)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    names = list(dict.fromkeys(r["test"] for r in rows))
    tests = {t.name: t for t in TESTS}
    fig, axes = plt.subplots(2, len(names), figsize=(3.6 * len(names), 6), squeeze=False, sharex=True,
                             constrained_layout=True)
    for j, name in enumerate(names):
        sel = [r for r in rows if r["test"] == name]
        w = [r["omega_rad_s"] for r in sel]
        g = [r["gain"] if r["gain"] > 0.0 else np.nan for r in sel]
        ax_g, ax_p = axes[0, j], axes[1, j]
        ax_g.loglog(w, g, "o-", lw=1.2)
        ax_p.semilogx(w, [r["phase_deg"] for r in sel], "o-", lw=1.2)
        ax_g.set_title(tests[name].title, fontsize=9)
        ax_g.set_ylabel(f"gain: {tests[name].gain_label}", fontsize=8)
        # labels at 1, 2, 5 x 10^k only, as plain numbers: within a decade matplotlib labels every minor tick
        ax_g.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax_g.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax_g.yaxis.set_minor_formatter(NullFormatter())
        ax_p.set_ylim(-180, 180)
        ax_p.set_yticks(range(-180, 181, 90))
        ax_p.set_xlabel("frequency (rad/s)")
        for ax in (ax_g, ax_p):
            ax.grid(True, which="both", alpha=0.3)
        if all(np.isnan(g)):
            ax_g.text(0.5, 0.5, "no response", transform=ax_g.transAxes, ha="center")
    axes[1, 0].set_ylabel("phase (deg)")
    fig.suptitle((title + "\n" if title else "") + "no ICAO reference band drawn (boundary values not available)",
                 fontsize=9)
    try:
        fig.savefig(file, dpi=100, format="png")
    finally:
        plt.close(fig)
