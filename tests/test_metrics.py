"""flightsim.fidelity.metrics on signals whose answers are known analytically."""

import math

import numpy as np
import pytest
from scipy import signal

from flightsim.fidelity import metrics as M

DT = 1.0 / 60.0
T = 7200  # 120 s, the shipped histories' length


def noise(n=T, seed=0, cutoff_hz=3.0, cols=None):
    """Band-limited noise: white noise through a 4th-order Butterworth low-pass."""
    rng = np.random.default_rng(seed)
    shape = (n,) if cols is None else (n, cols)
    b, a = signal.butter(4, cutoff_hz, fs=1.0 / DT)
    return signal.lfilter(b, a, rng.standard_normal(shape), axis=0)


def delayed(x, d):
    y = np.zeros_like(x)
    y[d:] = x[:len(x) - d]
    return y


def washout(x, tau_s):
    """First-order high-pass tau s / (tau s + 1), Tustin."""
    b, a = signal.bilinear([tau_s, 0.0], [tau_s, 1.0], fs=1.0 / DT)
    return signal.lfilter(b, a, x, axis=0)


# ---------------------------------------------------------------- comparisons


def test_pure_delay_gives_its_lag():
    x = noise()
    for d in (0, 3, 9, 30):
        assert M.lag_ms(x, delayed(x, d), DT) == pytest.approx(d * DT * 1000.0, abs=1.0)
    assert M.lag_ms(delayed(x, 12), x, DT) == pytest.approx(-12 * DT * 1000.0, abs=1.0)


def test_a_delay_beyond_the_search_window_is_no_lag_not_the_bound():
    """A slow cue 3 s late against the +-2 s window: the correlation still rises at the bound, which says
    nothing about the delay; nan, in both paths (shared input and per-configuration inputs)."""
    x = np.sin(2.0 * np.pi * 0.05 * np.arange(T) * DT) + 0.01 * noise()
    far = delayed(x, int(3.0 / DT))
    assert math.isnan(M.lag_ms(x, far, DT))
    assert math.isnan(M.lag_ms(np.stack([x, x], axis=1), np.stack([far, far], axis=1), DT)[0])
    n = noise()
    assert M.lag_ms(n, delayed(n, int(1.9 / DT)), DT) == pytest.approx(1900.0, abs=1.0)  # inside: found


def test_lag_of_many_configurations_both_paths():
    """Shared input (the Toeplitz product) and per-configuration inputs (fftconvolve) agree with the delays."""
    x = noise()
    ds = [0, 5, 17, 60]
    y = np.stack([delayed(x, d) for d in ds], axis=1)
    want = np.array(ds) * DT * 1000.0
    np.testing.assert_allclose(M.lag_ms(x, y, DT), want, atol=1.0)
    xs = noise(cols=4, seed=3)
    ys = np.stack([delayed(xs[:, i], d) for i, d in enumerate(ds)], axis=1)
    np.testing.assert_allclose(M.lag_ms(xs, ys, DT), want, atol=1.0)


def test_cross_correlation_matches_scipy_correlate():
    """Both routes (shared input: the Toeplitz product; per-configuration inputs: the transforms) are
    scipy.signal.correlate at every lag within the window."""
    x, y = noise(seed=1)[:600], noise(seed=2, cols=3)[:600]
    x, y = x - x.mean(), y - y.mean(axis=0)
    lags = signal.correlation_lags(600, 600)
    keep = np.abs(lags) <= 40
    full = np.stack([signal.correlate(y[:, i], x)[keep] for i in range(3)])
    got_lags, shared = M._peak_candidates(x[None, :], y.T, 40)
    np.testing.assert_array_equal(got_lags, np.arange(-40, 41))
    np.testing.assert_allclose(shared, full, rtol=1e-9, atol=1e-9)
    _, per_row = M._peak_candidates(np.repeat(x[None, :], 3, axis=0), y.T, 40)
    np.testing.assert_allclose(per_row, full, rtol=1e-9, atol=1e-9)


