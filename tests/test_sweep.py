"""flightsim sweep: specs, lockstep blocks against single runs, failures, resume, interrupts, processes, Dask.

Histories are short (12 s at 60 Hz) and grids small, so the whole file runs in
well under a minute on a quiet two-core machine.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from flightsim.cli import main
from flightsim.interrupts import stop_received
from flightsim.errors import FlightsimError
from flightsim.sweep.runner import load_sources, plan, run_sweep
from flightsim.sweep.spec import PLANTS, load_spec, parse_spec
from flightsim.sweep.task import Case, Task, run_task
from maneuvers.atomic import TMP_MARK
from maneuvers.frames import FrameTable
from maneuvers.io import write_frames

N_FRAMES = 720


def _history(path: Path, freq: float = 0.7, frames: int = N_FRAMES) -> Path:
    t = np.arange(frames) / 60.0
    write_frames(path, FrameTable({"t_s": t, "ax_fps2": np.zeros(frames), "ay_fps2": np.zeros(frames),
                                   "az_fps2": -32.174 + 4.0 * np.sin(2 * np.pi * freq * t) + np.sin(5.0 * t),
                                   "p_dps": np.zeros(frames), "qbar_psf": np.full(frames, 134.0)}))
    return path


@pytest.fixture(scope="module")
def hist(tmp_path_factory) -> Path:
    return _history(tmp_path_factory.mktemp("h") / "h1.csv")


def _spec_file(folder: Path, text: str) -> Path:
    p = folder / "spec.toml"
    p.write_text(text, encoding="utf-8")
    return p


def _rows(folder: Path) -> list[dict[str, str]]:
    with open(folder / "results.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _assert_same_rows(a: str, b: str) -> None:
    """Two results.csv texts with the same rows: text cells equal, numbers to 1e-12 (see the lockstep test)."""
    ra, rb = list(csv.reader(a.splitlines())), list(csv.reader(b.splitlines()))
    assert ra[0] == rb[0] and len(ra) == len(rb)
    for x, y in zip(ra[1:], rb[1:]):
        for col, u, v in zip(ra[0], x, y):
            try:
                fu, fv = float(u), float(v)
            except ValueError:
                assert u == v, col
            else:
                assert fu == pytest.approx(fv, rel=1e-12, abs=1e-12, nan_ok=True), col


GRID = """histories = ["{h}"]
configs = ["fc1/af1-1"]
block_configs = {block}
[grid]
"heave.kp" = [0.5, 2.5, 7.0]
heave.tau_il_s = {{ from = 0.1, to = 1.0, steps = 2, scale = "log" }}
"""


# ------------------------------------------------------------------------------ specs


def test_plant_choices_match_the_core():
    from cueing.plant.config import PLANT_MODELS

    assert PLANTS == PLANT_MODELS


def test_ranges_give_their_end_points_and_even_steps(hist):
    spec = parse_spec({"histories": [str(hist)], "configs": ["fc1/af1-1"],
                       "grid": {"heave": {"kp": {"from": 0.1, "to": 10.0, "steps": 5, "scale": "log"}},
                                "heave.tau_il_s": {"from": 0.02, "to": 6.0, "steps": 4}}}, "t.toml")
    kp, tau = spec.axes
    assert kp.name == "heave.kp" and tau.name == "heave.tau_il_s"
    assert kp.values[0] == pytest.approx(0.1) and kp.values[-1] == pytest.approx(10.0)
    ratios = np.diff(np.log(kp.values))
    assert np.allclose(ratios, math.log(100.0) / 4)
    assert np.allclose(np.diff(tau.values), (6.0 - 0.02) / 3)
    assert spec.n_cases == 20


@pytest.mark.parametrize("body, field", [
    ('histories = ["fc1"]\ncolour = 1', "colour"),
    ('histories = ["nope.csv"]', "histories[0]"),
    ('scenarios = ["nowhere"]', "scenarios[0]"),
    ('histories = ["fc1"]\nconfigs = ["fc1/af9-9"]', "configs"),
    ('histories = ["fc1"]\nplant = "stiff"', "plant"),
    ('histories = ["fc1"]\nmetrics = ["beauty"]', "metrics"),
    ('histories = ["fc1"]\nblock_configs = 0', "block_configs"),
    ('histories = ["fc1"]\nconfigs = ["fc1/af1-1"]\n[grid]\n"heave.kpp" = [1, 2]', "grid.heave.kpp"),
    ('histories = ["fc1"]\nconfigs = ["fc1/af1-1"]\n[grid]\n"heave.tau_il_s" = [0.5, 0.0]', "grid.heave.tau_il_s"),
    ('histories = ["fc1"]\n[grid]\n"heave.kp" = { from = 1, to = 2, steps = 0 }', "grid.heave.kp.steps"),
    ('histories = ["fc1"]\n[grid]\n"heave.kp" = { from = 0, to = 2, steps = 3, scale = "log" }', "grid.heave.kp.from"),
    ('histories = ["fc1"]\n[grid]\n"heave.kp" = { from = 1, to = 2 }', "grid.heave.kp"),
    ('histories = ["fc1"]\n[grid]\n"heave.algorithm" = ["AF1", 2]', "grid.heave.algorithm"),
    ('histories = ["fc1"]\n[grid]\n"heave.kp" = []', "grid.heave.kp"),
    ('[[group]]\nconfigs = ["final"]', "group[0]"),
    ('histories = ["fc1"]\nhistories = ["fc2"]', "not valid TOML"),
    ('scenarios = ["fc1"]\nseeds = [1, 1]', "seeds"),
    ('scenarios = ["fc1"]\nseeds = [-1]', "seeds"),
    ('scenarios = ["fc1"]\nseeds = 3', "seeds"),
    ('[[group]]\nhistory = "fc1"\nseeds = [1]', "group[0].seeds"),
    ('histories = ["fc1"]\nratings = "yes"', "ratings"),
    ('histories = ["fc1"]\nrank = "fidelity"', "rank"),
    ('histories = ["fc1"]\nconstraints = ["limit_time_frac~0.01"]', "constraints"),
    ('histories = ["fc1"]\nmetrics = ["corr_az"]\nconstraints = ["jerk_rms<1"]', "constraints"),
])
def test_a_bad_spec_is_one_line_naming_the_field_and_exits_2(tmp_path, capsys, body, field):
    spec = _spec_file(tmp_path, body)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(spec) in err, err
    assert f": {field}" in err, err
    assert not (tmp_path / "out").exists()


def test_a_grid_over_a_scheduled_gain_is_refused_naming_the_schedule(tmp_path, capsys):
    spec = _spec_file(tmp_path, 'histories = ["fc1"]\nconfigs = ["final"]\n[grid]\n"heave.kp" = [1, 2]')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "schedule.kp_lo" in capsys.readouterr().err


# ------------------------------------------------------------------------------ running


def _single(hist: Path, preset: str, settings: list[str]) -> dict:
    """An independent construction: one case through the name=value path, one configuration per block."""
    spec = parse_spec({"histories": [str(hist)], "configs": [preset], "set": settings}, "single")
    sources = load_sources(spec)
    (task,), _ = plan(spec, sources, set())
    (res,) = run_task(task).results
    assert not res.error, res.error
    return res.values


def test_lockstep_blocks_equal_single_runs(tmp_path, hist):
    """The kernel gives each configuration the same outputs whatever its block (tests/test_batch.py, to the bit);
    the metrics' vectorised reductions over a block may round differently in the last digits."""
    spec = _spec_file(tmp_path, GRID.format(h=hist, block=4))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-report", "-q"]) == 0
    rows = _rows(out)
    assert [r["case"] for r in rows] == [str(i) for i in range(6)]
    assert {r["status"] for r in rows} == {"ok"}
    for r in (rows[0], rows[5]):
        ref = _single(hist, "fc1/af1-1", [f"heave.kp={r['heave.kp']}", f"heave.tau_il_s={r['heave.tau_il_s']}"])
        for m in ("corr_az", "perceived_err_rms", "max_pitch_deg", "jerk_rms"):
            assert float(r[m]) == pytest.approx(ref[m], rel=1e-12, abs=1e-12, nan_ok=True), m
    # the grid varies the runs: different gains give different pitch excursions
    assert len({r["max_pitch_deg"] for r in rows}) == 6


