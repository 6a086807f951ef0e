"""The MPC cueing algorithm (``algorithm = "mpc"``) in the closed loop with the motion base:
its unconstrained solution against the closed-form LQ gain, a binding travel constraint, warm
start, the solver-failure and real-time fallbacks, preview, batch against single runs, settings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cueing.config import CueingConfig, LimitsConfig
from cueing.constants import G_FPS2
from cueing.errors import ConfigError
from cueing.host import HostGroup
from cueing.mpc.config import MpcConfig
from cueing.mpc.model import block_edges
from cueing.mpc.qp import make_solver
from cueing.plant import PlantConfig, build_plant
from cueing.systems import ClosedLoop, algorithm, plant
from cueing.tables import METRICS, OUTPUTS, PLANT_OUTPUTS
from test_mpc_model import _simulated  # the prediction built apart, by simulation

DT = 1.0 / 60.0
TH = OUTPUTS.row["theta_cmd_deg"]
FAULT = OUTPUTS.row["fault"]
THETA_MEAS = PLANT_OUTPUTS.row["theta_meas_deg"]
AZ_CAB = PLANT_OUTPUTS.row["az_cab_fps2"]


def _cfg(name="mpc", plant_cfg=None, limits=None, **mpc):
    kw = dict(name=name, algorithm="mpc", mpc=MpcConfig(**mpc))
    if plant_cfg is not None:
        kw["plant"] = plant_cfg
    if limits is not None:
        kw["limits"] = limits
    return CueingConfig(**kw)


def _level(frames: int, qbar_psf: float = 300.0) -> np.ndarray:
    inputs = np.zeros((frames, 5))
    inputs[:, 2] = -G_FPS2
    inputs[:, 4] = qbar_psf
    return inputs


def _run(cfgs, inputs, future=None):
    base = build_plant(cfgs[0].plant, DT)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), cfgs, DT,
                      np.tile(base.params, (len(cfgs), 1)), base.initial_state())
    n, t = len(cfgs), inputs.shape[0]
    out, fb = np.zeros((n, t, OUTPUTS.size)), np.zeros((n, t, PLANT_OUTPUTS.size))
    group.run(inputs, out, fb, future=future)
    return group, out, fb


def test_unconstrained_mpc_equals_the_closed_form_lq_gain():
    """Huge travel, rates and accelerations: no constraint binds, and the QP's moves are the least
    squares u = -H^-1 F [z0; r] with H, F from independently simulated unit responses."""
    wide = PlantConfig(pitch_max_deg=89.0, pitch_min_deg=-89.0, pitch_rate_max_dps=1e6)
    cfg = _cfg(plant_cfg=wide, limits=LimitsConfig(pitch_min_deg=-89.0, pitch_max_deg=89.0, volt_limit_v=10.0),
               accel_max_dps2=1e6, az_washout_rad_s=0.0, horizon_s=2.0, steps=20, moves=8, neutral_weight=1e-2,
               rate_weight=1e-3)
    inst = algorithm("mpc").make(cfg, DT)
    m = cfg.mpc
    axis = inst.pitch
    z0 = np.array([1.5, -2.0, 0.3, 4.0, 1.2, -3.0])
    r = np.linspace(-2.0, 1.0, m.steps)  # a cue reference over the horizon, ft/s^2
    axis.z[:] = z0
    v0 = axis.solve((r,))
    h = m.horizon_s / m.steps
    model = axis.model
    cue_phi, cue_g = _simulated(model, h, m.steps, m.moves, "cue_fps2")
    ang_phi, ang_g = _simulated(model, h, m.steps, m.moves, "angle_deg")
    rate_phi, rate_g = _simulated(model, h, m.steps, m.moves, "cmd_rate_dps")
    edges = block_edges(m.steps, m.moves)
    lengths = np.diff(edges).astype(float)
    hess = (m.az_weight * cue_g.T @ cue_g + m.neutral_weight * ang_g.T @ ang_g + m.rate_weight * rate_g.T @ rate_g
            + m.effort_weight * np.diag(lengths))
    grad = (m.az_weight * cue_g.T @ (cue_phi @ z0 - r) + m.neutral_weight * ang_g.T @ (ang_phi @ z0)
            + m.rate_weight * rate_g.T @ (rate_phi @ z0))
    u = -np.linalg.solve(hess, grad)
    np.testing.assert_allclose(axis.x[:m.moves], u, rtol=1e-6, atol=1e-6 * np.abs(u).max())
    assert v0 == axis.x[0] and abs(axis.x[-1]) < 1e-9  # no slack
    assert np.abs(u).max() > 1.0  # the reference moves the cab


def test_a_sustained_az_step_binds_the_travel_and_the_cab_stays_inside_it():
    """A 1.5 g pull-up held for 8 s, cued at gain 1 through the default high-pass: the plans the QP
    returns reach the travel constraint (their least-squares solutions, constraints ignored, leave
    the travel), and the plant's cab never reaches a stop nor the command its clamp."""
    inputs = _level(900)
    inputs[60:540, 2] -= 1.5 * G_FPS2
    cfg = _cfg(az_gain=1.0)
    base = build_plant(cfg.plant, DT)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], DT, base.params[None, :],
                      base.initial_state())
    inst = group.instances[0]
    qp, solve = inst.pitch.qp, inst.pitch.solver.solve
    pred = inst.pitch.pred
    bound, beyond = [], []

    def watch(f, lower, upper):
        x, ok, its = solve(f, lower, upper)
        z0 = inst.pitch.z
        planned = pred.phi["cmd_deg"] @ z0 + pred.gamma["cmd_deg"] @ x[:qp.m]
        free = pred.phi["cmd_deg"] @ z0 + pred.gamma["cmd_deg"] @ qp.unconstrained()
        bound.append(planned.max())
        beyond.append(free.max())
        return x, ok, its

    inst.pitch.solver.solve = watch
    out, fb = np.zeros((1, 900, OUTPUTS.size)), np.zeros((1, 900, PLANT_OUTPUTS.size))
    group.run(inputs, out, fb)
    pmin, pmax = inst.limits[:2]
    top = pmax - cfg.mpc.limit_margin_deg
    assert max(bound) > top - 1e-3 and max(bound) < top + 0.05  # the plans ride the constraint
    assert max(beyond) > cfg.plant.pitch_max_deg + 5.0  # unconstrained, they would leave the travel
    theta = fb[0, :, THETA_MEAS]
    th_cmd = out[0, :, TH]
    assert (theta < cfg.plant.pitch_max_deg).all() and (theta > cfg.plant.pitch_min_deg).all()
    assert (th_cmd < pmax).all() and (th_cmd > pmin).all()
    assert group.metrics[0, METRICS.row["frames_pitch_clamped"]] == 0
    assert inst.failures == 0 and (out[0, :, FAULT] == 0).all()
    onset = fb[0, 60:90, AZ_CAB] + G_FPS2
    assert onset.min() < -1.0  # the pull-up is cued (z down: more negative) at its onset


