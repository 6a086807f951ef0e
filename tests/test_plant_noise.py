"""Accelerometer noise and drift: seeded, reproducible, independent of the batch row, with the
configured statistics."""

import math

import numpy as np
import pytest
from numba import njit

from cueing.plant import (
    N_OUT, OUT_ACCEL_MEAS_V, PlantConfig, SensorConfig, build_plant, normal_pair, plant_output,
    plant_step,
)
from cueing.plant.layout import NOISE_LANES, NOISE_SHARED

DT = 0.01


@njit
def run_batch(pp, ps, n_frames, out_rows):
    """The lead's batch pattern: rows of 2-D params/state, one kernel call per row and frame."""
    out = np.zeros(8)
    for k in range(n_frames):
        for i in range(pp.shape[0]):
            v = 0.05 * np.sin(0.02 * k + i)
            plant_step(pp[i], ps[i], v, -v, 0.5 * v, k, out)
            out_rows[i, k] = out[3]


def run_single(plant, n_frames, phase):
    ps = plant.initial_state()
    out = np.zeros(N_OUT)
    acc = np.zeros(n_frames)
    for k in range(n_frames):
        v = 0.05 * np.sin(0.02 * k + phase)
        plant_step(plant.params, ps, v, -v, 0.5 * v, k, out)
        acc[k] = out[OUT_ACCEL_MEAS_V]
    return acc


def noisy(seed, model="rigid-beam"):
    """Noise of 1 mV, well above the converter step, so every sample differs between seeds."""
    return build_plant(PlantConfig(model=model, sensor=SensorConfig(noise_v_rms=1e-3, seed=seed)), DT)


def test_batch_rows_see_the_noise_of_single_runs():
    plants = [noisy(5), noisy(5, "identified"), noisy(9), noisy(5, "lti")]
    pp = np.stack([p.params for p in plants])
    ps = np.stack([p.initial_state() for p in plants])
    n = 500
    rows = np.zeros((len(plants), n))
    run_batch(pp, ps, n, rows)
    for i, p in enumerate(plants):
        np.testing.assert_array_equal(rows[i], run_single(p, n, i))


def test_same_seed_same_noise_whatever_the_model_or_row():
    """At rest, accel volts differ between models only in the (zero) dynamic part."""
    a = [noisy(11, m) for m in ("rigid-beam", "identified")]
    outs = []
    for p in a:
        ps = p.initial_state()
        out = np.zeros(N_OUT)
        seq = []
        for k in range(300):
            plant_step(p.params, ps, 0.0, 0.0, 0.0, k, out)
            seq.append(out[OUT_ACCEL_MEAS_V])
        outs.append(seq)
    np.testing.assert_array_equal(outs[0], outs[1])


def test_seed_changes_the_noise_and_reruns_reproduce_it():
    a1 = run_single(noisy(1), 200, 0.0)
    a2 = run_single(noisy(1), 200, 0.0)
    b = run_single(noisy(2), 200, 0.0)
    np.testing.assert_array_equal(a1, a2)
    assert np.all(a1 != b)


def test_white_noise_statistics():
    rms = 0.005
    p = build_plant(PlantConfig(sensor=SensorConfig(noise_v_rms=rms, drift_v_per_sqrt_s=0.0,
                                                    sensitivity_v_per_g=0.1, seed=4)), DT)
    ps = p.initial_state()
    out = np.zeros(N_OUT)
    n = 40000
    x = np.empty(n)
    for k in range(n):
        plant_output(p.params, ps, k, out)
        x[k] = out[OUT_ACCEL_MEAS_V] - 0.1
    # standard error of the std estimate is rms/sqrt(2n) = 0.35 %
    assert np.std(x) == pytest.approx(rms, rel=0.02)
    assert abs(np.mean(x)) < 4 * rms / np.sqrt(n)
    assert abs(np.corrcoef(x[1:], x[:-1])[0, 1]) < 4 / np.sqrt(n)
    # Gaussian tails: fraction beyond 2 sigma is 4.55 %
    assert np.mean(np.abs(x) > 2 * rms) == pytest.approx(0.0455, abs=0.005)