def test_a_failing_case_is_recorded_and_the_sweep_goes_on_with_exit_1(tmp_path, hist, capsys):
    # each value alone is valid; lo = 300 with hi = 200 is not
    spec = _spec_file(tmp_path, f"""histories = ["{hist}"]
configs = ["fc1/cw-1"]
[grid]
"schedule.qbar_lo_psf" = [100.0, 300.0]
"schedule.qbar_hi_psf" = [200.0, 400.0]
""")
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-report", "-q"]) == 1
    rows = _rows(out)
    bad = [r for r in rows if r["status"] != "ok"]
    assert len(rows) == 4 and len(bad) == 1
    assert (bad[0]["schedule.qbar_lo_psf"], bad[0]["schedule.qbar_hi_psf"]) == ("300.0", "200.0")
    assert "schedule.qbar_hi_psf" in bad[0]["error"] and bad[0]["corr_az"] == ""
    assert "1 case(s) failed" in capsys.readouterr().err


def test_a_task_that_raises_fails_its_cases_only(tmp_path, hist, monkeypatch):
    import flightsim.sweep.task as task_mod

    real = task_mod.run_block

    def flaky(P, *a, **k):
        if P.shape[0] == 2:
            raise FloatingPointError("boom")
        return real(P, *a, **k)

    monkeypatch.setattr(task_mod, "run_block", flaky)
    spec = load_spec(_spec_file(tmp_path, GRID.format(h=hist, block=4)))
    res = run_sweep(spec, tmp_path / "out", workers=1, report=False)
    rows = _rows(tmp_path / "out")
    assert res.n_failed == 2 and [r["status"] for r in rows] == ["ok"] * 4 + ["failed"] * 2
    assert "FloatingPointError: boom" in rows[-1]["error"]


