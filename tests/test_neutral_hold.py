"""The base holds neutral on still input (issue 6 item 2).

Straight and level, a_z = -g at the preset's dynamic pressure, the default plant
in the loop: every preset (and ``final`` at both conditions) within 2 deg over
180 s for every seed tried; the mechanism (DC accelerometer error after the
8-sample start-up bias -> constant pitch rate R2D/XMP Sc2 g Sc1 g_per_v KP tau_IL
per volt) checked against an independent computation of the bias error from the
noise stream; and the long-run remedy within 1 deg over 30 min with 5 mV noise
and a 2e-4 V/sqrt(s) drift. All configurations of a check run in one lockstep
batch per dynamic pressure.
"""

import dataclasses

import numpy as np
import pytest

from cueing.batch import METRIC_NAMES, N_METRICS, run_closed_loop
from cueing.constants import G_FPS2, R2D
from cueing.core import compile_params
from cueing.layout import N_OUTPUTS, O_THETA_CMD_DEG, U_AZ_FPS2, U_QBAR_PSF
from cueing.plant import N_OUT, build_plant, normal_pair
from cueing.presets import LISTING_EXACT, load_config, thesis_preset_names

DT = 1.0 / 60.0
QBAR = {"fc1": 134.0, "fc2": 411.0}
SEEDS = range(6)
LONG_SENSOR = {"noise_v_rms": 5e-3, "drift_v_per_sqrt_s": 2e-4}


def conditions():
    for name in thesis_preset_names():
        if name == "final":
            yield name, QBAR["fc1"]
            yield name, QBAR["fc2"]
        else:
            yield name, QBAR[name.split("/")[0]]


def sensor(cfg, **kw):
    s = dataclasses.replace(cfg.plant.sensor, **kw)
    return dataclasses.replace(cfg, plant=dataclasses.replace(cfg.plant, sensor=s))


TRIM_AZ_FPS2 = {134.0: -31.832, 411.0: -32.100}  # `flightsim trim` at FC I (205 KTAS, 2,000 ft) and FC II


def still(cases, seconds, az_fps2=None):
    """Worst |theta_cmd| per case [(cfg, qbar)] on still level input (the kernel's running
    maximum, so no frame is stored; the cab follows these slow commands through its
    unity-gain servo)."""
    n = int(round(seconds / DT))
    worst = np.zeros(len(cases))
    for qbar in sorted({q for _, q in cases}):
        rows = [i for i, (_, q) in enumerate(cases) if q == qbar]
        P = np.stack([compile_params(cases[i][0], DT) for i in rows])
        plants = [build_plant(cases[i][0].plant, DT) for i in rows]
        u = np.zeros((n, 5))
        u[:, U_AZ_FPS2] = -G_FPS2 if az_fps2 is None else az_fps2[qbar]
        u[:, U_QBAR_PSF] = qbar
        m = np.zeros((len(rows), N_METRICS))
        run_closed_loop(P, np.stack([p.params for p in plants]), plants[0].initial_state(), u,
                        np.zeros((len(rows), 0, N_OUTPUTS)), np.zeros((len(rows), 0, N_OUT)), m)
        worst[rows] = m[:, METRIC_NAMES.index("max_abs_theta_cmd_deg")]
    return worst


@pytest.mark.parametrize("az", [None, TRIM_AZ_FPS2], ids=["minus_g", "trim"])
def test_every_preset_holds_neutral_for_180_s_with_the_default_plant(az):
    """Still level flight at -g and at each condition's trimmed a_z (-g cos alpha: the listing's
    AZP/g + 1 would ramp FC I onto its stop; the engage reference starts from it)."""
    conds = list(conditions())
    assert len(conds) == 24  # 22 thesis presets, final at both conditions
    cases = [(sensor(load_config(n), seed=s), q) for n, q in conds for s in SEEDS]
    worst = still(cases, 180.0, az)
    labels = [(n, q, s) for n, q in conds for s in SEEDS]
    beyond = [(labels[i], round(w, 2)) for i, w in enumerate(worst) if w >= 2.0]
    assert not beyond, f"beyond 2 deg of neutral: {beyond}"


