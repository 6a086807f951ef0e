"""The MPC's perception option (``mpc.perception``) and the perception models' one declaration
(``cueing.perception``): the augmented prediction against filtering the plain prediction, the
perceived references' frame-to-frame state, the unconstrained solution against least squares, the
travel in a closed-loop run, and the metrics' filters against the published transfer functions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from cueing.config import LimitsConfig
from cueing.constants import G_FPS2
from cueing.mpc.algorithm import _PerceivedReference
from cueing.mpc.model import block_edges, perceive, pitch_model, predict, roll_model
from cueing.perception import CANAL, OTOLITH
from cueing.plant import PlantConfig, build_plant
from cueing.host import HostGroup
from cueing.systems import ClosedLoop, algorithm, plant
from cueing.tables import METRICS, OUTPUTS, PLANT_OUTPUTS
from flightsim.fidelity import metrics as M
from test_mpc import DT, FAULT, THETA_MEAS, TH, _cfg, _level
from test_mpc_model import _simulated

PHI_MEAS = PLANT_OUTPUTS.row["phi_meas_deg"]

# the published models, written out here (Young & Meiry 1968; Telban & Cardullo 2005)
OTOLITH_TF = ([0.4 * 13.2, 0.4], [5.33 * 0.66, 5.33 + 0.66, 1.0])
CANAL_TF = ([5.73 * 80.0, 0.0, 0.0], [5.73 * 80.0, 5.73 + 80.0, 1.0])


def _zoh_filter(tf, h_s):
    """(b, a) of the ZOH discretisation of ``tf`` at ``h_s`` (``scipy.signal.cont2discrete``)."""
    b, a, _ = signal.cont2discrete(tf, h_s, method="zoh")
    return np.ravel(b), np.ravel(a)


@pytest.mark.parametrize("make, source, tf, published", [
    (pitch_model, "cue_fps2", OTOLITH, OTOLITH_TF), (roll_model, "p_dps", CANAL, CANAL_TF)])
def test_the_augmented_prediction_is_the_plain_one_through_the_discrete_filter(make, source, tf, published):
    """Y_perceived = Phi z0 + G u of the augmented model equals lfilter(H_d) on the unaugmented
    predicted samples [y_0, y_1 .. y_N] (filter at rest), H_d the ZOH discretisation of the published
    transfer function at the MPC step."""
    base = make(PlantConfig())
    model = perceive(base, source, tf, "perceived")
    horizon_s, steps, moves = 6.0, 30, 7
    h = horizon_s / steps
    plain, aug = predict(base, horizon_s, steps, moves), predict(model, horizon_s, steps, moves)
    rng = np.random.default_rng(3)
    z0 = rng.normal(size=base.n) * 2.0
    u = rng.normal(size=moves) * 20.0
    y = np.r_[base.c[source] @ z0, plain.phi[source] @ z0 + plain.gamma[source] @ u]
    za = np.r_[z0, np.zeros(model.n - base.n)]
    perceived = aug.phi["perceived"] @ za + aug.gamma["perceived"] @ u
    b, a = _zoh_filter(published, h)
    expected = signal.lfilter(b, a, y)[1:]
    np.testing.assert_allclose(perceived, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert np.abs(expected - y[1:]).max() > 0.05 * np.abs(y).max()  # the filter changes the cue
    for name in ("cmd_deg", "angle_deg", source):  # the plain outputs are unchanged
        np.testing.assert_allclose(aug.phi[name] @ za + aug.gamma[name] @ u,
                                   plain.phi[name] @ z0 + plain.gamma[name] @ u, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("tf, published", [(OTOLITH, OTOLITH_TF), (CANAL, CANAL_TF)])
def test_the_perceived_reference_carries_its_state_frame_to_frame(tf, published):
    """With the MPC step equal to the frame, stepping the reference K frames then predicting N
    samples equals one lfilter over the whole sequence."""
    steps, k = 25, 140
    ref = _PerceivedReference(tf, DT, steps, DT)
    r = np.sin(np.arange(k + steps + 1) * DT * 1.3) + 0.5
    for i in range(k):
        ref.step(r[i])
    ref.horizon(r[k], r[k + 1:])
    b, a = _zoh_filter(published, DT)
    np.testing.assert_allclose(ref.out, signal.lfilter(b, a, r)[k + 1:], rtol=1e-9, atol=1e-12)


def test_with_perception_the_unconstrained_mpc_is_the_least_squares_solution():
    """No constraint binds: the moves minimise |H_d(y) - r|^2 w_az + the neutral, rate and effort
    terms, H_d(y) built by lfilter on independently simulated unit responses of the plain model."""
    wide = PlantConfig(pitch_max_deg=89.0, pitch_min_deg=-89.0, pitch_rate_max_dps=1e6)
    cfg = _cfg(plant_cfg=wide, limits=LimitsConfig(pitch_min_deg=-89.0, pitch_max_deg=89.0, volt_limit_v=10.0),
               accel_max_dps2=1e6, az_washout_rad_s=0.0, horizon_s=2.0, steps=20, moves=8, neutral_weight=1e-2,
               rate_weight=1e-3, perception=True)
    inst = algorithm("mpc").make(cfg, DT)
    m, axis = cfg.mpc, inst.pitch
    base = pitch_model(cfg.plant)
    z0 = np.array([0.15, -0.2, 0.03, 0.4, 0.12, -0.3])  # small: the plan stays inside the travel
    axis.z[:] = 0.0
    axis.z[:6] = z0
    r = np.linspace(-0.2, 0.1, m.steps)  # a perceived cue reference over the horizon, ft/s^2
    v0 = axis.solve((r,))
    h = m.horizon_s / m.steps
    b, a = _zoh_filter(OTOLITH_TF, h)
    cue_phi, cue_g = _simulated(base, h, m.steps, m.moves, "cue_fps2")
    free = signal.lfilter(b, a, np.r_[base.c["cue_fps2"] @ z0, cue_phi @ z0])[1:]
    per_g = signal.lfilter(b, a, np.vstack([np.zeros(m.moves), cue_g]), axis=0)[1:]
    ang_phi, ang_g = _simulated(base, h, m.steps, m.moves, "angle_deg")
    rate_phi, rate_g = _simulated(base, h, m.steps, m.moves, "cmd_rate_dps")
    lengths = np.diff(block_edges(m.steps, m.moves)).astype(float)
    hess = (m.az_weight * per_g.T @ per_g + m.neutral_weight * ang_g.T @ ang_g + m.rate_weight * rate_g.T @ rate_g
            + m.effort_weight * np.diag(lengths))
    grad = (m.az_weight * per_g.T @ (free - r) + m.neutral_weight * ang_g.T @ (ang_phi @ z0)
            + m.rate_weight * rate_g.T @ (rate_phi @ z0))
    u = -np.linalg.solve(hess, grad)
    np.testing.assert_allclose(axis.x[:m.moves], u, rtol=1e-6, atol=1e-6 * np.abs(u).max())
    assert v0 == axis.x[0] and abs(axis.x[-1]) < 1e-9  # no slack
    assert np.abs(u).max() > 1.0


def test_with_perception_a_hard_run_stays_inside_the_travel():
    """A 1.5 g pull-up held for 8 s at gain 1 and a rolling sine: the cab never reaches a stop nor
    a command its clamp, and no solve fails."""
    frames = 900
    inputs = _level(frames)
    inputs[60:540, 2] -= 1.5 * G_FPS2
    t = np.arange(frames) * DT
    inputs[:, 1] = 12.0 * np.sin(0.8 * t)  # a_y, ft/s^2
    inputs[:, 3] = 30.0 * np.sin(0.5 * t)  # p, deg/s
    cfg = _cfg(az_gain=1.0, p_gain=1.0, p_weight=1.0, perception=True)
    base = build_plant(cfg.plant, DT)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], DT, base.params[None, :],
                      base.initial_state())
    out, fb = np.zeros((1, frames, OUTPUTS.size)), np.zeros((1, frames, PLANT_OUTPUTS.size))
    group.run(inputs, out, fb)
    inst = group.instances[0]
    pmin, pmax, rmax, _ = inst.limits
    theta, phi = fb[0, :, THETA_MEAS], fb[0, :, PHI_MEAS]
    assert (theta < cfg.plant.pitch_max_deg).all() and (theta > cfg.plant.pitch_min_deg).all()
    assert (np.abs(phi) < cfg.plant.roll_max_deg).all()
    assert (out[0, :, TH] < pmax).all() and (out[0, :, TH] > pmin).all()
    assert group.metrics[0, METRICS.row["frames_pitch_clamped"]] == 0
    assert inst.failures == 0 and (out[0, :, FAULT] == 0).all()
    assert np.ptp(out[0, :, TH]) > 2.0 and np.ptp(phi) > 2.0  # both axes move


def test_the_metrics_perception_filters_are_the_published_transfer_functions():
    """perceived_error_rms of a fixed signal equals the RMS of the otolith's continuous response
    (``scipy.signal.lsim`` of the published H_oto at a fine step), and the canal filter's response at
    1 rad/s is the published H_scc's (Tustin: within (w dt)^2/12)."""
    t = np.arange(0.0, 60.0, DT)
    f_mps2 = 2.0 * np.sin(1.0 * t) + 0.7 * np.sin(0.3 * t)  # starts at 0: the filter starts at rest
    fine = np.linspace(0.0, t[-1], 20 * (t.size - 1) + 1)
    _, y, _ = signal.lsim(OTOLITH_TF, 2.0 * np.sin(fine) + 0.7 * np.sin(0.3 * fine), fine)
    expected = np.sqrt(np.mean(y[::20] ** 2))
    got = M.perceived_error_rms(f_mps2, np.zeros_like(f_mps2), DT)
    assert got == pytest.approx(expected, rel=1e-4)
    b, a = M.canal_filter(DT)
    _, hd = signal.freqz(b, a, worN=[1.0 * DT])
    _, hc = signal.freqs(*CANAL_TF, worN=[1.0])
    assert abs(hd[0] - hc[0]) < 1e-4 * abs(hc[0])
