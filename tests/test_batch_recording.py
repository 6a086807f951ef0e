"""The recording driver (cueing.batch.run_closed_loop_recording) writes, column for column,
exactly what run_closed_loop writes: the same frames, only the chosen columns, time-contiguous."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cueing.batch import N_METRICS, record_offsets, run_closed_loop, run_closed_loop_recording
from cueing.core import compile_params
from cueing.layout import N_OUTPUTS, OUTPUT_NAMES
from cueing.plant import N_OUT, OUT_AZ_CAB_FPS2, OUT_PHI_MEAS_DEG, OUT_THETA_MEAS_DEG, build_plant
from cueing.presets import load_config
from maneuvers import histories
from maneuvers.frames import INPUT_COLUMNS

DT = 1.0 / 60.0


@pytest.mark.parametrize("parallel", [False, True])
def test_recorded_columns_equal_run_closed_loop(parallel):
    base = load_config("final")
    # 70 rows: a full block of LANES and a partial one; per-row plants (sensor noise as default) and gains
    kps = np.linspace(0.2, 4.0, 70)
    cfgs = [dataclasses.replace(base, heave=dataclasses.replace(base.heave, kp=float(k))) for k in kps]
    plants = [build_plant(dataclasses.replace(base.plant, pitch_zeta=0.5 + 0.003 * i), DT)
              for i in range(len(cfgs))]
    P = np.stack([compile_params(c, DT) for c in cfgs])
    PP = np.stack([p.params for p in plants])
    h = histories.load("fc1")
    u = np.stack([h[c][:600] for c in INPUT_COLUMNS[1:]], axis=1)
    n, t = P.shape[0], u.shape[0]
    out, fb = np.zeros((n, t, N_OUTPUTS)), np.zeros((n, t, N_OUT))
    run_closed_loop(P, PP, plants[0].initial_state(), u, out, fb, np.zeros((n, N_METRICS)))
    core = ("accel_filt_g", "theta_cmd_deg", "fault", "azhf_fps2")
    plant = (OUT_AZ_CAB_FPS2, OUT_THETA_MEAS_DEG)
    out_at, fb_at = record_offsets(core, plant)
    rec, rfb = np.full((len(core), n, t), np.nan), np.full((len(plant), n, t), np.nan)
    # bounds on two further core outputs and a plant output, not recorded: each row its own
    bounded_core, bounded_plant = ("pitch_cmd_v", "phi_cmd_deg"), (OUT_PHI_MEAS_DEG,)
    lim_out_at, lim_fb_at = record_offsets(bounded_core, bounded_plant)
    lo = np.stack([np.linspace(-4.0, -0.5, n), np.full(n, -1.0), np.linspace(-2.0, -0.1, n)])
    hi = np.stack([np.linspace(0.5, 4.0, n), np.full(n, 1.0), np.linspace(0.1, 2.0, n)])
    frames = np.full(n, np.nan)
    run_closed_loop_recording(P, PP, plants[0].initial_state(), u, out_at, rec, fb_at, rfb, parallel=parallel,
                              bounds=(lim_out_at, lim_fb_at, lo, hi, frames))
    for j, name in enumerate(core):
        assert np.array_equal(rec[j], out[:, :, OUTPUT_NAMES.index(name)]), name
    for j, c in enumerate(plant):
        assert np.array_equal(rfb[j], fb[:, :, c]), c
    # the rows differ, so equality is not trivial
    assert not np.array_equal(rfb[0, 0], rfb[0, -1])
    # the count, against the full recording's columns
    cols = [out[:, :, OUTPUT_NAMES.index(name)] for name in bounded_core] + [fb[:, :, c] for c in bounded_plant]
    hit = np.zeros((n, t), dtype=bool)
    for q, col in enumerate(cols):
        hit |= (col <= lo[q][:, None]) | (col >= hi[q][:, None])
    want = hit.sum(axis=1)
    assert np.array_equal(frames, want)
    assert want.min() < want.max() < t  # rows differ, and not every frame is at a bound