def test_drift_is_a_random_walk_of_the_configured_density():
    d = 2e-4
    p = build_plant(PlantConfig(sensor=SensorConfig(noise_v_rms=0.0, drift_v_per_sqrt_s=d, seed=8)), DT)
    ps = p.initial_state()
    out = np.zeros(N_OUT)
    n = 40000
    x = np.empty(n)
    for k in range(n):
        plant_step(p.params, ps, 0.0, 0.0, 0.0, k, out)
        x[k] = out[OUT_ACCEL_MEAS_V]
    inc = np.diff(x)
    assert np.std(inc) == pytest.approx(d * np.sqrt(DT), rel=0.02)
    assert abs(np.corrcoef(inc[1:], inc[:-1])[0, 1]) < 4 / np.sqrt(n)


def test_normal_pair_components_are_independent_and_keyed_only_by_seed_and_index():
    a = np.array([normal_pair(3.0, k) for k in range(20000)])
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 4 / np.sqrt(20000)
    assert np.std(a, axis=0) == pytest.approx([1.0, 1.0], rel=0.03)
    assert normal_pair(3.0, 17) == normal_pair(3.0, 17)
    assert normal_pair(3.0, 17) != normal_pair(4.0, 17)


def _readings(sensor, n, pitch_v=0.0):
    p = build_plant(PlantConfig(sensor=sensor), DT)
    ps = p.initial_state()
    out = np.zeros(N_OUT)
    x = np.empty(n)
    for k in range(n):
        plant_step(p.params, ps, pitch_v, 0.0, 0.0, k, out)
        x[k] = out[OUT_ACCEL_MEAS_V]
    return x


def test_converter_step_is_the_span_over_the_codes():
    assert SensorConfig(adc_bits=16, adc_range_v=10.0).adc_lsb_v == 20.0 / 65536
    assert SensorConfig(adc_bits=24, adc_range_v=10.0).adc_lsb_v == pytest.approx(1.1920929e-6, rel=1e-7)
    assert SensorConfig(adc_bits=0).adc_lsb_v == 0.0


def test_converter_rounds_to_the_nearest_code_and_clips_at_its_range():
    lsb = 20.0 / 2**12
    analog = _readings(SensorConfig(noise_v_rms=1e-3, adc_bits=0, seed=3), 2000)
    coded = _readings(SensorConfig(noise_v_rms=1e-3, adc_bits=12, seed=3), 2000)
    np.testing.assert_array_equal(coded, lsb * np.floor(analog / lsb + 0.5))
    assert np.all(np.abs(coded - analog) <= lsb / 2 + 1e-15)
    # a 0.15 V/g sensor at rest reads 0.15 V: over a +-0.1 V range it clips at the top code
    top = _readings(SensorConfig(sensitivity_v_per_g=0.15, noise_v_rms=0.0, adc_bits=8, adc_range_v=0.1), 10)
    np.testing.assert_array_equal(top, 0.1 - 0.2 / 256)


def test_a_converter_without_dither_reads_a_still_cab_as_one_code():
    """Noise far below the step: every sample is the code nearest the analog value,
    so the start-up bias equals every later sample and leaves no DC error."""
    lsb = 20.0 / 2**16
    x = _readings(SensorConfig(noise_v_rms=2e-6, adc_bits=16, seed=1), 5000)
    np.testing.assert_array_equal(x, lsb * np.round(0.1 / lsb))


