"""flightsim.fidelity.metrics on real replays, against the core's own in-kernel sums (an independent construction)."""

import numpy as np
import pytest

from cueing.presets import LISTING_EXACT, load_config
from flightsim.fidelity import metrics as M
from flightsim.replay import replay
from maneuvers import histories


@pytest.fixture(scope="module")
def runs():
    full = histories.load("fc1")
    short = full.select(full.names)  # 40 s: the pull-up and the push-over
    short = type(full)({k: short[k][:2400] for k in short.names})
    cfgs = [load_config("final"), load_config("fc1/cw-1")]
    tables, sums = replay(short, cfgs)
    batch = {k: np.stack([t[k] for t in tables], axis=1) for k in tables[0].names}
    batch["az_fps2"] = tables[0]["az_fps2"]
    return cfgs, tables, sums, batch, short.dt_s


def test_az_correlation_and_gain_match_the_kernel_sums(runs):
    cfgs, tables, sums, batch, dt = runs
    r = M.run_metrics(batch, dt, M.Limits.from_configs(cfgs))
    for i, (cfg, s) in enumerate(zip(cfgs, sums)):
        assert r["corr_az"][i] == pytest.approx(s.corr_az, rel=1e-9)
        assert r["gain_az_scaled"][i] == pytest.approx(s.gain_az_scaled, rel=1e-9)
        # the cab never passes its stops (+20/-10 deg)
        assert r["max_pitch_deg"][i] <= max(cfg.plant.pitch_max_deg, -cfg.plant.pitch_min_deg)
        assert r["limit_time_frac"][i] >= s.frames_pitch_clamped / 2400


def test_one_table_gives_the_batch_column(runs):
    cfgs, tables, sums, batch, dt = runs
    r = M.run_metrics(batch, dt, M.Limits.from_configs(cfgs))
    single = M.run_metrics({k: tables[1][k] for k in tables[1].names}, dt, M.Limits.from_configs(cfgs[1:]))
    for name in M.METRIC_NAMES:
        if name == "fidelity":
            assert single[name] == r[name][1]
        else:
            assert single[name] == pytest.approx(float(r[name][1]), rel=1e-9, nan_ok=True), name


def test_frames_at_a_limit_counted_chunk_by_chunk_are_the_whole_runs_share():
    # over the whole FC I task the listing's `final` rests on the -10 deg pitch stop for long stretches;
    # counted per chunk of a streamed replay, the frames at a limit are limit_time_frac's over the whole table
    full = histories.load("fc1")
    cfgs = [load_config("final", LISTING_EXACT), load_config("fc1/cw-1")]
    tables, sums = replay(full, cfgs, chunk_frames=777)
    for cfg, t, s in zip(cfgs, tables, sums):
        frac = M.limit_time_frac({k: t[k] for k in t.names}, M.Limits.from_configs([cfg]))
        assert s.frames_at_limit == round(frac * full.n_frames)
        assert s.frames_at_limit >= s.frames_pitch_clamped
    on_stop = np.count_nonzero(tables[0]["theta_meas_deg"] <= cfgs[0].plant.pitch_min_deg)
    assert sums[0].frames_at_limit >= on_stop > 0.2 * full.n_frames
