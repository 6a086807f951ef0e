"""The compiled reductions (flightsim.fidelity.batch_metrics, run_metrics(compiled=True)) against the numpy
path: the same metrics to rounding on real closed-loop runs and on the edge cases
(constant, non-finite, clamped rows; a run shorter than the lag window)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import signal

from cueing.batch import record_offsets, run_closed_loop_recording
from cueing.core import compile_params
from cueing.plant import build_plant
from cueing.presets import load_config
from flightsim.fidelity import metrics as M
from flightsim.replay import FEEDBACK_OUT
from maneuvers import histories
from maneuvers.frames import INPUT_COLUMNS

DT = 1.0 / 60.0
CORE = tuple(c for c in M.COLUMNS_READ[1:] if c not in FEEDBACK_OUT)
PLANT = tuple(c for c in M.COLUMNS_READ[1:] if c in FEEDBACK_OUT)


def assert_same_metrics(got: dict, want: dict, rel: float = 1e-9) -> None:
    for name in M.METRIC_NAMES:
        a, b = np.asarray(got[name]), np.asarray(want[name])
        if name == "fidelity":
            assert np.array_equal(a, b), name
        else:
            np.testing.assert_allclose(a, b, rtol=rel, atol=1e-12, equal_nan=True, err_msg=name)


def closed_loop_table(cfgs, frames: int, start: int = 0) -> tuple[dict, M.Limits]:
    """Every column the metrics read of ``cfgs`` closed loop over fc1 (frames start .. start + frames),
    as a (frames, configs) table of time-contiguous views, and the configurations' limits."""
    h = histories.load("fc1")
    u = np.stack([h[c][start:start + frames] for c in INPUT_COLUMNS[1:]], axis=1)
    plant = build_plant(cfgs[0].plant, DT)
    P = np.stack([compile_params(c, DT) for c in cfgs])
    out_at, fb_at = record_offsets(CORE, [FEEDBACK_OUT.index(c) for c in PLANT])
    out, fb = np.empty((len(CORE), len(cfgs), frames)), np.empty((len(PLANT), len(cfgs), frames))
    run_closed_loop_recording(P, plant.params[None, :], plant.initial_state(), u, out_at, out, fb_at, fb)
    table = {c: h[c][start:start + frames].copy() for c in ("az_fps2", M.SURGE_READ)}
    table.update({c: out[j].T for j, c in enumerate(CORE)})
    table.update({c: fb[j].T for j, c in enumerate(PLANT)})
    return table, M.Limits.from_configs(cfgs)


@pytest.fixture(scope="module")
def real():
    """Presets of both algorithms and gains from gentle to ones that drive the cab to its clamps."""
    base = load_config("fc1/af1-1")
    cfgs = [load_config(n) for n in ("fc1/af1-1", "fc1/af2-1", "fc1/cw-1", "final")]
    cfgs += [dataclasses.replace(base, heave=dataclasses.replace(base.heave, kp=k, tau_il_s=tau))
             for k, tau in ((0.1, 0.02), (10.0, 6.0), (4.0, 0.5))]
    return closed_loop_table(cfgs, 2400), cfgs


def test_real_runs_give_the_numpy_metrics(real):
    (table, limits), _ = real
    got = M.run_metrics(table, DT, limits, compiled=True)
    want = M.run_metrics(table, DT, limits)
    assert_same_metrics(got, want)
    # the configurations span the metrics: not a comparison of constants
    assert np.ptp(want["lag_cmd_meas_ms"]) > 10.0 and np.ptp(want["max_pitch_deg"]) > 1.0
    assert want["limit_time_frac"].max() > 0.0 and want["false_cue_frac"].max() > 0.0


def _sweep_block(cfgs, limits) -> dict:
    from flightsim.sweep.task import run_block

    h = histories.load("fc1")
    plant = build_plant(cfgs[0].plant, DT)
    P = np.stack([compile_params(c, DT) for c in cfgs])
    got, _ = run_block(P, plant.params[None, :], plant.initial_state(), {c: h[c][:2400] for c in INPUT_COLUMNS}, DT,
                       M.METRIC_NAMES, limits)
    return got