@pytest.mark.parametrize("solver", ["daqp", "proxsuite"])  # OSQP: bench/mpc_speed.py
def test_warm_start_gives_the_same_solution_in_fewer_iterations(solver):
    """The QPs of a closed-loop run, solved again by a warm and a cold solver: the same optimum (cost
    and applied move); daqp (the default) in fewer iterations warm. ProxSuite's warm start does not
    save iterations at the tight tolerance this problem needs (docs/mpc.md)."""
    inputs = _level(240)
    inputs[30:, 2] += np.sin(np.arange(210) * DT * 4.0) * 8.0
    cfg = _cfg(solver="daqp", az_gain=0.3)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], DT,
                      build_plant(cfg.plant, DT).params[None, :], build_plant(cfg.plant, DT).initial_state())
    inst = group.instances[0]
    qp = inst.pitch.qp
    seen = []
    solve = inst.pitch.solver.solve

    def record(f, lower, upper):
        seen.append((f.copy(), lower.copy(), upper.copy()))
        return solve(f, lower, upper)

    inst.pitch.solver.solve = record
    group.run(inputs)
    warm, cold = make_solver(solver, qp, 10000, warm=True), make_solver(solver, qp, 10000, warm=False)
    its = {True: 0, False: 0}
    tol = 1e-6 if solver == "daqp" else 1e-2  # the problem is ill-conditioned in its late moves: compare costs

    def cost(x, f):
        return 0.5 * x @ qp.h @ x + f @ x

    for f, lo, hi in seen:
        xw, okw, iw = warm.solve(f, lo, hi)
        xc, okc, ic = cold.solve(f, lo, hi)
        assert okw and okc
        assert abs(cost(xw, f) - cost(xc, f)) <= tol * max(1.0, abs(cost(xc, f)))
        assert abs(xw[0] - xc[0]) <= tol * max(1.0, abs(xc[0]))  # the move applied
        its[True] += iw
        its[False] += ic
    if solver == "daqp":
        assert its[True] < its[False] / 2