def test_a_dithered_converter_reads_the_analog_mean():
    """Noise of one step (the 24-bit default's regime is 0.4 step): the mean of the codes
    tracks the analog value to a small fraction of a step, wherever it sits between codes."""
    lsb = 20.0 / 2**24
    for frac in (0.0, 0.25, 0.5):
        offset = frac * lsb
        x = _readings(SensorConfig(noise_v_rms=lsb, offset_v=offset, adc_bits=24, seed=2), 40000)
        se = lsb * np.sqrt(1.0 + 1.0 / 12.0) / np.sqrt(40000)
        assert abs(np.mean(x) - (0.1 + offset)) < 4 * se + 0.01 * lsb


@njit
def _normal_pairs(seed, n):
    out = np.empty((n, 2))
    for k in range(n):
        out[k, 0], out[k, 1] = normal_pair(seed, k)
    return out


def test_normal_pair_is_standard_normal_and_white():
    """Box-Muller on the counter-based uniforms: the normal CDF at +-0.5 .. 3 sigma
    within 4 binomial standard errors, kurtosis 3, no correlation at lags 1-5."""
    n = 200_000
    a = _normal_pairs(6.0, n // 2).ravel()
    assert abs(np.mean(a)) < 4 / np.sqrt(n)
    assert np.var(a) == pytest.approx(1.0, abs=4 * np.sqrt(2.0 / n))
    for z in (-3.0, -2.0, -1.0, -0.5, 0.5, 1.0, 2.0, 3.0):
        want = 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))
        assert abs(np.mean(a <= z) - want) < 4 * np.sqrt(want * (1 - want) / n), z
    assert np.mean(a ** 4) == pytest.approx(3.0, abs=4 * np.sqrt(96.0 / n))
    for lag in range(1, 6):
        assert abs(np.corrcoef(a[lag:], a[:-lag])[0, 1]) < 4 / np.sqrt(n)
    assert np.all(np.isfinite(a)) and np.abs(a).max() < 7.0


def _drifting(seed, model="rigid-beam", noise_v_rms=0.0):
    return build_plant(PlantConfig(model=model, sensor=SensorConfig(noise_v_rms=noise_v_rms, drift_v_per_sqrt_s=1e-4,
                                                                    seed=seed)), DT)


@pytest.mark.parametrize("plants, how", [
    ([noisy(5), noisy(5, "identified"), noisy(9), noisy(5, "lti"), _drifting(2)] * 3, NOISE_LANES),
    ([noisy(7), _drifting(7, "identified", 1e-3), noisy(7, "lti"), _drifting(7)] * 4, NOISE_SHARED),
], ids=["seeds-per-lane", "one-seed"])
def test_block_plants_compute_what_single_plants_compute(plants, how):
    """plant_block_step (lanes of a workspace, vectorised) against plant_step per row, bit for bit:
    mixed models and noise, drift, more lanes than one vector; seeds that differ between lanes
    (each lane draws) or one seed for all (one draw per frame serves every lane)."""
    from cueing.core import new_block
    from cueing.layout import LANES
    from cueing.plant.kernel import WY, plant_block_load, plant_block_step, plant_block_store

    pp = np.stack([p.params for p in plants])
    ps = np.stack([p.initial_state() for p in plants])
    ps_rows = ps.copy()
    n = len(plants)
    w = new_block()
    ctx = plant_block_load(w, pp, ps, 0, n)
    assert ctx[1] == how
    cmd = tuple(k * LANES for k in range(3))  # three slots of lanes at the start of the workspace hold the commands
    out = np.zeros(N_OUT)
    for k in range(300):
        v = 0.05 * np.sin(0.02 * k + np.arange(n))
        w[cmd[0]:cmd[0] + n], w[cmd[1]:cmd[1] + n], w[cmd[2]:cmd[2] + n] = v, -v, 0.5 * v
        plant_block_step(w, n, cmd, k, ctx)
        for i, p in enumerate(plants):
            plant_step(p.params, ps_rows[i], v[i], -v[i], 0.5 * v[i], k, out)
            np.testing.assert_array_equal(w[WY + i:WY + i + N_OUT * LANES:LANES], out)
    plant_block_store(w, ps, 0, n)
    np.testing.assert_array_equal(ps, ps_rows)
