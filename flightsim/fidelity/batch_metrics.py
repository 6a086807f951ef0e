"""The per-configuration reductions of ``flightsim.fidelity.metrics.run_metrics``, compiled: one pass per configuration.

A sweep evaluates every metric of thousands of configurations; in numpy each
reduction is its own pass over a (configurations, frames) block, with a
temporary for each intermediate signal (centred, scaled, filtered, differenced),
and the two cross-correlations cost transforms or a Toeplitz product. Here one
numba function walks each configuration's recorded rows once (configurations
in parallel, ``prange``; the GIL released) and returns the same reductions:

* the centred sums S_xy, S_yy (aircraft x = az + g against cab y = az_cab + g)
  and S_cm, S_cc, S_mm (commanded a_zHF against measured g a_accelLF);
* both lags: the cross-correlation c(l) = sum_t x[t] y[t + l] of the centred
  signals (y zero outside) at every lag |l| <= m, its first largest value and
  the parabola through it and its neighbours, as ``metrics._lag_ms``;
* the perceived-motion error e = H_oto(f_aircraft - f_cab) (the Young & Meiry
  filter of ``metrics.otolith`` as a transposed direct-form II recursion, the
  form ``scipy.signal.lfilter`` runs, started at ``lfilter_zi`` times the first
  sample): sum e^2 and the count of |e| above the threshold;
* the false-cue count, the jerk sum of squares, max |pitch| and the last pitch.

(The count of frames at a clamp or stop is the recording driver's:
``cueing.batch.run_closed_loop_recording(bounds=...)``, so a sweep records
four columns instead of thirteen.)

The correlations are summed directly, with the lag innermost (it vectorises
without reassociating a sum): 2 m + 1 products per frame, which at
m = 120 (+-2 s at 60 Hz) costs less than the three transforms of the
per-configuration pair. Sums run in frame order, so results equal the numpy
path's to rounding (tests compare the two); the 1 rad/s frequency response
stays in numpy (``metrics.frequency_response``: a few ms per block).
"""

from __future__ import annotations

import cueing.jit  # noqa: F401  (numba's code-generation setting, before numba loads)
import numba as nb
import numpy as np

from cueing.constants import G_FPS2

REDUCTIONS = ("sxy", "syy", "lag_az_ms", "perceived_ss", "perceived_exceed", "false_cues", "jerk_ss",
              "scm", "scc", "smm", "lag_cmd_meas_ms", "max_abs_pitch_deg", "end_pitch_deg")
"""Columns of :func:`reductions`' result, in order (sums and counts over each configuration's frames)."""