def test_a_failing_solver_holds_the_last_command_then_fades_to_neutral():
    inputs = _level(600)
    inputs[30:, 2] -= 10.0
    cfg = _cfg(az_gain=0.5)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], DT,
                      build_plant(cfg.plant, DT).params[None, :], build_plant(cfg.plant, DT).initial_state())
    out = np.zeros((1, 600, OUTPUTS.size))
    group.run(inputs[:60], out[:, :60])
    inst = group.instances[0]
    n = inst.pitch.qp.nz
    inst.pitch.solver.solve = lambda f, lo, hi: (np.full(n, np.nan), True, 3)  # "optimal", but NaN
    group.run(inputs[60:], out[:, 60:])
    th, fault = out[0, :, TH], out[0, :, FAULT]
    latched = int(np.argmax(fault))  # the first frame of the fade
    timeout_frames = cfg.safety.hold_timeout_s / DT
    assert abs(th[59]) > 0.05  # moving before the failure
    np.testing.assert_array_equal(th[60:latched], th[59])  # held
    assert timeout_frames <= latched - 60 <= timeout_frames + 2 and (fault[latched:] == 1).all()
    assert inst.failures == latched - 60
    rate = np.diff(th[latched - 1:]) / DT
    assert np.abs(rate).max() <= cfg.safety.fade_rate_dps * (1 + 1e-9)
    assert np.abs(np.diff(rate)).max() <= cfg.safety.fade_accel_dps2 * DT * (1 + 1e-9)
    assert th[-1] == 0.0  # parked on neutral


def test_a_realtime_overrun_holds_the_last_command_and_counts():
    inputs = _level(120)
    inputs[10:, 2] -= 10.0
    cfg = _cfg(az_gain=0.5, budget_ms=50.0)  # a real solve stays far inside it even on a loaded machine
    base = build_plant(cfg.plant, DT)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], DT, base.params[None, :],
                      base.initial_state())
    inst = group.instances[0]
    inst.realtime = True
    ticks = iter(np.arange(0.0, 1000.0))  # each solve "takes" 1 s
    slow = {"on": False}
    real = inst.clock

    def clock():
        return next(ticks) if slow["on"] else real()

    inst.clock = clock
    out = np.zeros((1, 120, OUTPUTS.size))
    group.run(inputs[:40], out[:, :40])
    slow["on"] = True
    group.run(inputs[40:45], out[:, 40:45])
    slow["on"] = False
    group.run(inputs[45:], out[:, 45:])
    th = out[0, :, TH]
    np.testing.assert_array_equal(th[40:45], th[39])
    assert inst.overruns == 5 and inst.failures == 0
    assert th[45] != th[39] and (out[0, :, FAULT] == 0).all()  # resumed: 5 frames are within the timeout


def test_an_implausible_input_is_held_and_a_long_one_fades():
    inputs = _level(400)
    inputs[20:, 2] -= 8.0
    inputs[100:, 2] = np.nan
    group, out, _ = _run([_cfg(az_gain=0.5)], inputs)
    held, fault = out[0, :, OUTPUTS.row["input_held"]], out[0, :, FAULT]
    assert (held[:100] == 0).all() and (held[100:] == 1).all()
    latched = int(np.argmax(fault))
    timeout_frames = _cfg().safety.hold_timeout_s / DT
    assert timeout_frames <= latched - 100 <= timeout_frames + 2 and (fault[latched:] == 1).all()
    assert np.abs(out[0, 50:latched, TH]).max() > 0.05
    assert np.isfinite(out).all() and out[0, -1, TH] == 0.0


def test_preview_moves_the_cab_before_a_known_step_and_causal_does_not():
    inputs = _level(300)
    inputs[150:, 2] -= 10.0
    causal = _cfg(name="causal", az_gain=0.3)
    preview = _cfg(name="preview", az_gain=0.3, preview_s=1.0)
    _, out_c, _ = _run([causal], inputs)
    _, out_p, _ = _run([preview], inputs, future=inputs)
    assert np.abs(out_c[0, :150, TH]).max() == 0.0
    assert np.abs(out_p[0, 100:150, TH]).max() > 0.05
    _, out_none, _ = _run([preview], inputs)  # no future given: causal
    np.testing.assert_array_equal(out_none, out_c)