def test_per_configuration_peak_is_the_full_rate_peak():
    """Per-configuration pairs: the lag found is the full-rate argmax of scipy.signal.correlate."""
    xs = noise(cols=6, seed=11)
    ys = np.stack([delayed(xs[:, i], d) + 0.3 * noise(seed=20 + i) for i, d in enumerate([0, 1, 2, 13, 44, 100])],
                  axis=1)
    got = M.lag_ms(xs, ys, DT)
    for i in range(6):
        c = signal.correlate(ys[:, i] - ys[:, i].mean(), xs[:, i] - xs[:, i].mean())
        lags = signal.correlation_lags(T, T)
        keep = np.abs(lags) <= 120
        assert round(got[i] / (DT * 1000.0)) == lags[keep][np.argmax(c[keep])]


def test_two_echoes_give_the_larger_ones_lag():
    """y = x delayed 20 frames + 0.97 x advanced 18: the cross-correlation peaks at +20 (the larger
    echo), with a nearly as high peak at -18 that lies on a 3-frame grid; per-configuration inputs
    too (a coarse-grid search would return -18)."""
    x = noise(cutoff_hz=5.0)
    advanced = np.zeros_like(x)
    advanced[:-18] = x[18:]
    y = delayed(x, 20) + 0.97 * advanced
    half_frame_ms = DT * 1000.0 / 2  # the other echo pulls the sub-frame parabola a little
    got = M.lag_ms(np.stack([x, x], axis=1), np.stack([y, y], axis=1), DT)
    np.testing.assert_allclose(got, 20 * DT * 1000.0, atol=half_frame_ms)
    assert M.lag_ms(x, y, DT) == pytest.approx(20 * DT * 1000.0, abs=half_frame_ms)


def test_scaled_copy_gives_its_gain_and_full_correlation():
    x = noise()
    assert M.regression_gain(x, 2.5 * x + 3.0) == pytest.approx(2.5, rel=1e-12)
    assert M.correlation(x, 2.5 * x + 3.0) == pytest.approx(1.0, rel=1e-12)
    assert M.correlation(x, -0.1 * x) == pytest.approx(-1.0, rel=1e-12)
    assert M.rms_ratio(0.25 * delayed(x, 20), x) == pytest.approx(0.25, rel=0.01)


def test_correlation_of_independent_signals_is_near_zero():
    assert abs(M.correlation(noise(seed=5, cutoff_hz=20.0), noise(seed=6, cutoff_hz=20.0))) < 0.05


def test_constant_signal_gives_nan_not_a_warning():
    x = noise()
    with np.errstate(all="raise"):
        assert math.isnan(M.correlation(x, np.ones(T)))
        assert math.isnan(M.lag_ms(x, np.ones(T), DT))


# ---------------------------------------------------------------- frequency response


@pytest.mark.parametrize("tau_s", [0.3, 1.0, 4.0])
def test_first_order_washout_gain_and_phase_at_1_rad_s(tau_s):
    x = noise(cutoff_hz=5.0)
    gain, phase, coh = M.frequency_response(x, washout(x, tau_s), DT)
    # a Welch H1 over 120 s (six 31-s segments) is good to a few per cent (leakage; docs/metrics.md)
    assert gain == pytest.approx(tau_s / math.hypot(1.0, tau_s), rel=0.04)
    assert phase == pytest.approx(90.0 - math.degrees(math.atan(tau_s)), abs=2.0)
    assert coh > 0.99


def test_pure_delay_phase_at_1_rad_s():
    x = noise(cutoff_hz=5.0)
    gain, phase, _ = M.frequency_response(x, delayed(x, 12), DT)
    assert gain == pytest.approx(1.0, rel=0.01)
    assert phase == pytest.approx(-math.degrees(12 * DT), abs=0.3)  # -w d


def test_one_bin_welch_equals_scipy_csd_and_welch():
    x, y = noise(seed=8), noise(seed=9, cols=3) + 0.5 * noise(seed=8)[:, None]
    nperseg = round(M.SEGMENT_PERIODS * 2 * math.pi / DT)
    f, pxy = signal.csd(x, y.T, fs=1 / DT, nperseg=nperseg, axis=-1)
    _, pxx = signal.welch(x, fs=1 / DT, nperseg=nperseg)
    _, pyy = signal.welch(y.T, fs=1 / DT, nperseg=nperseg, axis=-1)
    assert f[M.SEGMENT_PERIODS] * 2 * math.pi == pytest.approx(1.0, rel=1e-4)
    h = pxy[:, M.SEGMENT_PERIODS] / pxx[M.SEGMENT_PERIODS]
    coh = np.abs(pxy[:, M.SEGMENT_PERIODS]) ** 2 / (pxx[M.SEGMENT_PERIODS] * pyy[:, M.SEGMENT_PERIODS])
    gain, phase, c = M.frequency_response(x, y, DT)
    np.testing.assert_allclose(gain, np.abs(h), rtol=1e-9)
    np.testing.assert_allclose(phase, np.degrees(np.angle(h)), atol=1e-7)
    np.testing.assert_allclose(c, coh, rtol=1e-9)


