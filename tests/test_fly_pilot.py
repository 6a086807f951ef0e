"""The human-operator model against McRuer's crossover model, measured as a
describing function from a simulated compensatory tracking run (sum of sines,
remnant on), the way the pilot-modelling literature measures real pilots."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cueing.errors import ConfigError
from flightsim.fly.pilot import Operator, OperatorParams

DT_S = 1.0 / 60.0
N = 2 ** 13                      # 136.5 s of tracking
BINS = np.array([3, 5, 8, 13, 21, 34, 55, 89, 144, 233])   # forcing bins: 0.14 .. 10.7 rad/s


def _track(params: OperatorParams, k_c: float, order: int = 1, seed: int = 1):
    """Pilot closing the loop on Y_c = k_c/s^order (rate or acceleration command);
    returns the forcing frequencies and the measured Y_p Y_c there."""
    w = 2 * np.pi * BINS / (N * DT_S)
    amp = np.where(w < 2.0, 1.0, 0.2)           # the usual shelf: small high-frequency components
    phase = np.random.default_rng(7).uniform(0, 2 * np.pi, len(w))
    t = np.arange(N) * DT_S
    forcing = (amp[:, None] * np.sin(w[:, None] * t + phase[:, None])).sum(axis=0)
    op = Operator(params, DT_S, N, seed)
    m = v = 0.0
    e = np.empty(N)
    y = np.empty(N)
    for k in range(N):
        e[k] = forcing[k] - m
        u = op.step(e[k])
        y[k] = m
        if order == 1:
            m += k_c * u * DT_S                 # exact for u held over the frame
        else:
            m += v * DT_S + k_c * u * DT_S * DT_S / 2.0
            v += k_c * u * DT_S
    E, Y = np.fft.rfft(e), np.fft.rfft(y)
    return w, Y[BINS] / E[BINS]


def _crossover(w, h):
    mag = np.log(np.abs(h))
    i = int(np.nonzero((mag[:-1] > 0) & (mag[1:] <= 0))[0][0])
    f = mag[i] / (mag[i] - mag[i + 1])
    wc = math.exp(math.log(w[i]) + f * (math.log(w[i + 1]) - math.log(w[i])))
    ph = np.unwrap(np.angle(h))
    pm = math.degrees(ph[i] + f * (ph[i + 1] - ph[i])) + 180.0
    return wc, (pm + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("params,k_c,order", [
    # rate command (K/s): the pilot is nearly a pure gain
    (OperatorParams(gain=0.6, delay_s=0.25, neuromuscular_s=0.1, remnant_std=0.05), 5.0, 1),
    # acceleration command (K/s^2): the pilot must generate lead
    (OperatorParams(gain=0.4, lead_s=1.2, lag_s=0.05, delay_s=0.25, neuromuscular_s=0.1, remnant_std=0.02), 4.0, 2),
])
def test_crossover_and_phase_margin_measured_from_a_tracking_run(params, k_c, order):
    w, h = _track(params, k_c, order)
    wc, pm = _crossover(w, h)
    # the continuous model, evaluated independently: |Y_p Y_c| = 1
    def open_loop(x):
        return params.frequency_response(np.array([x]))[0] * k_c / (1j * x) ** order
    wc_model = brentq(lambda x: abs(open_loop(x)) - 1.0, 0.1, 20.0)
    pm_model = (math.degrees(np.angle(open_loop(wc_model))) + 360.0) % 360.0 - 180.0
    assert wc == pytest.approx(wc_model, rel=0.08)
    # the discrete loop lags the continuous one by about half a frame (ZOH) at crossover
    assert pm == pytest.approx(pm_model - math.degrees(wc_model * DT_S / 2), abs=4.0)
    # McRuer's crossover regime for a rate-command element: a few rad/s, a positive margin
    assert 1.5 < wc < 6.0 and 15.0 < pm < 70.0


def test_pure_gain_pilot_on_k_over_s_is_the_crossover_model():
    # Y_p = K (delay and lag only): Y_p Y_c = K k_c e^{-tau s}/s(T_N s + 1); crossover ~ K k_c
    p = OperatorParams(gain=0.5, delay_s=0.2, neuromuscular_s=0.02)
    w, h = _track(p, 6.0)
    wc, pm = _crossover(w, h)
    assert wc == pytest.approx(3.0, rel=0.06)
    assert pm == pytest.approx(90.0 - math.degrees(3.0 * 0.2 + math.atan(3.0 * 0.02) + 3.0 * DT_S / 2), abs=4.0)


def test_delay_is_whole_frames_and_output_starts_at_the_trim():
    p = OperatorParams(gain=2.0, delay_s=0.25, neuromuscular_s=0.0)
    op = Operator(p, 0.05, 100, seed=0)
    op.reset(output=-0.1)
    out = [op.step(1.0) for _ in range(8)]
    # 0.25 s at 20 Hz is 5 frames: trim held for 5 frames, then the full gain
    assert out[:5] == [-0.1] * 5 and out[5] == pytest.approx(-0.1 + 2.0)


def test_remnant_is_seeded_and_has_the_stated_size():
    p = OperatorParams(gain=0.0, remnant_std=0.3, remnant_bw_rad_s=2.0)
    a = Operator(p, DT_S, 200_000, seed=3)
    b = Operator(p, DT_S, 200_000, seed=3)
    xa = np.array([a.step(0.0) for _ in range(200_000)])
    xb = np.array([b.step(0.0) for _ in range(200_000)])
    assert np.array_equal(xa, xb)
    assert np.std(xa[1000:]) == pytest.approx(0.3, rel=0.05)
    c = Operator(p, DT_S, 1000, seed=4)
    assert not np.array_equal(xa[:1000], [c.step(0.0) for _ in range(1000)])


@pytest.mark.parametrize("field,value", [("delay_s", 2.0), ("gain", math.nan), ("lag_s", -1.0),
                                         ("remnant_bw_rad_s", 0.0)])
def test_bad_parameters_name_the_field(field, value):
    p = OperatorParams(**{"gain": 1.0, field: value})
    with pytest.raises(ConfigError, match=rf"^pitch\.{field}:"):
        Operator(p, DT_S, 10, seed=0, where="pitch")


@pytest.mark.parametrize("scenario", ["fc1", "fc2"])
def test_scenario_pitch_pilot_on_the_f18_has_a_crossover_and_margin(scenario):
    # The scenario's pitch loop tracks a sum-of-sines attitude command on the JSBSim F/A-18 with its
    # CAS (the real controlled element); the describing function is measured at the forcing bins.
    from flightsim.aero.fdm import FDM
    from flightsim.fly.scenario import load_scenario

    sc = load_scenario(scenario)
    f = FDM("f18", 120.0)
    tr = f.trim(sc.receiver.ktas, sc.receiver.alt_ft)
    n = 2 ** 12                                   # 68 s at 60 Hz
    bins = np.array([3, 5, 8, 13, 21, 34, 55, 89])  # 0.28 .. 8.2 rad/s
    w = 2 * np.pi * bins / (n * DT_S)
    amp = np.where(w < 1.5, 1.0, 0.25)            # deg
    t = np.arange(n) * DT_S
    forcing = (amp[:, None] * np.sin(w[:, None] * t + np.random.default_rng(3).uniform(0, 6.3, len(w))[:, None])).sum(0)
    op = Operator(sc.pilot.pitch, DT_S, n, seed=1)
    e, y = np.empty(n), np.empty(n)
    for k in range(n):
        y[k] = f["attitude/theta-deg"] - tr.theta_deg
        e[k] = forcing[k] - y[k]
        f["fcs/elevator-cmd-norm"] = -op.step(e[k])   # aft stick is negative
        f.step(2)
    h = np.fft.rfft(y)[bins] / np.fft.rfft(e)[bins]
    wc, pm = _crossover(w, h)
    # McRuer's regime for attitude flying: crossover about 1 rad/s, a comfortable margin
    assert 0.5 < wc < 2.5, wc
    assert 25.0 < pm < 90.0, pm