def _bias_error_v(seed, noise_v, cfg):
    """DC error the start-up bias leaves: minus the mean noise of the bias samples.

    Sample k of the plant (frame k of the core) carries noise noise_v * first of
    normal_pair(seed, k); the core averages frames J0, J0 + stride, ... (8 samples).
    """
    a = cfg.accel
    frames = a.bias_first_frame + a.bias_stride_frames * np.arange(a.bias_samples)
    return -noise_v * np.mean([normal_pair(float(seed), int(k))[0] for k in frames])


def test_the_start_up_bias_error_ramps_pitch_at_the_predicted_rate():
    """Without converter and with the previous 0.1 mV noise, fc1/af2-2 ramps at
    R2D/XMP Sc2 g Sc1 g_per_v KP tau_IL deg/s per volt of bias error: the
    mechanism the default sensor must respect. The seed with the largest bias
    error of 40 is taken so that the ramp dominates the noise's own random walk. The listing's
    chain: the default neutral return is what stops this ramp."""
    cfg0 = load_config("fc1/af2-2", LISTING_EXACT)
    noise = 1e-4
    seed = max(range(40), key=lambda s: abs(_bias_error_v(s, noise, cfg0)))
    err_v = _bias_error_v(seed, noise, cfg0)
    cfg = sensor(cfg0, noise_v_rms=noise, adc_bits=0, seed=seed)
    h = cfg.heave
    # volts -> code g (g_per_v) -> error ft/s^2 (g Sc1) -> AMOTZ (Sc2 KP) -> washout area (tau) -> deg/s
    # sign: a positive error reads the cab as accelerating up (ACCZ more negative): e > 0, nose down
    rate = -R2D / cfg.limits.xmp_ft * h.sc2 * G_FPS2 * h.sc1 * cfg.accel.g_per_v * h.kp * h.tau_il_s * err_v
    n = int(round(60.0 / DT))
    u = np.zeros((n, 5))
    u[:, U_AZ_FPS2] = -G_FPS2
    u[:, U_QBAR_PSF] = QBAR["fc1"]
    plant = build_plant(cfg.plant, DT)
    out = np.zeros((1, n, N_OUTPUTS))
    run_closed_loop(compile_params(cfg, DT)[None], plant.params[None], plant.initial_state(), u, out,
                    np.zeros((1, n, N_OUT)), np.zeros((1, N_METRICS)))
    t = np.arange(n) * DT
    th = out[0, :, O_THETA_CMD_DEG]
    lim = cfg.limits
    w = (t >= 10.0) & (th > lim.pitch_min_deg + 0.5) & (th < lim.pitch_max_deg - 0.5)  # settled, unclamped
    slope = np.polyfit(t[w], th[w], 1)[0]
    assert abs(rate) > 0.1
    assert slope == pytest.approx(rate, rel=0.06)


# Remedies beyond the thesis (docs/cueing.md, "Neutral hold"); the worst presets of the
# 180 s table need the stronger one.
REMEDY = ("heave.washout_order=3",)
STRONG = ("heave.washout_order=3", "heave.washout_wb_rad_s=8", "heave.washout_zeta=3")


@pytest.mark.parametrize("names,overrides", [
    (("final",), REMEDY),
    (("fc1/af2-1", "fc1/af2-2", "fc2/af2-2", "fc2/af2-3"), STRONG),
])
def test_the_remedy_holds_1_deg_for_30_minutes_with_5_mV_noise_and_drift(names, overrides):
    conds = [(n, q) for n, q in conditions() if n in names]
    cases = [(sensor(load_config(n, overrides), seed=s, **LONG_SENSOR), q) for n, q in conds for s in range(3)]
    thesis = [(sensor(load_config(n, LISTING_EXACT), seed=0, **LONG_SENSOR), q) for n, q in conds]
    worst = still(cases + thesis, 1800.0)
    k = len(cases)
    assert np.all(worst[:k] < 1.0), worst[:k]
    assert np.all(worst[k:] > 5.0)  # the listing's washout does not hold: the remedy is what holds
