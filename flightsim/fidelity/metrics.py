"""Objective fidelity metrics of a run, one function per metric.

Every function takes signals shaped ``(n_frames,)`` or ``(n_frames, n_configs)``
(time along axis 0; a 1-D signal such as the aircraft input is shared by all
configurations) and returns a float for 1-D input or an ``(n_configs,)`` array.
Spectra and correlations use ``scipy.signal`` and ``scipy.fft`` (get_window,
bilinear/lfilter; rfft/irfft/next_fast_len for the cross-correlation of
per-configuration pairs): no hand-written transform. Two estimators are
evaluated only where they are read, for speed over thousands of
configurations: the Welch H1 at its one 1 rad/s bin, and the cross-correlation
at its +-2 s of lags (tests check both against ``scipy.signal.csd``/``welch``
and ``correlate``). Internally signals run time-last, rows = configurations;
:func:`run_metrics` copies a column it reads into time-contiguous rows only
when it is not already (a sweep's recording driver writes them so).

Signals (frame-table columns, ft/s^2, down positive, increments from 1 g):

* aircraft ``x = az_fps2 + g``; the *scaled* aircraft ``x / Sc1`` is what the
  AF loop asks the cab for (eqs. 4.2-4.5: reference ``(a_z/g + 1)/Sc1``) and what the
  thesis compared the cab with by scaling the measurement up by Sc1 (Fig. 5.4);
* cab ``y = az_cab_fps2 + g`` (the plant's truth: what the pilot feels);
* commanded ``a_zHF = azhf_fps2`` and measured ``g accel_filt_g`` (the low-passed
  accelerometer), the thesis's second comparison (Section 5.4.2, Fig. 5.6).

:func:`run_metrics` computes every column of ``METRIC_NAMES`` from a frame
table in one pass; ``docs/metrics.md`` states each definition and its source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from cueing.constants import G_FPS2, M_PER_FT
from cueing.perception import (CANAL_DEN_S, CANAL_NUM_S, CANAL_TAU_A_S, CANAL_TAU_L_S,  # noqa: F401 (public names)
                               OTOLITH_DEN_S, OTOLITH_K, OTOLITH_NUM_S, OTOLITH_TAU_A_S, OTOLITH_TAU_L_S,
                               OTOLITH_TAU_S_S)

METRIC_NAMES = (
    "corr_az", "gain_az_scaled", "lag_az_ms", "corr_cmd_meas", "meas_over_cmd", "gain_1rad", "phase_1rad_deg",
    "fidelity", "perceived_err_rms", "false_cue_frac", "limit_time_frac", "max_pitch_deg", "end_pitch_deg",
    "jerk_rms",
    # beyond the contract's fourteen
    "gain_cmd_meas", "lag_cmd_meas_ms", "coherence_1rad", "perceived_exceed_frac",
    # the cue's size, the pitch rotation and tilt the pilot feels, and the a-priori composite (docs/metrics.md)
    "az_cab_rms_mps2", "fidelity_gain_scaled", "rot_cue_exceed_frac", "tilt_false_cue_frac", "jerk_exceed_frac",
    "phase_defect", "cue_defect_score",
)
"""Result columns of :func:`run_metrics`, in order."""

FIDELITY_LEVELS = ("high", "medium", "low")

PERCEPTION_THRESHOLD_MPS2 = 0.17
"""Lowest linear-acceleration threshold the thesis quotes (Section 2.2: 0.17 to 0.28 m/s^2)."""

MAX_LAG_S = 2.0
"""Cross-correlation peaks are searched within +-2 s (the cues of interest lag by tens to hundreds of ms)."""

OMEGA_1RAD_S = 1.0
SEGMENT_PERIODS = 5
"""Welch segments hold 5 periods of 1 rad/s (31.4 s), so 1 rad/s is exactly the 5th bin."""

# Sinacori's motion-fidelity regions at 1 rad/s, as revised for translational
# cues by Schroeder (NASA/TP-1999-208766): gain (motion/aircraft) and phase
# distortion |phase| (deg). See docs/metrics.md for the provenance of these numbers.
# how the summaries of fly and replay say what gain_az_scaled is (one name for one quantity everywhere)
GAIN_CAPTION = ("gain_az_scaled: Sc1 x the least-squares gain of the cab's a_z increment on the aircraft's; "
                "1 is the cue the AF reference asks for (a_z/Sc1, Sc1 = heave.sc1, 50)")
FIDELITY_HIGH_GAIN_MIN = 0.6
FIDELITY_HIGH_PHASE_MAX_DEG = 20.0
FIDELITY_MEDIUM_GAIN_MIN = 0.3
FIDELITY_MEDIUM_PHASE_MAX_DEG = 40.0
COHERENCE_MIN = 0.5
"""Below this squared coherence at 1 rad/s the cab's 1 rad/s motion is mostly not the aircraft's: ``low``."""

PITCH_RATE_THRESHOLD_DPS = 3.6
"""Pitch-rate perception threshold of Reid & Nahon's washout study (the thesis's refs. [4-6]), as usually quoted."""

LIMIT_TOL = 1.0e-4
"""A value within this of a clamp or stop counts as at it (deg for the angles, V for the servo commands):
50 times the float32 rounding of a +-20 deg angle sent over a link (a networked base reports the -10 deg
stop as -9.9999997), far below any motion the pilot could feel. ``limit_bounds`` applies it on every path."""

COMPOSITE_WEIGHTS = {
    "false_cue_frac": 2.0, "rot_cue_exceed_frac": 2.0, "tilt_false_cue_frac": 2.0, "limit_time_frac": 2.0,
    "perceived_exceed_frac": 1.0, "jerk_exceed_frac": 1.0, "phase_defect": 1.0,
}
"""``cue_defect_score``'s weights, fixed before any rating was compared (docs/metrics.md, the protocol):
false cues (a cue in the wrong direction, or one the visual scene does not show) and the stops 2, a
scaled or missing cue, the jerk and the phase distortion 1 (Cleij et al.: false cues weigh more)."""


# ------------------------------------------------------------------ shapes


def _cols(a) -> np.ndarray:
    """``a`` time-last as (k, n_frames) float64, a view where it can be: a 1-D
    signal becomes one row, an (n_frames, n_configs) one its transpose (the
    batch drivers' (configs, frames) layout, so no copy of their output)."""
    a = np.asarray(a, dtype=np.float64)
    return a[None, :] if a.ndim == 1 else a.T


def _out(value, *signals):
    """A float when every signal was 1-D, else the (n_configs,) array."""
    value = np.asarray(value)
    if all(np.ndim(s) == 1 for s in signals):
        return value.reshape(-1)[0].item()
    return value.reshape(-1)


def _centred(a) -> np.ndarray:
    a = _cols(a)
    return a - a.mean(axis=-1, keepdims=True)


# ------------------------------------------------------------------ comparisons


def _moments(xc: np.ndarray, yc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S_xy, S_xx, S_yy) of mean-removed rows; a single row of x against every row of y is a matrix-vector product."""
    sxy = yc @ xc[0] if xc.shape[0] == 1 else np.einsum("ij,ij->i", xc, yc)
    return sxy, np.einsum("ij,ij->i", xc, xc), np.einsum("ij,ij->i", yc, yc)


def _ratio(num, den) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / den


def correlation(x, y):
    """Pearson correlation of y with x: r = S_xy / sqrt(S_xx S_yy), S the sums of
    products of the mean-removed signals (nan when either is constant).

    Source: the thesis compares the pairs by eye (Section 5.4.2); r is the
    standard measure of how well one follows the other's shape."""
    sxy, sxx, syy = _moments(_centred(x), _centred(y))
    return _out(_ratio(sxy, np.sqrt(sxx * syy)), x, y)


def regression_gain(x, y):
    """Least-squares gain of y on x: k = S_xy / S_xx (minimises sum (y - k x - c)^2).

    1 when y is x to scale; the thesis's "two to four times less" (Section
    5.4.2) is a gain of 0.25 to 0.5 of the measured on the commanded."""
    sxy, sxx, _ = _moments(_centred(x), _centred(y))
    return _out(_ratio(sxy, sxx), x, y)


def _peak_candidates(xc: np.ndarray, yc: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Every lag l within +-m (an (L,) array) and c[i, m + l] = sum_t x[i, t] y[i, t + l] (y zero
    outside) of mean-removed rows; a single row of x pairs with every row of y.

    One shared x (the aircraft input against every configuration): one matrix
    product with a Toeplitz matrix of x (BLAS; cheaper than two transforms per
    row at +-2 s of lags). Per-row pairs: the product of their transforms,
    ``scipy.fft.rfft`` of length ``next_fast_len(n + m)`` (no circular wrap
    within +-m), inverted with ``irfft``; the cross-correlation theorem."""
    from scipy import fft

    n = xc.shape[-1]
    lags = np.arange(-m, m + 1)
    if xc.shape[0] == 1:
        xp = np.concatenate((np.zeros(m), xc[0], np.zeros(m)))
        windows = np.lib.stride_tricks.sliding_window_view(xp, 2 * m + 1)  # [t, m - l] = x[t - l]
        return lags, (yc @ np.ascontiguousarray(windows))[:, ::-1]
    size = fft.next_fast_len(n + m, real=True)
    spec = fft.rfft(yc, size, axis=-1)
    spec *= np.conj(fft.rfft(xc, size, axis=-1))
    r = fft.irfft(spec, size, axis=-1)  # r[l mod size] = c(l)
    return lags, np.concatenate((r[:, size - m:], r[:, :m + 1]), axis=-1)


def lag_ms(x, y, dt_s: float, max_lag_s: float = MAX_LAG_S):
    """Lag of y behind x (ms): the lag l of the largest cross-correlation
    c(l) = sum_n x[n] y[n + l] (mean-removed) within +-max_lag_s, refined by a
    parabola through c at the peak and its two neighbours (sub-frame).

    Positive when y follows x. Source: cross-correlation time-delay estimate
    (Knapp & Carter 1976, the unweighted case). nan for a constant signal, and
    nan when the largest correlation lies on the search bound: no delay within
    +-max_lag_s (a washed-out cue against a low-frequency input often has none),
    which reporting the bound itself would hide.
    """
    return _out(_lag_ms(_centred(x), _centred(y), dt_s, max_lag_s), x, y)


def _lag_ms(xc: np.ndarray, yc: np.ndarray, dt_s: float, max_lag_s: float = MAX_LAG_S) -> np.ndarray:
    """:func:`lag_ms` of mean-removed rows."""
    m = max(1, min(int(round(max_lag_s / dt_s)), xc.shape[-1] - 1))
    lags, c = _peak_candidates(xc, yc, m)
    k = np.argmax(c, axis=-1)
    rows = np.arange(c.shape[0])
    k_in = np.clip(k, 1, c.shape[-1] - 2)
    c0, c1, c2 = c[rows, k_in - 1], c[rows, k_in], c[rows, k_in + 1]
    den = c0 - 2.0 * c1 + c2
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where((k == k_in) & (den < 0.0), 0.5 * (c0 - c2) / den, 0.0)
    lag = (lags[k] + frac) * dt_s * 1000.0
    flat = np.einsum("ij,ij->i", xc, xc) * np.einsum("ij,ij->i", yc, yc) == 0.0
    on_bound = (k == 0) | (k == c.shape[-1] - 1)
    return np.where(flat | on_bound, np.nan, lag)


def rms_ratio(num, den):
    """RMS of ``num`` over RMS of ``den``, both mean-removed: sqrt(S_nn / S_dd).

    ``meas_over_cmd`` with num = measured g a_accelLF, den = commanded a_zHF:
    the thesis's observation that the measured acceleration was typically two
    to four times less than the commanded (Section 5.4.2) is 0.25 to 0.5."""
    _, snn, sdd = _moments(_centred(den), _centred(num))
    return _out(np.sqrt(_ratio(sdd, snn)), num, den)


def _segment_spectrum(a: np.ndarray, nperseg: int, kernel: np.ndarray) -> np.ndarray:
    """One Fourier coefficient of each Welch segment (50 % overlap) of the rows of ``a``: (rows, segments)."""
    hop = nperseg - nperseg // 2
    segs = np.lib.stride_tricks.sliding_window_view(a, nperseg, axis=-1)[:, ::hop]
    re_im = segs @ kernel
    return re_im[..., 0] + 1j * re_im[..., 1]


def frequency_response(x, y, dt_s: float, omega_rad_s: float = OMEGA_1RAD_S):
    """H1 estimate of the response of y to x at ``omega_rad_s``: (gain, phase_deg, coherence).

    Welch averages over Hann-windowed segments of ``SEGMENT_PERIODS`` periods
    (50 % overlap), so the frequency is the DFT bin k = SEGMENT_PERIODS:
    P_xy = mean_s conj(X_s) Y_s, P_xx = mean_s |X_s|^2, P_yy = mean_s |Y_s|^2,
    H1 = P_xy / P_xx, gamma^2 = |P_xy|^2 / (P_xx P_yy); the phase is that of y
    relative to x, positive for a lead. Source: Bendat & Piersol, Random Data,
    the H1 estimator. These are ``scipy.signal.csd``/``welch`` (Hann window
    from ``scipy.signal.get_window``) evaluated at that one bin: the full
    spectra would cost 900 bins of work to keep one (a test checks the
    two agree). nan when the run is shorter than one period.
    """
    from scipy import signal

    period = 2.0 * math.pi / (omega_rad_s * dt_s)  # frames
    xx, yy = _cols(x), _cols(y)
    periods = min(SEGMENT_PERIODS, int(xx.shape[-1] // period))
    if periods < 1:
        nan = np.full(max(xx.shape[0], yy.shape[0]), np.nan)
        return _out(nan, x, y), _out(nan, x, y), _out(nan, x, y)
    nperseg = int(round(periods * period))
    phase = -2.0 * math.pi * periods * np.arange(nperseg) / nperseg
    kernel = signal.get_window("hann", nperseg)[:, None] * np.stack((np.cos(phase), np.sin(phase)), axis=1)
    xs, ys = _segment_spectrum(xx, nperseg, kernel), _segment_spectrum(yy, nperseg, kernel)
    pxy = (np.conj(xs) * ys).mean(axis=-1)
    pxx = (np.abs(xs) ** 2).mean(axis=-1)
    pyy = (np.abs(ys) ** 2).mean(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = pxy / pxx
        coh = np.abs(pxy) ** 2 / (pxx * pyy)
    gain, phase_deg = np.abs(h), np.degrees(np.angle(h))
    return _out(gain, x, y), _out(phase_deg, x, y), _out(coh, x, y)


def fidelity_region(gain, phase_deg, coherence=None):
    """Sinacori region, as revised by Schroeder (NASA/TP-1999-208766), of a motion
    gain and phase at 1 rad/s (``run_metrics`` gives it the gain scaled by Sc1,
    ``fidelity_gain_scaled``): ``high`` when g >= 0.6 and |phase| <= 20 deg,
    ``medium`` when g >= 0.3 and |phase| <= 40 deg, else ``low``.

    A gain above 1 (more motion than the aircraft) counts as its inverse 1/g
    (our extension: the criterion is drawn for 0 <= g <= 1). With ``coherence``,
    a squared coherence below ``COHERENCE_MIN`` is ``low`` (our rule: the estimate
    then describes little of the cab's motion). Returns a str, or an array of str.
    """
    g = np.asarray(gain, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(g > 1.0, 1.0 / g, g)
    ph = np.abs(np.asarray(phase_deg, dtype=np.float64))
    high = (g >= FIDELITY_HIGH_GAIN_MIN) & (ph <= FIDELITY_HIGH_PHASE_MAX_DEG)
    medium = (g >= FIDELITY_MEDIUM_GAIN_MIN) & (ph <= FIDELITY_MEDIUM_PHASE_MAX_DEG)
    if coherence is not None:
        ok = np.asarray(coherence, dtype=np.float64) >= COHERENCE_MIN
        high, medium = high & ok, medium & ok
    level = np.where(high, "high", np.where(medium, "medium", "low"))
    return level.item() if level.ndim == 0 else level


# ------------------------------------------------------------------ perception


def otolith_filter(dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a), a[0] = 1, of :func:`otolith`'s filter at frame time ``dt_s`` (``scipy.signal.bilinear``)."""
    from scipy import signal

    b, a = signal.bilinear(OTOLITH_NUM_S, OTOLITH_DEN_S, fs=1.0 / dt_s)
    return b / a[0], a / a[0]


def otolith(f, dt_s: float) -> np.ndarray:
    """Perceived specific force: Young & Meiry's otolith model (1968),

        H(s) = K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1)),
        K = 0.4, tau_a = 13.2 s, tau_L = 5.33 s, tau_s = 0.66 s,

    whose gain is 0.4 at DC and close to K tau_a / tau_L = 0.99 over 0.3 to
    1.5 rad/s, so its output reads as specific force there. Tustin-discretised
    (``scipy.signal.bilinear``), ``lfilter`` along time, started in steady
    state on the first sample. Returns the perceived signal, shaped like ``f``.
    """
    from scipy import signal

    b, a = otolith_filter(dt_s)
    ff = _cols(f)
    zi = signal.lfilter_zi(b, a)[None, :] * ff[:, :1]
    out, _ = signal.lfilter(b, a, ff, axis=-1, zi=zi)
    return out[0] if np.ndim(f) == 1 else out.T


def _perceived_error(f_aircraft_mps2, f_cab_mps2, dt_s: float) -> np.ndarray:
    """H_oto(f_aircraft) - H_oto(f_cab), time-last; the model is linear, so filtered once as H_oto(f_a - f_c)."""
    return _cols(otolith((_cols(f_aircraft_mps2) - _cols(f_cab_mps2)).T, dt_s))


def _rms(e: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", e, e) / e.shape[-1])


def _share_above(a: np.ndarray, threshold: float) -> np.ndarray:
    """Share of each row's frames with a > threshold."""
    return np.count_nonzero(a > threshold, axis=-1) / a.shape[-1]


def perceived_error_rms(f_aircraft_mps2, f_cab_mps2, dt_s: float):
    """RMS of the perceived-motion error e = H_oto(f_aircraft) - H_oto(f_cab) (m/s^2),
    H_oto the otolith model of :func:`otolith`, on the absolute specific forces
    the pilot would feel in flight and feels in the cab."""
    e = _perceived_error(f_aircraft_mps2, f_cab_mps2, dt_s)
    return _out(_rms(e), f_aircraft_mps2, f_cab_mps2)


def perceived_exceed_frac(f_aircraft_mps2, f_cab_mps2, dt_s: float,
                          threshold_mps2: float = PERCEPTION_THRESHOLD_MPS2):
    """Share of frames with |H_oto(f_aircraft) - H_oto(f_cab)| above the
    perception threshold (0.17 m/s^2, thesis Section 2.2)."""
    e = _perceived_error(f_aircraft_mps2, f_cab_mps2, dt_s)
    return _out(_share_above(np.abs(e), threshold_mps2), f_aircraft_mps2, f_cab_mps2)


def false_cue_frac(f_aircraft_mps2, f_cab_mps2, threshold_mps2: float = PERCEPTION_THRESHOLD_MPS2):
    """Share of frames in which cab and aircraft specific-force increments have
    opposite signs with both beyond the perception threshold:
    mean over frames of [f_a > th and f_c < -th] or [f_a < -th and f_c > th].

    Computed as the share of s f_c > th with s = -1 where f_a > th, +1 where
    f_a < -th, 0 elsewhere (exactly the same frames: a product by +-1 or 0 is exact)."""
    a, c = _cols(f_aircraft_mps2), _cols(f_cab_mps2)
    s = np.where(a > threshold_mps2, -1.0, np.where(a < -threshold_mps2, 1.0, 0.0))
    return _out(_share_above(c * s, threshold_mps2), f_aircraft_mps2, f_cab_mps2)


def canal_filter(dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a), a[0] = 1, of :func:`rot_cue_exceed_frac`'s canal model at frame time ``dt_s`` (Tustin)."""
    from scipy import signal

    b, a = signal.bilinear(CANAL_NUM_S, CANAL_DEN_S, fs=1.0 / dt_s)
    return b / a[0], a / a[0]


def rot_cue_exceed_frac(pitch_deg, dt_s: float, threshold_dps: float = PITCH_RATE_THRESHOLD_DPS):
    """Share of frames in which the cab's pitch rotation is felt: |H_scc(q_cab)| above the pitch-rate
    threshold (3.6 deg/s), q_cab = (theta[k] - theta[k-1]) / dt (0 at the first frame, the cab at rest),

        H_scc(s) = tau_L tau_a s^2 / ((tau_L s + 1)(tau_a s + 1)),  tau_L = 5.73 s, tau_a = 80 s

    (Telban & Cardullo's canal model with adaptation, on angular rate). The beam makes heave by pitching
    the cab, and the core is not given the aircraft's pitch rate: a felt rotation is one the visual scene
    does not show, a false cue in Cleij's sense."""
    from scipy import signal

    th = _cols(pitch_deg)
    q = np.zeros_like(th)
    q[:, 1:] = np.diff(th, axis=-1) / dt_s
    b, a = canal_filter(dt_s)
    return _out(_share_above(np.abs(signal.lfilter(b, a, q, axis=-1)), threshold_dps), pitch_deg)


def tilt_false_cue_frac(pitch_deg, f_x_aircraft_mps2, dt_s: float,
                        threshold_mps2: float = PERCEPTION_THRESHOLD_MPS2):
    """Share of frames with a false surge cue from the cab's tilt: the otolith-perceived tilt
    c = H_oto(g sin theta_cab) beyond the perception threshold while the aircraft's perceived surge
    a = H_oto(df_x) is not beyond it with the same sign (df_x: the aircraft's body-x specific force less
    its value at the first frame, where the cab engages level). A pitched cab tilts gravity into the
    pilot's x axis (nose down: pressed into the straps); the beam has no surge channel of its own (tilt
    coordination off), so an aircraft surge the cab does not give is a missing cue, not counted here."""
    th = _cols(pitch_deg)
    fx = _cols(f_x_aircraft_mps2)
    c = _cols(otolith((G_FPS2 * M_PER_FT * np.sin(np.radians(th))).T, dt_s))
    a = _cols(otolith((fx - fx[:, :1]).T, dt_s))
    matched = ((a > threshold_mps2) & (c > 0.0)) | ((a < -threshold_mps2) & (c < 0.0))
    false = (np.abs(c) > threshold_mps2) & ~matched
    return _out(np.count_nonzero(false, axis=-1) / th.shape[-1], pitch_deg, f_x_aircraft_mps2)


def jerk_exceed_frac(f_cab_mps2, dt_s: float, threshold_mps2: float = PERCEPTION_THRESHOLD_MPS2):
    """Share of frames in which the cab's specific force changed by more than the perception threshold
    over the otolith's short time constant tau_s = 0.66 s: |f[k] - f[k - m]| > 0.17 m/s^2,
    m = round(tau_s / dt) (a jerk above 0.26 m/s^3 held over tau_s: the "bouncy" motion; our reading,
    no published jerk threshold was found). Frames k < m count as below."""
    f = _cols(f_cab_mps2)
    m = max(1, int(round(OTOLITH_TAU_S_S / dt_s)))
    hits = np.count_nonzero(np.abs(f[:, m:] - f[:, :-m]) > threshold_mps2, axis=-1) if f.shape[-1] > m \
        else np.zeros(f.shape[0])
    return _out(hits / f.shape[-1], f_cab_mps2)


def phase_defect(phase_deg):
    """Phase distortion at 1 rad/s graded across the Sinacori-Schroeder phase bands:
    clip((|phase| - 20) / (40 - 20), 0, 1): 0 within the high-fidelity band, 1 beyond the medium one."""
    ph = np.abs(np.asarray(phase_deg, dtype=np.float64))
    span = FIDELITY_MEDIUM_PHASE_MAX_DEG - FIDELITY_HIGH_PHASE_MAX_DEG
    d = np.clip((ph - FIDELITY_HIGH_PHASE_MAX_DEG) / span, 0.0, 1.0)
    return d.item() if d.ndim == 0 else d


def cue_defect_score(parts: Mapping[str, object]):
    """The a-priori composite: sum_i w_i c_i / sum_i w_i over ``COMPOSITE_WEIGHTS``, each c_i a share in
    [0, 1] (of frames, or the graded phase defect), so the score is in [0, 1]: 0 = no perceptible defect."""
    total = sum(COMPOSITE_WEIGHTS.values())
    return sum(w * np.asarray(parts[k], dtype=np.float64) for k, w in COMPOSITE_WEIGHTS.items()) / total


def jerk_rms(f_cab_mps2, dt_s: float):
    """RMS jerk of the cab (m/s^3): sqrt(mean(((f[k+1] - f[k]) / dt)^2)) of its specific force."""
    return _out(_rms(np.diff(_cols(f_cab_mps2), axis=-1)) / dt_s, f_cab_mps2)


# ------------------------------------------------------------------ workspace


# where each limit is read from a ``CueingConfig``: the one declaration of the fields of ``Limits``
_LIMIT_FIELDS = {
    "sc1": lambda c: c.heave.sc1,
    "pitch_cmd_min_deg": lambda c: c.command_limits()[0],  # the core's envelope (cueing.config)
    "pitch_cmd_max_deg": lambda c: c.command_limits()[1],
    "roll_cmd_max_deg": lambda c: c.command_limits()[2],
    "yaw_cmd_max_deg": lambda c: c.command_limits()[3],
    "volt_limit_v": lambda c: c.limits.volt_limit_v,
    "pitch_travel_min_deg": lambda c: c.plant.pitch_min_deg,
    "pitch_travel_max_deg": lambda c: c.plant.pitch_max_deg,
    "roll_travel_min_deg": lambda c: c.plant.roll_min_deg,
    "roll_travel_max_deg": lambda c: c.plant.roll_max_deg,
    "yaw_travel_min_deg": lambda c: c.plant.yaw_min_deg,
    "yaw_travel_max_deg": lambda c: c.plant.yaw_max_deg,
}
_default_limits: dict = {}


@dataclass(frozen=True)
class Limits:
    """Per-configuration numbers the metrics need from the configurations:
    Sc1 and the clamps and travel stops of ``limit_time_frac`` (each a float
    shared by all, or an (n_configs,) array). A field left out takes
    ``CueingConfig()``'s value."""

    sc1: object = None
    pitch_cmd_min_deg: object = None
    pitch_cmd_max_deg: object = None
    roll_cmd_max_deg: object = None
    yaw_cmd_max_deg: object = None
    volt_limit_v: object = None
    pitch_travel_min_deg: object = None
    pitch_travel_max_deg: object = None
    roll_travel_min_deg: object = None
    roll_travel_max_deg: object = None
    yaw_travel_min_deg: object = None
    yaw_travel_max_deg: object = None

    def __post_init__(self):
        if not _default_limits:
            from cueing.config import CueingConfig

            cfg = CueingConfig()
            _default_limits.update({name: float(get(cfg)) for name, get in _LIMIT_FIELDS.items()})
        for name, value in _default_limits.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)

    @classmethod
    def from_configs(cls, configs: Sequence) -> "Limits":
        """The numbers of each ``CueingConfig`` in ``configs``, as arrays in their order."""
        return cls(**{name: np.array([get(c) for c in configs], dtype=np.float64)
                      for name, get in _LIMIT_FIELDS.items()})


def _at_or_beyond(a, lo, hi) -> np.ndarray | None:
    """a (configs, frames) at or beyond [lo, hi], each bound a float or one per configuration;
    None when no frame is (each row's extremes tell, at a fraction of the comparisons' cost)."""
    lo = np.asarray(lo, dtype=np.float64).reshape(-1, 1)
    hi = np.asarray(hi, dtype=np.float64).reshape(-1, 1)
    low, high = a.min(axis=-1, keepdims=True), a.max(axis=-1, keepdims=True)
    if not ((low <= lo) | (high >= hi) | np.isnan(low)).any():  # a nan hides the extremes: compare then
        return None
    return (a <= lo) | (a >= hi)


def _limit_tests(L: Limits) -> tuple:
    """(column, low, high) of each clamp and stop :func:`limit_time_frac` tests, ``LIMIT_TOL`` inside
    each bound: a value at or beyond the returned bound counts (the one rule of every path)."""
    tests = (
        ("theta_cmd_deg", L.pitch_cmd_min_deg, L.pitch_cmd_max_deg),
        ("phi_cmd_deg", -np.asarray(L.roll_cmd_max_deg), L.roll_cmd_max_deg),
        ("psi_cmd_deg", -np.asarray(L.yaw_cmd_max_deg), L.yaw_cmd_max_deg),
        ("pitch_cmd_v", -np.asarray(L.volt_limit_v), L.volt_limit_v),
        ("roll_cmd_v", -np.asarray(L.volt_limit_v), L.volt_limit_v),
        ("yaw_cmd_v", -np.asarray(L.volt_limit_v), L.volt_limit_v),
        ("theta_meas_deg", L.pitch_travel_min_deg, L.pitch_travel_max_deg),
        ("phi_meas_deg", L.roll_travel_min_deg, L.roll_travel_max_deg),
        ("psi_meas_deg", L.yaw_travel_min_deg, L.yaw_travel_max_deg),
    )
    return tuple((name, np.asarray(lo, dtype=np.float64) + LIMIT_TOL, np.asarray(hi, dtype=np.float64) - LIMIT_TOL)
                 for name, lo, hi in tests)


def limit_bounds(limits: Limits, n: int) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """The columns :func:`limit_time_frac` tests and their bounds as (columns, n) arrays lo and hi
    (a value at or beyond one counts: each clamp or stop with ``LIMIT_TOL`` inside it), for ``n`` runs."""
    tests = _limit_tests(limits)
    lo, hi = np.empty((len(tests), n)), np.empty((len(tests), n))
    for q, (_, low, high) in enumerate(tests):
        lo[q], hi[q] = low, high
    return tuple(name for name, _, _ in tests), lo, hi


def limit_time_frac(table: Mapping[str, np.ndarray], limits: Limits | None = None):
    """Share of frames in which any axis sits at a command clamp or a travel stop:
    any of theta/phi/psi_cmd_deg at its clamp (the core's [min, max] or +-max),
    |pitch/roll/yaw_cmd_v| at the volt limit, or a measured angle
    theta/phi/psi_meas_deg on the plant's stop, each within ``LIMIT_TOL`` of its bound.
    Columns that the table lacks (open loop: no measured angles) are skipped."""
    L = limits or Limits()
    hit = None
    tests = _limit_tests(L)
    shape_from, rows, n_frames = None, 1, 0
    for name, lo, hi in tests:
        if name not in table:
            continue
        a = _cols(table[name])
        rows, n_frames = max(rows, a.shape[0], np.size(lo), np.size(hi)), a.shape[-1]
        h = _at_or_beyond(a, lo, hi)
        if h is not None:
            hit = h if hit is None else np.logical_or(hit, h, out=hit if hit.shape == h.shape else None)
        shape_from = table[name] if shape_from is None or np.ndim(table[name]) > 1 else shape_from
    if shape_from is None:
        raise KeyError("limit_time_frac needs command or measured angle columns")
    frac = np.zeros(rows) if hit is None else np.count_nonzero(hit, axis=-1) / n_frames
    return _out(np.broadcast_to(frac, (rows,)), shape_from)


class LimitCounter:
    """The frames :func:`limit_time_frac` counts, block by block (a long run's share without
    holding it whole): ``counter(out, plant)`` takes a block's core outputs (configs, frames,
    columns ``out_names``) and plant outputs (columns ``plant_names``; None in open loop: no cab)
    and returns each configuration's frames with any axis at a command clamp or the cab at a
    travel stop. The bounds are ``limit_bounds``' for the ``n`` configurations of ``limits``."""

    def __init__(self, limits: Limits, n: int, out_names: Sequence[str], plant_names: Sequence[str]) -> None:
        names, lo, hi = limit_bounds(limits, n)
        self._tests = []                    # per source: its columns, their bounds as (configs, 1, columns)
        for source in (out_names, plant_names):
            q = [k for k, name in enumerate(names) if name in source]
            self._tests.append(([list(source).index(names[k]) for k in q], lo[q].T[:, None, :], hi[q].T[:, None, :]))

    def hits(self, out: np.ndarray, plant: np.ndarray | None = None) -> np.ndarray:
        """(configs, frames): whether any axis is at a command clamp or the cab at a travel stop."""
        hit = np.zeros(out.shape[:2], dtype=bool)
        for a, (cols, lo, hi) in zip((out, plant), self._tests):
            if a is not None and cols:
                x = a[:, :, cols]
                hit |= ((x <= lo) | (x >= hi)).any(axis=2)
        return hit

    def __call__(self, out: np.ndarray, plant: np.ndarray | None = None) -> np.ndarray:
        return np.count_nonzero(self.hits(out, plant), axis=1)


def max_abs(a):
    """Largest |a| over the run (``max_pitch_deg``: the cab's largest pitch excursion)."""
    return _out(np.abs(_cols(a)).max(axis=-1), a)


def end_value(a):
    """a at the last frame (``end_pitch_deg``: the pitch the run leaves the cab at)."""
    return _out(_cols(a)[:, -1].copy(), a)


# ------------------------------------------------------------------ all of them


SERIES_READ = ("az_fps2", "az_cab_fps2", "azhf_fps2", "accel_filt_g", "theta_meas_deg")
"""The columns whose series :func:`run_metrics` reads in closed loop beside the clamp and stop
columns of :func:`limit_time_frac` (a sweep records only these and counts the frames at a bound)."""

COLUMNS_READ = SERIES_READ + ("theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg", "pitch_cmd_v", "roll_cmd_v", "yaw_cmd_v",
                              "phi_meas_deg", "psi_meas_deg")
"""Every frame-table column :func:`run_metrics` reads of the core and the plant (and ``az_fps2``)."""

SURGE_READ = "ax_fps2"
"""The aircraft's surge specific force, which :func:`run_metrics` reads for ``tilt_false_cue_frac`` when the
table has it (without it the aircraft's surge is taken as constant)."""


def _contiguous(a) -> np.ndarray:
    """``a`` (n_frames,) or (n_frames, n_configs) whose transpose is C-contiguous (a copy only if needed)."""
    a = np.asarray(a, dtype=np.float64)
    return a if a.ndim == 1 else np.ascontiguousarray(a.T).T


def run_metrics(table: Mapping[str, np.ndarray], dt_s: float, limits: Limits | None = None,
                compiled: bool = False, frames_at_limit=None, parallel: bool | None = None) -> dict:
    """Every column of ``METRIC_NAMES`` for the runs in ``table``.

    ``table`` maps frame-table column names (``az_fps2``; ``az_cab_fps2``,
    ``theta_meas_deg`` ... of the plant; ``azhf_fps2``, ``accel_filt_g``,
    ``theta_cmd_deg`` ... of the core) to (n_frames,) or (n_frames, n_configs)
    arrays; ``limits`` gives each configuration's Sc1, clamps and stops
    (default: the listing's). Returns floats for one run (all 1-D), else
    (n_configs,) arrays; ``fidelity`` is a str (array). Without the plant's
    truth ``az_cab_fps2`` (an open-loop replay) the cab-based metrics are nan
    and ``fidelity`` is ``""``; without measured angles the pitch metrics use
    the commanded pitch.

    ``compiled``: the per-configuration sums, correlations and counts by
    ``flightsim.fidelity.batch_metrics`` (numba, one pass per configuration, all cores;
    loads the JIT) when the table is a closed-loop batch (every column of
    ``SERIES_READ``, a shared aircraft input), else numpy; both give the same
    metrics to rounding; ``parallel=False`` keeps that path on this thread
    (``flightsim.fidelity.batch_metrics.reductions``). ``frames_at_limit``: each run's count of frames at a
    clamp or stop, as :func:`limit_time_frac` counts them (a sweep's recording
    driver counts them: ``limit_bounds``), so the table needs only the columns
    of ``SERIES_READ``.
    """
    L = limits or Limits()
    # each column into time-contiguous rows (a copy only for another layout, such as the
    # (configs, frames, columns) output of run_closed_loop: every later pass would pay for its stride)
    table = {k: _contiguous(v) for k, v in table.items() if k in COLUMNS_READ or k == SURGE_READ}
    sc1 = np.asarray(L.sc1, dtype=np.float64)
    x = table["az_fps2"] + G_FPS2
    cmd, accel = table["azhf_fps2"], table["accel_filt_g"]
    pitch = table["theta_meas_deg"] if "theta_meas_deg" in table else table["theta_cmd_deg"]
    closed = "az_cab_fps2" in table
    y = table["az_cab_fps2"] + G_FPS2 if closed else None
    if compiled and closed and x.ndim == 1 and all(np.ndim(table.get(c)) == 2 for c in SERIES_READ[1:]):
        red = _compiled_reductions(table, x, dt_s, parallel)
    else:
        red = _reductions(x, y, cmd, G_FPS2 * accel, pitch, dt_s)
    if frames_at_limit is None:
        r_limit = limit_time_frac(table, L)
    else:
        r_limit = _out(np.asarray(frames_at_limit, dtype=np.float64) / cmd.shape[0], pitch)
    r = {}
    if closed:
        sxy, sxx, syy = red["sxy"], red["sxx"], red["syy"]
        # x/Sc1 against y: r is scale-free, the gain Sc1 times that of y on x
        per_config = (x, y) if sc1.size == 1 else (x, y, sc1[None, :])  # one Sc1 each: an array even for 1-D signals
        r["corr_az"] = _out(_ratio(sxy, np.sqrt(sxx * syy)) * np.ones(sc1.shape), *per_config)
        r["gain_az_scaled"] = _out(sc1 * _ratio(sxy, sxx), *per_config)
        r["az_cab_rms_mps2"] = _out(np.sqrt(syy / y.shape[0]) * M_PER_FT, x, y)
        gain, phase, coh = frequency_response(x, y, dt_s)
        r["gain_1rad"], r["phase_1rad_deg"], r["coherence_1rad"] = gain, phase, coh
        r["fidelity_gain_scaled"] = _out(sc1 * np.asarray(gain), *per_config)
        r["fidelity"] = fidelity_region(r["fidelity_gain_scaled"], phase, coh)
        for name in ("lag_az_ms", "perceived_err_rms", "perceived_exceed_frac", "false_cue_frac", "jerk_rms"):
            r[name] = _out(red[name], x, y)
        fx = table[SURGE_READ] * M_PER_FT if SURGE_READ in table else np.zeros(x.shape[0])
        r["rot_cue_exceed_frac"] = _out(rot_cue_exceed_frac(pitch, dt_s), x, y)
        r["tilt_false_cue_frac"] = _out(tilt_false_cue_frac(pitch, fx, dt_s), x, y)
        r["jerk_exceed_frac"] = _out(jerk_exceed_frac(y * M_PER_FT, dt_s), x, y)
        r["phase_defect"] = phase_defect(phase)
    else:
        n = None if cmd.ndim == 1 else cmd.shape[1]
        nan = float("nan") if n is None else np.full(n, np.nan)
        for name in ("corr_az", "gain_az_scaled", "lag_az_ms", "gain_1rad", "phase_1rad_deg", "coherence_1rad",
                     "perceived_err_rms", "perceived_exceed_frac", "false_cue_frac", "jerk_rms", "az_cab_rms_mps2",
                     "fidelity_gain_scaled", "rot_cue_exceed_frac", "tilt_false_cue_frac", "jerk_exceed_frac",
                     "phase_defect"):
            r[name] = nan
        r["fidelity"] = "" if n is None else np.full(n, "", dtype="<U6")
    scm, scc, smm = red["scm"], red["scc"], red["smm"]
    r["corr_cmd_meas"] = _out(_ratio(scm, np.sqrt(scc * smm)), cmd, accel)
    r["gain_cmd_meas"] = _out(_ratio(scm, scc), cmd, accel)
    r["lag_cmd_meas_ms"] = _out(red["lag_cmd_meas_ms"], cmd, accel)
    r["meas_over_cmd"] = _out(np.sqrt(_ratio(smm, scc)), cmd, accel)
    r["limit_time_frac"] = r_limit
    r["max_pitch_deg"] = _out(red["max_pitch_deg"], pitch)
    r["end_pitch_deg"] = _out(red["end_pitch_deg"], pitch)
    r["cue_defect_score"] = r["phase_defect"] if not closed else _out(cue_defect_score(r), *per_config)
    return {name: r[name] for name in METRIC_NAMES}


def _reductions(x, y, cmd, meas, pitch, dt_s: float) -> dict:
    """:func:`run_metrics`' per-row sums, lags, perceived-error and share metrics in numpy ((rows,) arrays)."""
    red = {}
    if y is not None:
        xc, yc = _centred(x), _centred(y)  # each centred once
        red["sxy"], red["sxx"], red["syy"] = _moments(xc, yc)
        red["lag_az_ms"] = _lag_ms(xc, yc, dt_s)
        fa, fc = x * M_PER_FT, y * M_PER_FT
        e = _perceived_error(fa, fc, dt_s)  # both perceived-motion metrics from one filtering
        red["perceived_err_rms"] = _rms(e)
        red["perceived_exceed_frac"] = _share_above(np.abs(e), PERCEPTION_THRESHOLD_MPS2)
        red["false_cue_frac"] = false_cue_frac(fa, fc)
        red["jerk_rms"] = jerk_rms(fc, dt_s)
    cc, mc = _centred(cmd), _centred(meas)
    red["scm"], red["scc"], red["smm"] = _moments(cc, mc)
    red["lag_cmd_meas_ms"] = _lag_ms(cc, mc, dt_s)
    red["max_pitch_deg"] = np.abs(_cols(pitch)).max(axis=-1)
    red["end_pitch_deg"] = _cols(pitch)[:, -1].copy()
    return red


def _compiled_reductions(table, x, dt_s: float, parallel: bool | None) -> dict:
    """:func:`_reductions` by ``flightsim.fidelity.batch_metrics`` (a closed-loop batch)."""
    from scipy import signal

    from flightsim.fidelity import batch_metrics as B

    rows = {k: _cols(v) for k, v in table.items()}
    t_n = rows["az_cab_fps2"].shape[1]
    b, a = otolith_filter(dt_s)
    m = max(1, min(int(round(MAX_LAG_S / dt_s)), t_n - 1))
    got, sxx = B.reductions(x, rows["az_cab_fps2"], rows["azhf_fps2"], rows["accel_filt_g"],
                            rows["theta_meas_deg"], ft_to_m=M_PER_FT,
                            threshold_mps2=PERCEPTION_THRESHOLD_MPS2, b=b, a=a, zi=signal.lfilter_zi(b, a),
                            max_lag_frames=m, dt_s=dt_s, parallel=parallel)
    col = {name: got[:, j] for j, name in enumerate(B.REDUCTIONS)}
    with np.errstate(invalid="ignore", divide="ignore"):
        return {"sxy": col["sxy"], "sxx": sxx, "syy": col["syy"], "lag_az_ms": col["lag_az_ms"],
                "perceived_err_rms": np.sqrt(col["perceived_ss"] / t_n),
                "perceived_exceed_frac": col["perceived_exceed"] / t_n, "false_cue_frac": col["false_cues"] / t_n,
                "jerk_rms": np.sqrt(col["jerk_ss"] / (t_n - 1)) / dt_s,
                "scm": col["scm"], "scc": col["scc"], "smm": col["smm"], "lag_cmd_meas_ms": col["lag_cmd_meas_ms"],
                "max_pitch_deg": col["max_abs_pitch_deg"],
                "end_pitch_deg": col["end_pitch_deg"]}