def test_short_run_has_no_1_rad_s_estimate():
    x = noise(n=300)
    assert all(math.isnan(v) for v in M.frequency_response(x, x, DT))


@pytest.mark.parametrize("tau_s, scale, level", [
    (10.0, 1.0, "high"),    # gain 0.995, phase 5.7 deg
    (2.0, 1.0, "medium"),   # gain 0.894, phase 26.6 deg
    (10.0, 0.5, "medium"),  # gain 0.497, phase 5.7 deg
    (1.0, 1.0, "low"),      # gain 0.707, phase 45 deg
    (10.0, 0.2, "low"),     # gain 0.199
])
def test_washout_falls_in_its_sinacori_schroeder_region(tau_s, scale, level):
    x = noise(cutoff_hz=5.0)
    gain, phase, coh = M.frequency_response(x, scale * washout(x, tau_s), DT)
    assert M.fidelity_region(gain, phase, coh) == level


def test_incoherent_cab_is_low_fidelity_whatever_its_gain():
    assert M.fidelity_region(0.95, 2.0, 0.2) == "low"
    assert list(M.fidelity_region(np.array([0.95, 0.95]), np.array([2.0, 2.0]), np.array([0.9, 0.1]))) == ["high", "low"]


# ---------------------------------------------------------------- perception


def otolith_step(t):
    """Analytic unit-step response of K (ta s + 1)/((tl s + 1)(ts s + 1))."""
    k, ta, tl, ts = M.OTOLITH_K, M.OTOLITH_TAU_A_S, M.OTOLITH_TAU_L_S, M.OTOLITH_TAU_S_S
    return k * (1.0 - (tl - ta) / (tl - ts) * np.exp(-t / tl) + (ts - ta) / (tl - ts) * np.exp(-t / ts))


def test_otolith_step_response_is_the_analytic_one():
    t = np.arange(T) * DT
    step = np.ones(T)
    step[0] = 0.0  # the filter starts at rest on the first sample, the step follows
    y = M.otolith(step, DT)
    np.testing.assert_allclose(y[1:], otolith_step(t[1:] - 0.5 * DT), atol=2e-3)  # Tustin: half-frame shift
    assert y[-1] == pytest.approx(M.OTOLITH_K, rel=1e-3)


def test_otolith_sine_amplitude_at_1_rad_s():
    t = np.arange(T) * DT
    y = M.otolith(np.sin(t), DT)
    s = 1j
    h = M.OTOLITH_K * (M.OTOLITH_TAU_A_S * s + 1) / ((M.OTOLITH_TAU_L_S * s + 1) * (M.OTOLITH_TAU_S_S * s + 1))
    steady = y[t > 60.0]
    assert 0.5 * (steady.max() - steady.min()) == pytest.approx(abs(h), rel=2e-3)


def test_perceived_error_of_a_missing_step_cue():
    t = np.arange(T) * DT
    aircraft = np.where(t > 1.0, 1.0, 0.0)  # a 1 m/s^2 step the cab does not give
    cab = np.zeros(T)
    want = otolith_step(np.clip(t - 1.0 + 0.5 * DT, 0.0, None)) * (t > 1.0)
    assert M.perceived_exceed_frac(aircraft, cab, DT) == pytest.approx(np.mean(want > 0.17), abs=2.0 / T)
    assert M.perceived_error_rms(aircraft, cab, DT) == pytest.approx(np.sqrt(np.mean(want ** 2)), rel=2e-3)
    assert M.perceived_error_rms(aircraft, aircraft, DT) == 0.0


