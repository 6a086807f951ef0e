"""What two MPC configurations add to ``flightsim sweep thesis``.

    python bench/mpc_sweep_cost.py [--repeat 2]

Runs the built-in ``thesis`` sweep (its 22 presets on the two shipped histories, the report
included), then the same sweep with ``mpc`` and ``mpc-preview`` added to both groups, each
``--repeat`` times after one untimed warm-up of each (compiles and caches), and reports the best
wall time of each. Target (issue 22): at most 3x. Last line: ``mpc_sweep_time_ratio=``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

MPC = ("mpc", "mpc-preview")


def timed(spec) -> float:
    from flightsim.sweep.runner import run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_sweep(spec, Path(tmp) / "out")
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    from flightsim.sweep.spec import thesis_spec

    thesis = thesis_spec("thesis")
    with_mpc = dataclasses.replace(thesis, groups=tuple(dataclasses.replace(g, configs=tuple(g.configs) + MPC)
                                                        for g in thesis.groups))
    timed(thesis), timed(with_mpc)  # warm-up: compiles and caches
    t_thesis = min(timed(thesis) for _ in range(a.repeat))
    t_mpc = min(timed(with_mpc) for _ in range(a.repeat))
    n = sum(len(g.configs) for g in thesis.groups)
    print(f"sweep thesis ({n} cases): {t_thesis:.2f} s; with {', '.join(MPC)} added to both groups "
          f"({n + 2 * len(thesis.groups)} cases): {t_mpc:.2f} s (best of {a.repeat} each)")
    print(f"mpc_sweep_time_ratio={t_mpc / t_thesis:.2f}")


if __name__ == "__main__":
    main()
