"""Sweep speed: a 100 x 100 grid (10,000 configurations) over the 120 s fc1 history, all metrics.

    python bench/sweep_speed.py [--steps 100] [--workers N] [--no-thesis]

The grid is heave.kp 0.1 .. 10 x heave.tau_il_s 0.02 .. 6 s (both in 100
steps) on fc1/af1-1, rigid-beam plant, every metric, results.csv written as
blocks finish (no report). Prints the grid's wall time, then the thesis sweep's
(22 presets with results.csv and report.html), each after one untimed warm-up
(numba's cache loaded); the last line is ``grid_seconds=<n>``. Target: under
20 s for the grid, under 10 s for the thesis sweep.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from flightsim.sweep.runner import run_sweep
from flightsim.sweep.spec import parse_spec, thesis_spec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100, help="grid steps per axis")
    ap.add_argument("--workers", type=int, default=None,
                    help="local worker processes (default: all in this process, the kernel threading over the cores)")
    ap.add_argument("--no-thesis", action="store_true", help="time the grid only")
    a = ap.parse_args()
    grid = parse_spec({"name": "bench", "histories": ["fc1"], "configs": ["fc1/af1-1"],
                       "grid": {"heave.kp": {"from": 0.1, "to": 10.0, "steps": a.steps},
                                "heave.tau_il_s": {"from": 0.02, "to": 6.0, "steps": a.steps}}}, "bench")
    with tempfile.TemporaryDirectory() as tmp:
        # 65 configurations: loads the parallel compiled kernel (the thesis sweep's blocks are serial)
        small = parse_spec({"name": "warm", "histories": ["fc1"], "configs": ["fc1/af1-1"],
                            "grid": {"heave.kp": {"from": 0.1, "to": 10.0, "steps": 65}}}, "warm-up")
        run_sweep(small, Path(tmp) / "warm", report=False, workers=1)
        if not a.no_thesis:
            t0 = time.perf_counter()
            run_sweep(thesis_spec(), Path(tmp) / "thesis", workers=a.workers)
            print(f"thesis_seconds={time.perf_counter() - t0:.2f}  (22 presets, results.csv and report.html)")
        t0 = time.perf_counter()
        res = run_sweep(grid, Path(tmp) / "grid", report=False, workers=a.workers)
        dt = time.perf_counter() - t0
        frames = 7200 * res.n_cases
        print(f"{res.n_cases} configurations, {res.n_failed} failed, {frames / dt:.3g} config-frames/s with metrics")
    print(f"grid_seconds={dt:.2f}")


if __name__ == "__main__":
    main()