def test_false_cue_share_of_an_inverted_sine():
    t = np.arange(T) * DT * (2 * math.pi / 20.0) / 1.0  # 6 whole periods of 20 s
    aircraft = np.sin(2 * math.pi * np.arange(T) / 1200.0)
    cab = -0.5 * aircraft
    # both beyond 0.17 with opposite signs when |sin| > 0.34
    want = 1.0 - 2.0 / math.pi * math.asin(0.34)
    assert M.false_cue_frac(aircraft, cab) == pytest.approx(want, abs=2.0 / 1200)
    assert M.false_cue_frac(aircraft, 0.5 * aircraft) == 0.0
    assert t.shape == (T,)


def test_jerk_of_a_sine():
    a, w = 2.0, 3.0
    f = a * np.sin(w * np.arange(T) * DT)
    # the RMS of the frame difference of a sine over whole periods (3 rad/s: 57.3 periods, nearly whole)
    want = a * 2.0 * math.sin(w * DT / 2.0) / DT / math.sqrt(2.0)
    assert M.jerk_rms(f, DT) == pytest.approx(want, rel=5e-3)


# ---------------------------------------------------------------- workspace


def test_limit_time_share_of_a_ramp_through_the_clamps():
    ramp = np.linspace(-50.0, 50.0, 1001)
    theta = np.clip(ramp, -25.0, 40.0)
    table = {"theta_cmd_deg": theta, "pitch_cmd_v": np.clip(-0.04 * theta, -0.999, 0.999)}
    # the listing's clamps (-25/+40 deg): the volt clamp (0.999 V at 0.04 V/deg) binds before either angle
    # clamp, |theta| >= 24.975 deg
    listing = M.Limits(pitch_cmd_min_deg=-25.0, pitch_cmd_max_deg=40.0)
    want = np.mean(np.abs(ramp) >= 24.975)
    assert M.limit_time_frac(table, listing) == pytest.approx(want, abs=1.5e-3)
    meas = {"theta_meas_deg": np.clip(ramp, -10.0, 20.0)}
    assert M.limit_time_frac(meas) == pytest.approx(np.mean((ramp <= -10.0) | (ramp >= 20.0)), abs=1.5e-3)


def test_limits_per_configuration():
    theta = np.linspace(0.0, 30.0, 301)
    both = np.stack([theta, theta], axis=1)
    lim = M.Limits(pitch_travel_max_deg=np.array([20.0, 25.0]))
    got = M.limit_time_frac({"theta_meas_deg": both}, lim)
    np.testing.assert_allclose(got, [np.mean(theta >= 20.0), np.mean(theta >= 25.0)])


def test_a_stop_reported_through_float32_counts_and_a_tenth_of_a_degree_inside_does_not():
    """The networked base reports the -10 deg stop as -9.9999997 (float32): within LIMIT_TOL, so at the stop,
    on every path (limit_time_frac, limit_bounds for the sweep's driver, LimitCounter for fly and replay)."""
    theta = np.array([0.0, -9.9999997, -10.0, -9.999, -9.9, 19.99995, 20.0000001])
    at = np.array([False, True, True, False, False, True, True])
    assert M.limit_time_frac({"theta_meas_deg": theta}) == pytest.approx(at.mean(), rel=1e-12)
    names, lo, hi = M.limit_bounds(M.Limits(), 1)
    q = names.index("theta_meas_deg")
    np.testing.assert_array_equal((theta <= lo[q, 0]) | (theta >= hi[q, 0]), at)
    counter = M.LimitCounter(M.Limits(), 1, ["theta_cmd_deg"], ["theta_meas_deg"])
    assert counter(np.zeros((1, theta.size, 1)), theta[None, :, None])[0] == at.sum()
    assert M.LIMIT_TOL < 1e-3  # a value 1e-3 deg inside the stop is off it (the -9.999 sample)


def test_felt_pitch_rotation_of_a_rate_step_ends_when_the_canal_adapts():
    """A cab pitching at a constant 10 deg/s from rest: the canal's perceived rate is
    10 (tau_a e^(-t/tau_L) - tau_L e^(-t/tau_a)) / (tau_a - tau_L), felt while above 3.6 deg/s."""
    rate, n = 10.0, 7200
    theta = rate * DT * np.arange(n)
    t = DT * np.arange(n)
    ta, tl = M.CANAL_TAU_A_S, M.CANAL_TAU_L_S
    perceived = rate * (ta * np.exp(-t / tl) - tl * np.exp(-t / ta)) / (ta - tl)
    want = np.mean(perceived[1:] > M.PITCH_RATE_THRESHOLD_DPS) * (n - 1) / n  # frame 0: at rest
    assert M.rot_cue_exceed_frac(theta, DT) == pytest.approx(want, abs=3.0 / n)
    assert 0.035 < want < 0.05  # felt for about 5 s of the 120 (tau_L ln(10/3.6) = 5.9 s less the adaptation)
    assert M.rot_cue_exceed_frac(np.full(n, 5.0), DT) == 0.0  # a held attitude is not a rotation