def test_resume_runs_only_what_is_missing_and_keeps_finished_rows(tmp_path, hist, capsys):
    spec = _spec_file(tmp_path, GRID.format(h=hist, block=2))
    out = tmp_path / "out"
    args = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-report", "-q"]
    assert main(args) == 0
    full = (out / "results.csv").read_text()
    lines = full.splitlines(keepends=True)
    # as if interrupted: two cases missing, the last line cut short by a hard kill
    (out / "results.csv").write_text("".join(lines[:3] + lines[5:6]) + lines[6][:20])
    assert main(args) == 2  # exists: refused without --resume, nothing lost
    assert "--resume" in capsys.readouterr().err
    assert main(args + ["--resume"]) == 0
    assert "3 run, 3 already done" in capsys.readouterr().out
    again = (out / "results.csv").read_text()
    _assert_same_rows(again, full)
    kept = again.splitlines(keepends=True)
    assert kept[:3] == lines[:3] and kept[5] == lines[5]  # finished rows are kept as they were
    assert not [p for p in out.iterdir() if TMP_MARK in p.name]


def test_parquet_copy_matches_the_csv(tmp_path, hist):
    pq = pytest.importorskip("pyarrow.parquet")
    spec = load_spec(_spec_file(tmp_path, GRID.format(h=hist, block=8)))
    res = run_sweep(spec, tmp_path / "out", workers=1, report=False)
    assert tmp_path / "out" / "results.parquet" in res.files
    table = pq.read_table(tmp_path / "out" / "results.parquet").to_pydict()
    rows = _rows(tmp_path / "out")
    assert table["heave.kp"] == [float(r["heave.kp"]) for r in rows]
    assert table["corr_az"] == [float(r["corr_az"]) for r in rows]
    assert table["status"] == ["ok"] * 6


def _two_history_spec(tmp_path: Path, hist: Path) -> Path:
    h2 = _history(tmp_path / "h2.csv", freq=0.3)
    return _spec_file(tmp_path, f"""histories = ["{hist}", "{h2}"]
configs = ["fc1/af1-1", "fc1/cw-1"]
metrics = ["corr_az", "perceived_err_rms", "max_pitch_deg"]
[grid]
"heave.tau_il_s" = [0.2, 0.6]
""")


def test_local_processes_and_a_dask_cluster_give_the_in_process_results(tmp_path, hist):
    distributed = pytest.importorskip("distributed")
    spec = load_spec(_two_history_spec(tmp_path, hist))
    run_sweep(spec, tmp_path / "one", workers=1, report=False)
    run_sweep(spec, tmp_path / "procs", workers=2, block=2, report=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        res = run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, block=3, report=False)
    assert res.n_cases == 8 and res.n_failed == 0
    ref = (tmp_path / "one" / "results.csv").read_text()
    assert len(ref.splitlines()) == 9
    _assert_same_rows((tmp_path / "procs" / "results.csv").read_text(), ref)
    _assert_same_rows((tmp_path / "dask" / "results.csv").read_text(), ref)


def test_an_unreachable_scheduler_is_a_one_line_error(tmp_path, hist, capsys):
    pytest.importorskip("distributed")
    spec = _spec_file(tmp_path, f'histories = ["{hist}"]')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "tcp://127.0.0.1:9" in err


def _flightsim() -> list[str]:
    script = Path(sys.executable).with_name("flightsim")
    return [str(script)] if script.exists() else [sys.executable, "-m", "flightsim.cli"]


