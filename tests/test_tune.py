"""flightsim tune: the written configuration replays to the reported objective; constraints hold; errors."""

import math

import numpy as np
import pytest

from cueing.presets import load_config
from flightsim.fidelity import metrics as M
from flightsim.design import tune as T
from flightsim.cli import main
from flightsim.configio import to_toml
from flightsim.replay import replay
from maneuvers import histories
from maneuvers.frames import FrameTable
from maneuvers.io import write_frames

FRAMES = 1800  # 30 s of fc1: the pull-up and the start of the push-over


@pytest.fixture(scope="module")
def short():
    full = histories.load("fc1")
    return FrameTable({k: full[k][:FRAMES] for k in full.names})


def replayed(history, cfg, name):
    (table,), _ = replay(history, [cfg])
    return M.run_metrics({k: table[k] for k in table.names}, history.dt_s, M.Limits.from_configs([cfg]))[name]


def test_written_configuration_replays_to_the_reported_objective(short, tmp_path):
    res = T.tune(short, "af1", "perceived_err_rms", ["limit_time_frac<0.01"], popsize=4, maxiter=3, seed=1)
    path = tmp_path / "best.toml"
    path.write_text(to_toml(res.config))
    cfg = load_config(str(path))
    assert cfg.heave.algorithm == "AF1" and not cfg.schedule.enabled
    assert cfg.heave.kp == res.params["heave.kp"] and cfg.heave.tau_il_s == res.params["heave.tau_il_s"]
    assert replayed(short, cfg, "perceived_err_rms") == pytest.approx(res.value, rel=1e-9)
    assert res.feasible and replayed(short, cfg, "limit_time_frac") < 0.01
    assert res.evaluations == 4 * 2 * (3 + 1) and res.generations == 3  # tol = 0: every generation runs
    # the base preset itself is untouched (its tables are cached for the whole process)
    assert load_config("final").schedule.enabled and load_config("final").heave.kp == 1.5


def test_a_binding_constraint_holds_at_the_result(short):
    """Unconstrained, the pitch excursion is free; bounded at 3 deg the result keeps under it."""
    res = T.tune(short, "cw", "corr_az", ["max_pitch_deg<3"], popsize=4, maxiter=3, seed=2)
    assert res.feasible
    assert res.constraints["max_pitch_deg"] < 3.0
    assert replayed(short, res.config, "max_pitch_deg") == pytest.approx(res.constraints["max_pitch_deg"], rel=1e-9)


def test_the_stops_are_a_constraint_unless_the_caller_sets_one(short):
    """Without a constraint on limit_time_frac the search has limit_time_frac<=0.01 and says so; the
    caller's own bound replaces it."""
    res = T.tune(short, "af1", "corr_az", [], popsize=4, maxiter=2, seed=3)
    assert "limit_time_frac" in res.constraints and "default constraint limit_time_frac<=0.01" in res.note
    assert res.feasible and res.constraints["limit_time_frac"] <= 0.01
    assert replayed(short, res.config, "limit_time_frac") == pytest.approx(res.constraints["limit_time_frac"])
    assert "limit_time_frac<=0.01" in res.config.description
    free = T.tune(short, "af1", "corr_az", ["limit_time_frac<=1"], popsize=4, maxiter=2, seed=3)
    assert free.note == "" and "limit_time_frac<=1" in free.config.description


def test_batch_rows_equal_single_runs(short):
    """The population's lockstep batch gives each candidate what it gives alone."""
    from cueing.presets import config_mapping

    base = dict(config_mapping("final"), schedule={"enabled": False})
    ev = T.Evaluator(short, base, ("heave.kp", "heave.tau_il_s"))
    rows = np.array([[0.5, 0.3], [2.5, 1.0], [6.0, 0.05]])
    batch = ev.metrics(rows)
    for i, r in enumerate(rows):
        one = ev.metrics(r[None, :])
        for name in T.NUMERIC_METRICS:
            assert batch[name][i] == pytest.approx(one[name][0], rel=1e-9, nan_ok=True), name


def test_score_senses():
    assert T.score("corr_az", np.array([0.9]))[0] < T.score("corr_az", np.array([0.5]))[0]
    np.testing.assert_allclose(T.score("gain_az_scaled", np.array([2.0, 0.5, 1.0])), [math.log(2), math.log(2), 0.0])
    assert T.score("lag_az_ms", np.array([-40.0]))[0] == 40.0
    assert T.score("jerk_rms", np.array([np.nan]))[0] == math.inf
    assert "fidelity" not in T.NUMERIC_METRICS  # categorical


def test_constraint_parsing_and_violation():
    c = T.parse_constraint(" limit_time_frac <= 0.01 ")
    assert (c.metric, c.op, c.value) == ("limit_time_frac", "<=", 0.01)
    np.testing.assert_allclose(c.violation(np.array([0.0, 0.01, 0.03, np.nan])), [0.0, 0.0, 0.02, np.inf])
    assert T.parse_constraint("corr_az>0.5").violation(np.array([0.2]))[0] == pytest.approx(0.3)


def test_tune_command_writes_a_config_that_replay_accepts(short, tmp_path, capsys):
    hist = tmp_path / "short.csv"
    write_frames(hist, short)
    out = tmp_path / "tuned.toml"
    assert main(["tune", "--history", str(hist), "--algorithm", "cw", "--objective", "perceived_err_rms",
                 "--constraint", "limit_time_frac<0.01", "--popsize", "3", "--maxiter", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "perceived_err_rms = " in text and f"wrote {out}" in text
    reported = float(text.split("perceived_err_rms = ")[1].split()[0])
    assert main(["replay", str(hist), "--config", str(out), "--quiet"]) == 0
    assert replayed(short, load_config(str(out)), "perceived_err_rms") == pytest.approx(reported, rel=1e-5)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("args, words", [
    (["--objective", "fidelity"], ("unknown metric", "perceived_err_rms", "jerk_rms")),
    (["--objective", "nosuch"], ("unknown metric", "corr_az")),
    (["--constraint", "nosuch<1"], ("unknown metric 'nosuch'", "limit_time_frac")),
    (["--constraint", "limit_time_frac=0.01"], ("write NAME<VALUE",)),
    (["--constraint", "limit_time_frac<abc"], ("not a number",)),
    (["--algorithm", "af3"], ("af1, af2, cw",)),
    (["--param", "heave.kp=5:1"], ("0 < LO < HI",)),
    (["--param", "plant.arm_ft=1:20"], ("core parameter",)),
    (["--out", "best.json"], ("TOML",)),
])
def test_tune_user_errors_are_one_line(args, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "--history", "fc1", "--maxiter", "1", "--popsize", "1", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err
    assert not list(tmp_path.iterdir())