def test_tilt_false_cue_is_the_otolith_dc_gain_times_g_sin_theta():
    """A cab held at theta from the first frame: the otolith (started in steady state) reads 0.4 g sin theta,
    felt when above 0.17 m/s^2, i.e. for theta above asin(0.17 / (0.4 g)) = 2.48 deg; with no aircraft surge
    it is a false cue on every frame."""
    n = 3600
    g = M.G_FPS2 * M.M_PER_FT
    edge = math.degrees(math.asin(M.PERCEPTION_THRESHOLD_MPS2 / (M.OTOLITH_K * g)))
    assert M.tilt_false_cue_frac(np.full(n, edge - 0.05), np.zeros(n), DT) == 0.0
    assert M.tilt_false_cue_frac(np.full(n, edge + 0.05), np.zeros(n), DT) == 1.0
    # a tilt the aircraft's own surge matches is no error; the aircraft's surge at engage is the reference
    step = np.where(np.arange(n) >= 600, 8.0, 0.0)
    fx = 1.4 + g * np.sin(np.radians(step))
    assert M.tilt_false_cue_frac(step, fx, DT) == pytest.approx(0.0, abs=1e-12)
    assert M.tilt_false_cue_frac(step, np.full(n, 1.4), DT) > 0.8
    # an aircraft surge the other way makes the tilt as false; a missing surge cue alone is not a false one
    assert M.tilt_false_cue_frac(step, 1.4 - g * np.sin(np.radians(step)), DT) > 0.8
    assert M.tilt_false_cue_frac(np.zeros(n), fx, DT) == 0.0


def test_jerk_exceedance_of_a_specific_force_ramp():
    """|f[k] - f[k - m]| = j m dt for a ramp of slope j: above 0.17 m/s^2 on every frame from m, or on none."""
    n = 3600
    m = round(M.OTOLITH_TAU_S_S / DT)
    j_edge = M.PERCEPTION_THRESHOLD_MPS2 / (m * DT)
    t = DT * np.arange(n)
    assert M.jerk_exceed_frac(1.02 * j_edge * t, DT) == pytest.approx((n - m) / n, rel=1e-12)
    assert M.jerk_exceed_frac(0.98 * j_edge * t, DT) == 0.0


def test_phase_defect_across_the_sinacori_schroeder_bands():
    np.testing.assert_allclose(M.phase_defect(np.array([0.0, 10.0, 20.0, 30.0, -30.0, 40.0, 95.0])),
                               [0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0])


def test_composite_is_the_weighted_mean_of_its_parts():
    parts = {k: 0.0 for k in M.COMPOSITE_WEIGHTS}
    assert M.cue_defect_score(parts) == 0.0
    assert M.cue_defect_score({k: 1.0 for k in parts}) == pytest.approx(1.0)
    # false cues and the stops weigh twice a missing cue: 2+2+2+2+1+1+1 = 11 in all
    assert M.cue_defect_score(parts | {"limit_time_frac": 0.5}) == pytest.approx(2 * 0.5 / 11)
    assert M.cue_defect_score(parts | {"jerk_exceed_frac": 0.5}) == pytest.approx(0.5 / 11)


def test_excursion_and_end_pitch():
    theta = np.concatenate((np.linspace(0, -7.5, 50), np.linspace(-7.5, 3.0, 50)))
    assert M.max_abs(theta) == 7.5
    assert M.end_value(theta) == 3.0


# ---------------------------------------------------------------- run_metrics