def _one_case_blocks(folder: Path, hist: Path, steps: int) -> Path:
    """A spec of ``steps`` AF1 cases over heave.kp, one case per block (each block a separate result)."""
    return _spec_file(folder, f"""histories = ["{hist}"]
configs = ["fc1/af1-1"]
block_configs = 1
[grid]
"heave.kp" = {{ from = 0.5, to = 5.0, steps = {steps} }}
""")


def test_an_interrupted_sweep_leaves_valid_results_that_resume_completes(tmp_path):
    hist = _history(tmp_path / "long.csv", frames=60 * 60)
    spec = _one_case_blocks(tmp_path, hist, 40)
    out = tmp_path / "out"
    cmd = _flightsim() + ["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-report", "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv_path = out / "results.csv"
    end = time.monotonic() + 180
    while time.monotonic() < end and proc.poll() is None:
        if csv_path.exists() and len(csv_path.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.strip().endswith("interrupted"), err
    rows = _rows(out)
    assert 2 <= len(rows) < 40 and all(r["status"] == "ok" and r["corr_az"] for r in rows)
    assert not [p for p in out.iterdir() if TMP_MARK in p.name]
    done = len(rows)
    run = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert f"{40 - done} run, {done} already done" in run.stdout
    assert [r["case"] for r in _rows(out)] == [str(i) for i in range(40)]


def test_a_signal_that_a_library_turns_into_an_error_still_stops_the_sweep(tmp_path, hist, monkeypatch):
    """SIGINT's Stopped may be raised inside code that converts it (a C extension calling back into
    Python): the block then fails with an ordinary error; the sweep stops and does not record it."""
    import flightsim.sweep.task as task_mod

    calls, run = [], task_mod._run

    def run_or_swallow(task):
        calls.append(task.id)
        if len(calls) == 3:
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(5.0)
            except BaseException:
                raise RuntimeError("a library's error") from None
        return run(task)

    monkeypatch.setattr(task_mod, "_run", run_or_swallow)
    spec = _one_case_blocks(tmp_path, hist, 8)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-report", "-q"]) == 128 + signal.SIGINT
    assert len(calls) == 3
    assert stop_received() is None  # the run is over: a later sweep in this process is not stopped by its signal
    rows = _rows(out)
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)


def _children(pid: int) -> set[int]:
    kids = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids |= {int(k) for k in (task / "children").read_text().split()}
    return kids


def test_sigterm_stops_the_local_workers_and_leaves_valid_results(tmp_path):
    hist = _history(tmp_path / "long.csv", frames=60 * 60)
    spec = _spec_file(tmp_path, f"""histories = ["{hist}"]
configs = ["fc1/af1-1"]
block_configs = 1
metrics = ["corr_az", "max_pitch_deg"]
[grid]
"heave.kp" = {{ from = 0.5, to = 5.0, steps = 60 }}
""")
    out = tmp_path / "out"
    proc = subprocess.Popen(_flightsim() + ["sweep", str(spec), "--out", str(out), "--workers", "2", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv_path = out / "results.csv"
    end = time.monotonic() + 240
    while time.monotonic() < end and proc.poll() is None:
        if csv_path.exists() and len(csv_path.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    workers = _children(proc.pid)
    assert len(workers) >= 2  # the spawned workers (and multiprocessing's helper)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and err.strip().endswith("terminated"), err
    rows = _rows(out)
    assert 2 <= len(rows) < 60 and all(r["status"] == "ok" for r in rows)
    assert not (out / "report.html").exists()
    end = time.monotonic() + 10
    while time.monotonic() < end and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.1)
    assert not [w for w in workers if Path(f"/proc/{w}").exists()]


def test_tasks_never_raise():
    t = np.arange(10) / 60.0
    inputs = {"t_s": t, "ax_fps2": t * 0, "ay_fps2": t * 0, "az_fps2": t * 0 - 32.174, "p_dps": t * 0,
              "qbar_psf": t * 0 + 134.0}
    res = run_task(Task(0, "x", inputs, 1 / 60, [Case(0, "fc1/af1-1", [("heave.nothing", 1.0)])]))
    assert res.results[0].error.startswith("AttributeError") or "nothing" in res.results[0].error
    with pytest.raises(FlightsimError):
        parse_spec({}, "empty")


def test_a_bad_history_is_one_line_naming_the_file_and_nothing_is_written(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,ax_fps2,ay_fps2,az_fps2,p_dps,qbar_psf\n0,0,0,-32.174,0,134\n0.1,0,0,nan,0,134\n")
    spec = _spec_file(tmp_path, f'histories = ["{bad}"]')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.csv" in err
    assert not (tmp_path / "out").exists()


def test_a_scenario_is_flown_once_and_swept_like_a_history(tmp_path):
    sc = tmp_path / "short.toml"
    sc.write_text('name = "short"\nduration_s = 6.0\nsettle_s = 1.0\n')
    spec = load_spec(_spec_file(tmp_path, f'scenarios = ["{sc}"]\nconfigs = ["fc1/af1-1", "fc1/cw-1"]\n'
                                          'metrics = ["corr_az", "max_pitch_deg"]'))
    res = run_sweep(spec, tmp_path / "out", workers=1, report=False)
    rows = _rows(tmp_path / "out")
    assert res.n_failed == 0 and [r["config"] for r in rows] == ["fc1/af1-1", "fc1/cw-1"]
    assert rows[0]["source"] == f"scenario:{sc}" and rows[0]["max_pitch_deg"] != rows[1]["max_pitch_deg"]


def test_a_grid_over_the_plant_runs_each_plant_as_a_single_run_does(tmp_path, hist):
    spec = load_spec(_spec_file(tmp_path, f"""histories = ["{hist}"]
configs = ["fc1/af1-1"]
metrics = ["corr_cmd_meas", "meas_over_cmd"]
[grid]
"plant.sensor.sensitivity_v_per_g" = [0.05, 0.1, 0.2]
"""))
    run_sweep(spec, tmp_path / "out", workers=1, report=False)
    rows = _rows(tmp_path / "out")
    assert len({r["meas_over_cmd"] for r in rows}) == 3
    ref = _single(hist, "fc1/af1-1", ["plant.sensor.sensitivity_v_per_g=0.2"])
    assert float(rows[2]["meas_over_cmd"]) == pytest.approx(ref["meas_over_cmd"], rel=1e-12)


def test_a_scenario_flown_at_each_seed_is_a_source_per_seed(tmp_path):
    """seeds = [1, 2]: two flights (turbulence and remnant differ), each swept, labelled with its seed."""
    sc = tmp_path / "short.toml"
    sc.write_text('name = "short"\nduration_s = 6.0\nsettle_s = 1.0\n')
    spec = load_spec(_spec_file(tmp_path, f'scenarios = ["{sc}"]\nseeds = [1, 2]\nconfigs = ["fc1/af1-1"]\n'
                                          'metrics = ["corr_az", "max_pitch_deg"]'))
    assert [g.source.seed for g in spec.groups] == [1, 2]
    res = run_sweep(spec, tmp_path / "out", workers=1, report=False)
    rows = _rows(tmp_path / "out")
    assert res.n_failed == 0 and [r["source"] for r in rows] == [f"scenario:{sc}:seed=1", f"scenario:{sc}:seed=2"]
    assert rows[0]["corr_az"] != rows[1]["corr_az"]
    sources = load_sources(spec)
    a, b = (sources[g.source.label].inputs["az_fps2"] for g in spec.groups)
    assert not np.array_equal(a, b)


def test_the_validation_sweep_flies_each_condition_at_three_seeds_with_its_own_presets():
    from flightsim.sweep.spec import thesis_spec

    spec = thesis_spec("validation")
    assert spec.thesis and [(g.source.spec, g.source.seed) for g in spec.groups] == [
        ("fc1", 1), ("fc1", 2), ("fc1", 3), ("fc2", 1), ("fc2", 2), ("fc2", 3)]
    assert all(c.startswith(g.source.spec + "/") for g in spec.groups for c in g.configs)
    assert sum(len(g.configs) for g in spec.groups) == 3 * 22
    assert spec.constraints == ("limit_time_frac<=0.01",) and spec.rank == "perceived_err_rms"


def test_the_default_ranking_puts_a_case_on_the_stops_after_every_case_off_them(tmp_path):
    from flightsim.fidelity.report import ranked

    rows = [{"case": "0", "perceived_err_rms": "0.1", "limit_time_frac": "0.5"},
            {"case": "1", "perceived_err_rms": "0.3", "limit_time_frac": "0.0"},
            {"case": "2", "perceived_err_rms": "0.2", "limit_time_frac": "0.01"},
            {"case": "3", "perceived_err_rms": "0.05", "limit_time_frac": "0.02"}]
    spec = parse_spec({"histories": ["fc1"]}, "s.toml")
    order = ranked(rows, spec.rank, spec.constraints)
    assert [(r["case"], ok) for r, ok in order] == [("2", True), ("1", True), ("3", False), ("0", False)]
    free = parse_spec({"histories": ["fc1"], "constraints": []}, "s.toml")
    assert free.constraints == () and [r["case"] for r, _ in ranked(rows, free.rank, free.constraints)] == [
        "3", "0", "2", "1"]
