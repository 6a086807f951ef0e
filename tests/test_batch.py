"""Batch equals single: N configurations in lockstep compute exactly what N
single runs compute, open loop, closed loop and frame by frame."""

from __future__ import annotations

import dataclasses

import numpy as np

from cueing.batch import N_METRICS, reset_batch, run_closed_loop, run_open_loop, step_batch
from cueing.core import compile_params
from cueing.layout import N_INPUTS, N_OUTPUTS, N_STATE, OUTPUT_NAMES, U_ACCEL_MEAS_V, U_AZ_FPS2, U_QBAR_PSF
from cueing.plant import N_OUT, build_plant
from cueing.presets import load_config, preset_names
from flightsim.replay import replay
from maneuvers import histories

DT = 1.0 / 60.0


def _inputs(n: int) -> np.ndarray:
    t = np.arange(n) * DT
    u = np.zeros((n, N_INPUTS))
    u[:, U_AZ_FPS2] = -32.174 - 6.0 * np.sin(1.7 * t)
    u[:, U_QBAR_PSF] = 134.0 + 100.0 * np.sin(0.2 * t) ** 2
    u[:, U_ACCEL_MEAS_V] = 0.5 + 0.01 * np.sin(3.0 * t)
    return u


def test_open_loop_batch_equals_single_runs():
    cfgs = [load_config(n) for n in preset_names()]
    P = np.stack([compile_params(c, DT) for c in cfgs])
    u = _inputs(900)
    batch = np.zeros((len(cfgs), u.shape[0], N_OUTPUTS))
    run_open_loop(P, u, batch)
    for i in range(len(cfgs)):
        single = np.zeros((1, u.shape[0], N_OUTPUTS))
        run_open_loop(P[i:i + 1], u, single)
        assert np.array_equal(batch[i], single[0]), cfgs[i].name
    # the rows really differ, so equality is not trivial
    assert not np.array_equal(batch[0], batch[-1])


def test_closed_loop_batch_equals_single_runs_with_per_row_plants():
    base = load_config("final")
    cfgs = [dataclasses.replace(base, heave=dataclasses.replace(base.heave, kp=kp)) for kp in (0.5, 1.0, 2.0)]
    plants = [build_plant(dataclasses.replace(base.plant, pitch_zeta=z), DT) for z in (0.5, 0.55, 0.7)]
    P = np.stack([compile_params(c, DT) for c in cfgs])
    PP = np.stack([p.params for p in plants])
    u = _inputs(1200)[:, :5]
    n, t = len(cfgs), u.shape[0]
    out, fb, m = np.zeros((n, t, N_OUTPUTS)), np.zeros((n, t, N_OUT)), np.zeros((n, N_METRICS))
    run_closed_loop(P, PP, plants[0].initial_state(), u, out, fb, m)
    for i in range(n):
        o1, f1, m1 = np.zeros((1, t, N_OUTPUTS)), np.zeros((1, t, N_OUT)), np.zeros((1, N_METRICS))
        run_closed_loop(P[i:i + 1], PP[i:i + 1], plants[i].initial_state(), u, o1, f1, m1)
        assert np.array_equal(out[i], o1[0]) and np.array_equal(fb[i], f1[0]) and np.array_equal(m[i], m1[0])
    assert not np.array_equal(fb[0], fb[1])


def test_metrics_only_sweep_equals_recorded_sweep():
    """Leaving the frame record out (a large sweep) changes no figure."""
    cfgs = [load_config(n) for n in ("fc1/af1-1", "fc1/cw-1", "fc2/af2-1")]
    plant = build_plant(cfgs[0].plant, DT)
    P = np.stack([compile_params(c, DT) for c in cfgs])
    u = _inputs(600)[:, :5]
    n, t = len(cfgs), u.shape[0]
    m_rec, m_only = np.zeros((n, N_METRICS)), np.zeros((n, N_METRICS))
    run_closed_loop(P, plant.params[None, :], plant.initial_state(), u, np.zeros((n, t, N_OUTPUTS)),
                    np.zeros((n, t, N_OUT)), m_rec)
    run_closed_loop(P, plant.params[None, :], plant.initial_state(), u, np.zeros((n, 0, N_OUTPUTS)),
                    np.zeros((n, 0, N_OUT)), m_only)
    assert np.array_equal(m_rec, m_only)