def test_the_sweep_block_gives_the_numpy_metrics_of_every_column(real):
    """A sweep's block records four series and counts the frames at a clamp or stop in the
    driver; its metrics equal numpy's on all thirteen columns."""
    (table, limits), cfgs = real
    assert_same_metrics(_sweep_block(cfgs, limits), M.run_metrics(table, DT, limits))


def test_the_sweep_block_reads_each_configurations_own_limits(real):
    (table, limits), cfgs = real
    tight = dataclasses.replace(limits, pitch_travel_max_deg=limits.pitch_travel_max_deg * np.linspace(0.05, 1, 7),
                                volt_limit_v=limits.volt_limit_v * np.linspace(1.0, 0.2, 7))
    got = _sweep_block(cfgs, tight)
    assert_same_metrics(got, M.run_metrics(table, DT, tight))
    assert not np.array_equal(got["limit_time_frac"], M.run_metrics(table, DT, limits)["limit_time_frac"])


def test_edge_rows_give_the_numpy_metrics(real):
    """A constant cab and command (nan correlations and lags), a nan sample, a measured pitch
    pinned on its stop; and a run shorter than the +-2 s window."""
    (table, limits), _ = real
    table = {k: np.array(v) for k, v in table.items()}
    table["az_cab_fps2"][:, 1] = -M.G_FPS2
    table["azhf_fps2"][:, 2] = 0.0
    table["accel_filt_g"][100, 3] = np.nan
    table["theta_meas_deg"][:, 4] = limits.pitch_travel_max_deg[4]
    table["theta_meas_deg"][7, 5] = np.nan
    table = {k: np.ascontiguousarray(v.T).T if v.ndim == 2 else v for k, v in table.items()}
    got = M.run_metrics(table, DT, limits, compiled=True)
    assert_same_metrics(got, M.run_metrics(table, DT, limits))
    assert np.isnan(got["lag_az_ms"][1]) and np.isnan(got["corr_cmd_meas"][2])
    assert np.isnan(got["max_pitch_deg"][5]) and got["limit_time_frac"][4] == 1.0
    short = {k: v[:90] for k, v in real[0][0].items()}
    assert_same_metrics(M.run_metrics(short, DT, limits, compiled=True), M.run_metrics(short, DT, limits))


def test_the_compiled_lag_is_the_argmax_of_scipy_correlate():
    """Independently of the numpy path: delayed, noisy copies give scipy.signal.correlate's peak."""
    rng = np.random.default_rng(4)
    b, a = signal.butter(4, 2.0, fs=1.0 / DT)
    n, delays = 3000, (0, 7, 31, 95)
    cmd = signal.lfilter(b, a, rng.standard_normal((n, len(delays))), axis=0)
    meas = np.stack([np.concatenate((np.zeros(d), cmd[:n - d, i])) for i, d in enumerate(delays)], axis=1)
    meas += 0.05 * rng.standard_normal(meas.shape)
    table, limits = {"az_fps2": rng.standard_normal(n)}, M.Limits()
    for name in M.COLUMNS_READ[1:]:
        table[name] = np.zeros((n, len(delays)))
    table["az_cab_fps2"] = rng.standard_normal((n, len(delays)))
    table["azhf_fps2"], table["accel_filt_g"] = cmd, meas / M.G_FPS2
    got = M.run_metrics(table, DT, limits, compiled=True)["lag_cmd_meas_ms"]
    for i, d in enumerate(delays):
        c = signal.correlate(meas[:, i] - meas[:, i].mean(), cmd[:, i] - cmd[:, i].mean())
        lags = signal.correlation_lags(n, n)
        keep = np.abs(lags) <= 120
        assert got[i] == pytest.approx(lags[keep][np.argmax(c[keep])] * DT * 1000.0, abs=0.5 * DT * 1000.0)
        assert got[i] == pytest.approx(d * DT * 1000.0, abs=0.5 * DT * 1000.0)


def test_threads_side_by_side_on_the_serial_path(real):
    """A Dask worker's threads run tasks side by side: with parallel=False each thread's metrics
    run on that thread (numba's default threading layer aborts on concurrent parallel calls)."""
    import threading

    (table, limits), _ = real
    want = M.run_metrics(table, DT, limits)
    got = [None, None]

    def work(k):
        got[k] = M.run_metrics(table, DT, limits, compiled=True, parallel=False)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for g in got:
        assert_same_metrics(g, want)
