"""The score table of docs/mpc.md: model-predictive cueing against the thesis's presets.

    python bench/mpc_scores.py [--seeds 1 2 3 4 5] [--out DIR] [--bode docs/img/mpc-bode.png]

fc1 and fc2 are flown at each seed (``flightsim.sweep``: turbulence, pilot remnant and sensor noise
from the seed), and every configuration of that condition (its thesis presets, ``final``, ``mpc``,
``mpc-preview`` and ``mpc-perceived``) replays each flight closed loop. The table gives, per
condition, the mean over the seeds of the composite ``cue_defect_score`` (docs/metrics.md, lower is better), the correlation
and the scaled gain of cab vs aircraft a_z, the share of frames at a limit, the largest |pitch|, the
RMS jerk, and the OMCT heave gain and phase at 1 rad/s (``flightsim.fidelity.omct``, the condition's
q-bar), for the three MPC configurations, the best thesis preset of the condition (lowest mean score)
and ``final``. The Bode plot draws the OMCT heave describing function of ``mpc`` beside the best CW
and AF1 presets of fc1. Last line: ``mpc_score_margin_fc1=`` and ``_fc2=`` (best thesis preset's
score less the causal MPC's: positive when the MPC is better).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COLUMNS = (("cue_defect_score", "score", "{:.3f}"), ("corr_az", "corr a_z", "{:.3f}"),
           ("gain_az_scaled", "gain a_z", "{:.3f}"), ("limit_time_frac", "at limit", "{:.1%}"),
           ("max_pitch_deg", "max |theta| (deg)", "{:.2f}"), ("jerk_rms", "jerk RMS (m/s^3)", "{:.3f}"))
MPC = ("mpc", "mpc-preview", "mpc-perceived")
QBAR_PSF = {"fc1": 134.0, "fc2": 411.0}  # the thesis's two flight conditions (Sec. 5.3.1)


def sweep(seeds, out: Path):
    from cueing.presets import preset_names
    from flightsim.sweep.runner import run_sweep
    from flightsim.sweep.spec import parse_spec

    groups = [{"scenario": fc, "seeds": list(seeds),
               "configs": [n for n in preset_names() if n.startswith(fc + "/")] + ["final", *MPC]}
              for fc in ("fc1", "fc2")]
    spec = parse_spec({"name": "mpc-scores", "group": groups}, "bench/mpc_scores.py")
    run_sweep(spec, out, progress=True)
    with open(out / "results.csv", newline="") as f:
        return [r for r in csv.DictReader(f)]


def means(rows):
    """(scenario, config) -> metric -> mean over the seeds."""
    by: dict = {}
    for r in rows:
        if r["status"] != "ok":
            raise SystemExit(f"{r['config']} on {r['source']}: {r['error']}")
        by.setdefault((r["source"].split(":")[1], r["config"]), []).append(r)  # "scenario:fc1:seed=3"
    return {k: {m: float(np.mean([float(r[m]) for r in v])) for m, _, _ in COLUMNS} | {"n": len(v)}
            for k, v in by.items()}


def omct_1rad(name: str, qbar_psf: float):
    from cueing.presets import load_config
    from flightsim.fidelity.omct import TESTS, quiet, response

    heave = next(t for t in TESTS if t.name == "heave")
    h, limited = response(quiet(load_config(name)), heave, 1.0, qbar_psf)
    return abs(h), math.degrees(math.atan2(h.imag, h.real)), limited


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--out", type=Path, help="the sweep's folder (default: a temporary one)")
    ap.add_argument("--bode", type=Path, default=ROOT / "docs" / "img" / "mpc-bode.png")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = sweep(a.seeds, a.out or Path(tmp))
    m = means(rows)
    margins = {}
    print(f"Mean over seeds {', '.join(map(str, a.seeds))}; OMCT heave at 1 rad/s at the condition's q-bar.\n")
    print("| condition | configuration | " + " | ".join(h for _, h, _ in COLUMNS) + " | OMCT gain | OMCT phase (deg) |")
    print("|" + "---|" * (len(COLUMNS) + 4))
    for fc in ("fc1", "fc2"):
        thesis = {c: v for (cond, c), v in m.items() if cond == fc and c not in MPC}
        presets = {c: v for c, v in thesis.items() if c.startswith(fc + "/")}
        best = min(presets, key=lambda c: presets[c]["cue_defect_score"])
        margins[fc] = presets[best]["cue_defect_score"] - m[(fc, "mpc")]["cue_defect_score"]
        for name, label in ((MPC[0], "mpc (causal)"), (MPC[1], "mpc-preview (1 s)"), (MPC[2], "mpc-perceived"),
                            (best, f"{best} (best thesis preset)"), ("final", "final")):
            v = m[(fc, name)]
            gain, phase, limited = omct_1rad(name, QBAR_PSF[fc])
            cells = [fmt.format(v[k]) for k, _, fmt in COLUMNS]
            omct = [f"{gain:.3f}" + (" (at a limit)" if limited else ""), f"{phase:+.1f}"]
            print(f"| {fc} | {label} | " + " | ".join(cells + omct) + " |")
    bode(a.bode, m)
    print(f"\nBode plot: {a.bode.relative_to(ROOT) if a.bode.is_relative_to(ROOT) else a.bode}")
    print(f"mpc_score_margin_fc1={margins['fc1']:.4f} mpc_score_margin_fc2={margins['fc2']:.4f}")


def bode(path: Path, m) -> None:
    """The OMCT heave describing function of mpc beside fc1's best CW and best AF1 preset."""
    from cueing.presets import load_config
    from flightsim.fidelity.omct import bode_compare, run_omct

    def best(prefix):
        cands = {c: v for (cond, c), v in m.items() if cond == "fc1" and c.startswith(prefix)}
        return min(cands, key=lambda c: cands[c]["cue_defect_score"])

    names = ("mpc", best("fc1/cw-"), best("fc1/af1-"))
    series = {n: run_omct(load_config(n), tests=("heave",), qbar_psf=QBAR_PSF["fc1"]) for n in names}
    path.parent.mkdir(parents=True, exist_ok=True)
    bode_compare(series, path, "heave", "OMCT heave describing function at F.C. I (134 psf): MPC, CW, AF1")


if __name__ == "__main__":
    main()