def frame_table(n_cfg=None, seed=0):
    """A synthetic closed-loop frame table: the cab a washed-out, scaled, delayed aircraft a_z."""
    x = 3.0 * noise(seed=seed, cutoff_hz=2.0)
    taus = [0.3, 1.0, 3.0] if n_cfg else [1.0]
    cols = []
    for i, tau in enumerate(taus):
        cab = delayed(washout(x, tau), 3 + i) / 50.0
        cmd = washout(x, tau) * 0.1
        cols.append({"az_cab_fps2": cab - M.G_FPS2, "azhf_fps2": cmd, "accel_filt_g": delayed(0.2 * cmd, 15) / M.G_FPS2,
                     "theta_cmd_deg": 10.0 * np.tanh(cmd), "theta_meas_deg": delayed(10.0 * np.tanh(cmd), 2)})
    table = {"az_fps2": x - M.G_FPS2}
    for k in cols[0]:
        table[k] = np.stack([c[k] for c in cols], axis=1) if n_cfg else cols[0][k]
    return table


def test_run_metrics_columns_and_types():
    one = M.run_metrics(frame_table(), DT)
    assert tuple(one) == M.METRIC_NAMES
    assert M.METRIC_NAMES[:14] == ("corr_az", "gain_az_scaled", "lag_az_ms", "corr_cmd_meas", "meas_over_cmd", "gain_1rad",
                                   "phase_1rad_deg", "fidelity", "perceived_err_rms", "false_cue_frac",
                                   "limit_time_frac", "max_pitch_deg", "end_pitch_deg", "jerk_rms")
    assert isinstance(one["fidelity"], str) and one["fidelity"] in M.FIDELITY_LEVELS
    assert all(isinstance(v, float) for k, v in one.items() if k != "fidelity")
    assert one["gain_az_scaled"] == pytest.approx(M.regression_gain(frame_table()["az_fps2"] / 50.0,
                                                             frame_table()["az_cab_fps2"]), rel=1e-12)
    # the Sinacori-Schroeder region is read on the gain scaled by Sc1 (the cab is 1/50 of the washout)
    gain, phase, coh = M.frequency_response(frame_table()["az_fps2"], frame_table()["az_cab_fps2"], DT)
    assert one["fidelity_gain_scaled"] == pytest.approx(50.0 * gain, rel=1e-12)
    assert one["fidelity"] == M.fidelity_region(50.0 * gain, phase, coh)
    assert one["meas_over_cmd"] == pytest.approx(0.2, rel=0.02)
    assert one["lag_cmd_meas_ms"] == pytest.approx(250.0, abs=1.0)


def test_fidelity_region_of_the_scaled_cue():
    """A cab giving 1/Sc1 of a slow washout of the aircraft is the scaled cue the design asks for: ``high`` on
    the gain scaled by Sc1, where the unscaled gain (0.02) would be ``low`` for every configuration."""
    x = 3.0 * noise(cutoff_hz=5.0)
    table = {"az_fps2": x - M.G_FPS2, "az_cab_fps2": washout(x, 10.0) / 50.0 - M.G_FPS2, "azhf_fps2": x,
             "accel_filt_g": x / M.G_FPS2, "theta_meas_deg": np.zeros(T)}
    r = M.run_metrics(table, DT, M.Limits(sc1=50.0))
    assert r["fidelity"] == "high" and r["fidelity_gain_scaled"] == pytest.approx(0.995, abs=0.03)
    assert M.fidelity_region(r["gain_1rad"], r["phase_1rad_deg"], r["coherence_1rad"]) == "low"


def test_batch_columns_equal_single_runs():
    batch = frame_table(n_cfg=3)
    got = M.run_metrics(batch, DT, M.Limits(sc1=np.array([50.0, 50.0, 50.0])))
    for i in range(3):
        single = M.run_metrics({k: (v if v.ndim == 1 else v[:, i]) for k, v in batch.items()}, DT)
        for name in M.METRIC_NAMES:
            if name == "fidelity":
                assert got[name][i] == single[name]
            else:
                assert got[name][i] == pytest.approx(single[name], rel=1e-9, abs=1e-12), name


def test_open_loop_table_has_no_cab_metrics():
    table = frame_table()
    del table["az_cab_fps2"], table["theta_meas_deg"]
    r = M.run_metrics(table, DT)
    assert math.isnan(r["corr_az"]) and r["fidelity"] == ""
    assert r["max_pitch_deg"] == pytest.approx(np.abs(table["theta_cmd_deg"]).max())
    assert r["lag_cmd_meas_ms"] == pytest.approx(250.0, abs=1.0)