_R = {name: j for j, name in enumerate(REDUCTIONS)}
SXY, SYY, LAG_AZ, E_SS, E_EXCEED, FALSE, JERK_SS, SCM, SCC, SMM, LAG_CM, MAX_PITCH, END_PITCH = (
    _R[name] for name in REDUCTIONS)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _peak_lag_ms(xc, ypad, c, m, dt_s, flat):
    """Lag (ms) of the largest c(l) = sum_t xc[t] ypad[t + l + m], |l| <= m, parabola-refined; nan when ``flat``
    or when the largest c lies on the search bound (no delay found within +-m)."""
    n_lags = 2 * m + 1
    for j in range(n_lags):
        c[j] = 0.0
    # four frames a pass over the lags (a quarter of the loads and stores of c); views, so that
    # plain indices let the loop vectorise
    t_n, t = xc.shape[0], 0
    while t + 4 <= t_n:
        x0, x1, x2, x3 = xc[t], xc[t + 1], xc[t + 2], xc[t + 3]
        w0, w1, w2, w3 = ypad[t:t + n_lags], ypad[t + 1:t + 1 + n_lags], ypad[t + 2:t + 2 + n_lags], \
            ypad[t + 3:t + 3 + n_lags]
        for j in range(n_lags):
            c[j] += x0 * w0[j] + x1 * w1[j] + x2 * w2[j] + x3 * w3[j]
        t += 4
    while t < t_n:
        xv, w0 = xc[t], ypad[t:t + n_lags]
        for j in range(n_lags):
            c[j] += xv * w0[j]
        t += 1
    k = 0  # np.argmax: the first largest value, or the first nan
    for j in range(n_lags):
        if np.isnan(c[j]):
            k = j
            break
        if c[j] > c[k]:
            k = j
    if flat or k == 0 or k == n_lags - 1:
        return np.nan
    frac = 0.0
    if 1 <= k <= n_lags - 2:
        den = c[k - 1] - 2.0 * c[k] + c[k + 1]
        if den < 0.0:
            frac = 0.5 * (c[k - 1] - c[k + 1]) / den
    return (k - m + frac) * dt_s * 1000.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _reduce_row(i, x, xc, sxx, cab, cmd, accel_filt_g, pitch, ft_to_m, th_mps2, b, a, zi, m, dt_s, out):
    """Configuration i's reductions into out[i] (the pass the module text describes)."""
    t_n = cab.shape[1]
    ypad = np.zeros(t_n + 2 * m)  # centred cab, m zeros either side: ypad[t + m] = yc[t]
    mpad = np.zeros(t_n + 2 * m)  # centred measured, likewise
    cc = np.empty(t_n)
    c = np.empty(2 * m + 1)
    ys = cs = ms = 0.0
    for t in range(t_n):
        ys += cab[i, t] + G_FPS2
        cs += cmd[i, t]
        ms += G_FPS2 * accel_filt_g[i, t]
    ybar, cbar, mbar = ys / t_n, cs / t_n, ms / t_n
    sxy = syy = scm = scc = smm = 0.0
    e_ss = jerk_ss = 0.0
    n_exceed = n_false = 0
    d0 = x[0] * ft_to_m - (cab[i, 0] + G_FPS2) * ft_to_m
    z0, z1 = zi[0] * d0, zi[1] * d0
    fc_prev = 0.0
    big, big_nan = 0.0, False
    for t in range(t_n):
        y = cab[i, t] + G_FPS2
        yc = y - ybar
        ypad[t + m] = yc
        sxy += xc[t] * yc
        syy += yc * yc
        cv = cmd[i, t] - cbar
        mv = G_FPS2 * accel_filt_g[i, t] - mbar
        cc[t] = cv
        mpad[t + m] = mv
        scm += cv * mv
        scc += cv * cv
        smm += mv * mv
        fa, fc = x[t] * ft_to_m, y * ft_to_m
        d = fa - fc
        e = b[0] * d + z0
        z0 = b[1] * d - a[1] * e + z1
        z1 = b[2] * d - a[2] * e
        e_ss += e * e
        if abs(e) > th_mps2:
            n_exceed += 1
        if (fa > th_mps2 and fc < -th_mps2) or (fa < -th_mps2 and fc > th_mps2):
            n_false += 1
        if t > 0:
            dj = fc - fc_prev
            jerk_ss += dj * dj
        fc_prev = fc
        p = abs(pitch[i, t])
        if np.isnan(p):
            big_nan = True  # np.max propagates a nan
        elif p > big:
            big = p
    out[i, SXY], out[i, SYY], out[i, SCM], out[i, SCC], out[i, SMM] = sxy, syy, scm, scc, smm
    out[i, LAG_AZ] = _peak_lag_ms(xc, ypad, c, m, dt_s, sxx * syy == 0.0)
    out[i, LAG_CM] = _peak_lag_ms(cc, mpad, c, m, dt_s, scc * smm == 0.0)
    out[i, E_SS], out[i, E_EXCEED], out[i, FALSE] = e_ss, n_exceed, n_false
    out[i, JERK_SS] = jerk_ss
    out[i, MAX_PITCH], out[i, END_PITCH] = np.nan if big_nan else big, pitch[i, t_n - 1]


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def _reduce_par(x, xc, sxx, cab, cmd, accel_filt_g, pitch, ft_to_m, th_mps2, b, a, zi, m, dt_s, out):
    for i in nb.prange(cab.shape[0]):
        _reduce_row(i, x, xc, sxx, cab, cmd, accel_filt_g, pitch, ft_to_m, th_mps2, b, a, zi, m, dt_s, out)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _reduce_ser(x, xc, sxx, cab, cmd, accel_filt_g, pitch, ft_to_m, th_mps2, b, a, zi, m, dt_s, out):
    for i in range(cab.shape[0]):
        _reduce_row(i, x, xc, sxx, cab, cmd, accel_filt_g, pitch, ft_to_m, th_mps2, b, a, zi, m, dt_s, out)


def reductions(x, cab, cmd, accel_filt_g, pitch, *, ft_to_m: float, threshold_mps2: float,
               b, a, zi, max_lag_frames: int, dt_s: float, parallel: bool | None = None) -> tuple[np.ndarray, float]:
    """(n_configs, len(REDUCTIONS)) reductions and S_xx.

    ``x`` (frames,) the shared aircraft specific force az + g (ft/s^2); ``cab``
    (az_cab_fps2), ``cmd`` (azhf_fps2), ``accel_filt_g`` and ``pitch``
    (theta_meas_deg) (configs, frames) rows contiguous in time; ``b``, ``a``, ``zi`` the otolith
    filter and its unit-step initial state; correlations within
    +-``max_lag_frames``. ``parallel=False`` runs on this thread alone (threads of a Dask
    worker run tasks side by side, and numba's default threading layer takes one parallel
    call at a time), else configurations run on numba's threads.
    """
    rows = (cab, cmd, accel_filt_g, pitch)
    if any(r.ndim != 2 or r.shape != cab.shape or not r.flags.c_contiguous for r in rows):
        raise ValueError("reductions: every row block must be (configs, frames), C-contiguous, of one shape")
    x = np.ascontiguousarray(x, dtype=np.float64)
    xc = x - x.mean()
    sxx = float(xc @ xc)
    out = np.empty((cab.shape[0], len(REDUCTIONS)))
    (_reduce_ser if parallel is False else _reduce_par)(x, xc, sxx, cab, cmd, accel_filt_g, pitch, ft_to_m, threshold_mps2, np.asarray(b, np.float64),
            np.asarray(a, np.float64), np.asarray(zi, np.float64), int(max_lag_frames), dt_s, out)
    return out, sxx
