"""The MPC's prediction model against the plant it predicts, and its condensed matrices against
a second construction (unit responses simulated step by step)."""

from __future__ import annotations

import numpy as np
import pytest

from cueing.constants import D2R, G_FPS2
from cueing.mpc.model import block_edges, pitch_model, predict, roll_model
from cueing.plant import PlantConfig, SensorConfig, build_plant
from cueing.plant.kernel import plant_step
from cueing.tables import PLANT_OUTPUTS, PLANT_STATE

DT = 1.0 / 60.0


def test_the_servo_models_step_as_the_plant_kernel_and_the_cue_has_its_sign():
    """A small command sequence (inside every limit) through ``plant_step`` and through the
    model's own frame ZOH gives the same angles and rates; the cab's a_z deviation from -g is
    -L alpha D2R to first order (the kernel's -(L alpha D2R - h w^2 + g cos theta cos phi))."""
    pc = PlantConfig(sensor=SensorConfig(noise_v_rms=0.0, adc_bits=0))
    base = build_plant(pc, DT)
    pitch, roll = pitch_model(pc), roll_model(pc)
    (ap, bp), (ar, br) = pitch.servo_discrete(DT), roll.servo_discrete(DT)
    rng = np.random.default_rng(3)
    theta_c = np.cumsum(rng.normal(0.0, 0.02, 90))  # deg, small and slow
    phi_c = np.cumsum(rng.normal(0.0, 0.02, 90))
    ps, y = base.initial_state(), np.zeros(PLANT_OUTPUTS.size)
    xp, xr = np.zeros(4), np.zeros(2)
    r = PLANT_STATE.row
    for k in range(theta_c.size):
        plant_step(base.params, ps, theta_c[k] * pc.pitch_v_per_deg, phi_c[k] * pc.roll_v_per_deg, 0.0, k, y)
        xp = ap @ xp + bp[:, 0] * theta_c[k]
        xr = ar @ xr + br[:, 0] * phi_c[k]
        np.testing.assert_allclose([ps[r["theta_deg"]], ps[r["theta_dot_dps"]]], xp[2:], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose([ps[r["phi_deg"]], ps[r["phi_dot_dps"]]], xr, rtol=1e-9, atol=1e-12)
        z = np.r_[theta_c[k], 0.0, xp]  # the cue reads the servo part only
        cue = pitch.c["cue_fps2"] @ z
        second_order = G_FPS2 * ((xp[2] * D2R) ** 2 + (xr[0] * D2R) ** 2) / 2 + 1e-9
        assert abs((y[PLANT_OUTPUTS.row["az_cab_fps2"]] + G_FPS2) - cue) <= second_order
    assert np.ptp(theta_c) > 0.1


def _simulated(model, h_s, steps, moves, name):
    """(Phi, G) by simulation: outputs of unit initial states, and of a unit move on each block."""
    from scipy.linalg import expm

    n = model.n
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = model.a, model.b[:, 0]
    e = expm(big * h_s)
    ad, bd = e[:n, :n], e[:n, n]
    c = model.c[name]
    edges = block_edges(steps, moves)
    phi = np.zeros((steps, n))
    for i in range(n):
        z = np.eye(n)[i]
        for j in range(steps):
            z = ad @ z
            phi[j, i] = c @ z
    g = np.zeros((steps, moves))
    for b in range(moves):
        z = np.zeros(n)
        for j in range(steps):
            z = ad @ z + bd * (1.0 if edges[b] <= j < edges[b + 1] else 0.0)
            g[j, b] = c @ z
    return phi, g


@pytest.mark.parametrize("make", [pitch_model, roll_model])
def test_condensed_prediction_equals_the_simulated_unit_responses(make):
    model = make(PlantConfig())
    pred = predict(model, 1.5, 15, 6)
    for name in ("cue_fps2", "angle_deg", "cmd_rate_dps", "accel_dps2"):
        phi, g = _simulated(model, 0.1, 15, 6, name)
        scale = max(np.abs(g).max(), 1e-12)
        np.testing.assert_allclose(pred.phi[name], phi, atol=1e-9 * max(np.abs(phi).max(), 1.0))
        np.testing.assert_allclose(pred.gamma[name], g, atol=1e-9 * scale)


def test_blocks_cover_the_horizon_once_and_grow():
    for steps, moves in ((20, 8), (20, 20), (7, 1), (400, 13)):
        e = block_edges(steps, moves)
        assert e[0] == 0 and e[-1] == steps and len(e) == moves + 1
        lengths = np.diff(e)
        assert (lengths >= 1).all() and lengths[-1] >= lengths[0]
