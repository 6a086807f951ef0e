"""JSBSim steps per second: our f18 against JSBSim's bundled f16, same run.

Each aircraft is trimmed at the same condition, then stepped at 120 Hz with
the pilot station read every step (what the frame loop does); the figure is
the best of several repetitions. Last line: ``f18_over_f16=<ratio>`` (the
f18's speed over the f16's: 1.0 = as fast, 0.67 = 1.5x slower).

    python bench/fdm_speed.py [--seconds 60] [--repeats 5] [--ktas 440 --alt-ft 15000]
"""

from __future__ import annotations

import argparse
import time

from flightsim.errors import FlightsimError
from flightsim.aero.fdm import FDM


def steps_per_s(name: str, ktas: float, alt_ft: float, seconds: float, repeats: int) -> float:
    f = FDM(name, rate_hz=120.0)
    n = int(seconds * f.rate_hz)
    best = 0.0
    for _ in range(repeats):
        try:
            f.trim(ktas, alt_ft)
        except FlightsimError as exc:
            print(f"  {name}: {exc}; timing from the untrimmed initial condition")
            f.set_ic(ktas, alt_ft)
        run, read = f.exec.run, f.pilot.read
        t0 = time.perf_counter()
        for _ in range(n):
            run()
            read()
        best = max(best, n / (time.perf_counter() - t0))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per repetition")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--ktas", type=float, default=440.0)
    ap.add_argument("--alt-ft", type=float, default=15000.0)
    a = ap.parse_args()
    rates = {}
    for name in ("f16", "f18", "f16", "f18"):  # interleaved against drift
        r = steps_per_s(name, a.ktas, a.alt_ft, a.seconds, a.repeats)
        rates[name] = max(rates.get(name, 0.0), r)
    for name, r in rates.items():
        print(f"{name}: {r:,.0f} steps/s ({r / 120.0:,.0f}x real time at 120 Hz)")
    print(f"f18_over_f16={rates['f18'] / rates['f16']:.3f}")


if __name__ == "__main__":
    main()