def test_a_batch_equals_single_runs_bit_for_bit():
    from test_systems import _fc1_inputs

    inputs, dt = _fc1_inputs()
    inputs = inputs[:900]
    cfgs = [_cfg(name="a", az_gain=0.05), _cfg(name="b", az_gain=0.2, neutral_weight=0.05),
            _cfg(name="c", solver="proxsuite", moves=4)]
    group, out, fb = _run(cfgs, inputs)
    for i, c in enumerate(cfgs):
        g1, o1, f1 = _run([c], inputs)
        np.testing.assert_array_equal(out[i], o1[0])
        np.testing.assert_array_equal(fb[i], f1[0])
        np.testing.assert_array_equal(group.metrics[i], g1.metrics[0])
    assert np.ptp(out[1, :, TH]) > 0.1


@pytest.mark.parametrize("kw, field", [(dict(moves=30, steps=20), "mpc.moves"), (dict(solver="cvxpy"), "mpc.solver"),
                                       (dict(max_iter=0), "mpc.max_iter"), (dict(horizon_s=0.0), "mpc.horizon_s")])
def test_bad_settings_name_their_field(kw, field):
    with pytest.raises(ConfigError) as e:
        MpcConfig(**kw)
    assert e.value.field == field and field in str(e.value)


def test_every_output_slot_is_written_each_frame():
    inputs = _level(60)
    inputs[10:, 2] -= 5.0
    inputs[10:, 1] = 3.0
    inputs[10:, 3] = 4.0
    cfg = _cfg(az_gain=0.5)
    base = build_plant(cfg.plant, DT)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], DT, base.params[None, :],
                      base.initial_state())
    out = np.full((1, 60, OUTPUTS.size), np.nan)
    group.run(inputs, out)
    assert np.isfinite(out).all()
    o = out[0, -1]
    for angle, volt, vpd in (("theta_cmd_deg", "pitch_cmd_v", cfg.plant.pitch_v_per_deg),
                             ("phi_cmd_deg", "roll_cmd_v", cfg.plant.roll_v_per_deg)):
        assert o[OUTPUTS.row[volt]] == o[OUTPUTS.row[angle]] * vpd and o[OUTPUTS.row[angle]] != 0.0
    assert dataclasses.replace(cfg).algorithm == "mpc"


def test_the_mpc_reports_the_measured_cab_a_z_as_the_thesis_core_does():
    """accel_filt_g (what the plots' sensed trace and the command-vs-measured metrics read): for the MPC as for
    the thesis core the low-passed accelerometer deviation, so over a flight it follows the cab's true a_z
    deviation (scaled by the accelerometer's volts per g times accel.g_per_v), not a flat zero."""
    from pathlib import Path

    from cueing.presets import load_config
    from flightsim.replay import replay
    from maneuvers.io import read_history

    history = read_history(Path(__file__).resolve().parents[1] / "maneuvers" / "histories" / "fc1.csv")
    (table,), _ = replay(history, [load_config("mpc")])
    filt = table["accel_filt_g"]
    cab_g = -(table["az_cab_fps2"] + 32.174) / 32.174          # the cab's true a_z deviation, g, up positive
    cfg = load_config("mpc")
    scale = cfg.plant.sensor.sensitivity_v_per_g * cfg.accel.g_per_v
    assert np.corrcoef(filt, cab_g)[0, 1] < -0.8               # down positive: a pull-up reads negative
    slope = np.polyfit(cab_g, filt, 1)[0]
    assert slope == pytest.approx(-scale, rel=0.2)               # its scale: volts per g, times g per volt


def test_fly_with_the_mpc_reports_its_solves_and_keeps_the_cab_off_its_stops(tmp_path):
    """flightsim fly fc1 -c mpc: the flight's summary carries the MPC's solves over budget and failed
    (none failed on this clean flight; not in real time, so none can be over its budget) and no frame at a limit."""
    import json
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "flightsim.cli", "fly", "fc1", "-c", "mpc", "--duration", "20",
                        "--no-plot", "--json", "--out", str(tmp_path / "m.mcap")], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    (c,) = json.loads(r.stdout)["cueing"]
    assert c["config"] == "mpc" and c["solve_failures"] == 0 and c["solve_overruns"] == 0
    assert c["limit_time_frac"] == 0.0 and 0.1 < c["max_abs_theta_cmd_deg"] < 10.0