def test_live_step_batch_equals_replay():
    """Stepping frame by frame (the live JSBSim loop) equals the replay driver."""
    cfgs = [load_config(n) for n in ("fc1/af2-2", "fc2/cw-5", "final")]
    P = np.stack([compile_params(c, DT) for c in cfgs])
    u = _inputs(700)
    replayed = np.zeros((len(cfgs), u.shape[0], N_OUTPUTS))
    run_open_loop(P, u, replayed)
    S = np.zeros((len(cfgs), N_STATE))
    U = np.empty((len(cfgs), N_INPUTS))
    out = np.zeros((len(cfgs), N_OUTPUTS))
    U[:] = u[0]
    reset_batch(P, S, U)
    # a second batch (other size, other configurations, tilt on) stepped in between shares the
    # calling thread's workspace: nothing of it may leak into the first
    P2 = np.stack([compile_params(load_config("fc1/cw-2", ["tilt.enabled=true"]), DT)] * 2)
    S2, U2, out2 = np.zeros((2, N_STATE)), np.empty((2, N_INPUTS)), np.zeros((2, N_OUTPUTS))
    U2[:] = -u[0]
    reset_batch(P2, S2, U2)
    for k in range(u.shape[0]):
        U[:] = u[k]
        step_batch(P, S, U, out)
        assert np.array_equal(out, replayed[:, k]), k
        U2[:] = u[-1 - k]
        step_batch(P2, S2, U2, out2)


def test_replay_of_several_configs_equals_replays_of_each():
    h = histories.load("fc2")
    names = ("fc2/af1-4", "fc2/cw-3", "final")
    cfgs = [load_config(n) for n in names]
    together, _ = replay(h, cfgs)
    for cfg, tab in zip(cfgs, together):
        alone, _ = replay(h, [cfg])
        assert alone[0].equals(tab)


def test_a_block_of_mixed_washouts_bounds_and_bias_windows_equals_single_runs():
    """Lanes that take the block's general paths (an order-2 or 3 washout somewhere in the
    block, bounds that differ between lanes, a lane still in its bias window) compute what
    each configuration computes alone, where its block takes the short ones; bit for bit."""
    base = load_config("final")
    r = dataclasses.replace
    cfgs = [base,
            r(base, heave=r(base.heave, washout_order=2, washout_wb_rad_s=0.2)),
            r(base, sway=r(base.sway, washout_order=3, washout_wb_rad_s=0.3)),
            r(base, safety=r(base.safety, accel_jump_fps2=2.0)),
            r(base, accel=r(base.accel, bias_first_frame=400)),
            base]
    P = np.stack([compile_params(c, DT) for c in cfgs])
    plant = build_plant(base.plant, DT)
    u = _inputs(1200)[:, :5]
    u[:, 1] = 4.0 * np.sin(0.9 * np.arange(len(u)) * DT)      # sway moves
    u[600, 2] += 3.0                                           # a jump only the tight bound holds
    n, t = len(cfgs), u.shape[0]
    out, fb, m = np.zeros((n, t, N_OUTPUTS)), np.zeros((n, t, N_OUT)), np.zeros((n, N_METRICS))
    run_closed_loop(P, plant.params[None], plant.initial_state(), u, out, fb, m)
    held = OUTPUT_NAMES.index("input_held")
    assert out[3, 600, held] == 1.0 and not out[[0, 1, 2, 4], :, held].any()
    for i in range(n):
        o1, f1, m1 = np.zeros((1, t, N_OUTPUTS)), np.zeros((1, t, N_OUT)), np.zeros((1, N_METRICS))
        run_closed_loop(P[i:i + 1], plant.params[None], plant.initial_state(), u, o1, f1, m1)
        assert np.array_equal(out[i], o1[0]) and np.array_equal(fb[i], f1[0]) and np.array_equal(m[i], m1[0]), i
    # the lanes differ from the plain one, so equality is not trivial
    assert all(not np.array_equal(out[0], out[i]) for i in range(1, n - 1))
    assert np.array_equal(out[0], out[-1])
