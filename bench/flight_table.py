"""Each condition's presets and `final` flown in lockstep on the formation task, over seeds.

For FC I and FC II: `flightsim fly fcN --seed S` with `final` and every preset of
that condition on the same flight (the scripted pilot flies the aircraft; each
configuration drives its own copy of the default plant), seeds 1-5. Per
configuration: the largest share of frames at a limit over the seeds, the
largest |theta_cmd|, and the mean and range of the cab-to-aircraft a_z
correlation and gain_az_scaled (flightsim.fidelity.metrics: Sc1 x the regression gain).

    python bench/flight_table.py [--seeds 5] [--duration 120] [--set options.reference=listing ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile

from cueing.presets import preset_names


def fly(scenario: str, seed: int, duration: float, configs: list[str], sets: list[str], out: str) -> list[dict]:
    cmd = [sys.executable, "-m", "flightsim.cli", "fly", scenario, "--seed", str(seed), "--duration", str(duration),
           "--no-plot", "--json", "-q", "--out", out]
    for c in configs:
        cmd += ["-c", c]
    for s in sets:
        cmd += ["--set", s]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"flight_table: {scenario} seed {seed}: {done.stderr.strip()}")
    return json.loads(done.stdout)["cueing"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    worst_final = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for sc in ("fc1", "fc2"):
            configs = ["final"] + [n for n in preset_names() if n.startswith(sc + "/")]
            rows: dict[str, list[dict]] = {}
            for seed in range(1, a.seeds + 1):
                for r in fly(sc, seed, a.duration, configs, a.set, tmp):
                    rows.setdefault(r["config"], []).append(r)
            print(f"{sc}, seeds 1-{a.seeds}, {a.duration:g} s")
            print(f"  {'config':14s} {'at limit':>9s} {'max|th|':>8s} {'corr mean [min, max]':>24s} {'gain mean':>10s}")
            for name, rs in rows.items():
                lim = max(r["limit_time_frac"] for r in rs)
                th = max(r["max_abs_theta_cmd_deg"] for r in rs)
                c = [r["corr_az"] for r in rs]
                g = [r["gain_az_scaled"] for r in rs]
                print(f"  {name:14s} {100 * lim:8.2f}% {th:8.2f} {sum(c) / len(c):8.3f} [{min(c):6.3f}, {max(c):6.3f}]"
                      f" {sum(g) / len(g):10.4f}")
                if name.startswith("final"):
                    worst_final = max(worst_final, lim)
    print(f"worst_limit_frac_final={worst_final:.4f}")


if __name__ == "__main__":
    main()
