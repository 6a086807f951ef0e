"""FC I's answer against the plant model: the shipped fc1 history replayed closed loop on each plant.

For plant in (rigid-beam, identified, lti, and the identified model without its low-frequency
extension: eq. 3.4 alone, the former model) and configuration in (final, fc1/af1-1, fc1/cw-1,
fc1/cw-3, fc1/af2-2): the share of frames at a limit (any axis at a command clamp or the cab at a
travel stop, ``RunSummary.frames_at_limit``) and the correlation of cab a_z with aircraft a_z
(``RunSummary.corr_az``), as a markdown table (docs/plant.md, "Below the identified band").
The last line is one figure: the worst share at a limit of ``final`` over the three plant models.
``--listing`` runs the core as the listing does (engage reference AZP/g + 1, position integrators
1/s^2 without the neutral return, the listing's command clamps): the core before issue 18's item 1.

Usage: python bench/plant_table.py [--history fc1] [--seed N] [--listing]
"""

import argparse

from cueing.presets import load_config
from flightsim.replay import replay
from maneuvers import histories

CONFIGS = ("final", "fc1/af1-1", "fc1/cw-1", "fc1/cw-3", "fc1/af2-2")
PLANTS = {  # row label: the plant settings
    "rigid-beam": ["plant.model=rigid-beam"],
    "identified": ["plant.model=identified"],
    "lti": ["plant.model=lti"],
    "identified, eq. 3.4 alone (crossover 0)": ["plant.model=identified", "plant.identified_crossover_rad_s=0"],
}
MODELS = ("rigid-beam", "identified", "lti")  # the rows of the last line's figure
LISTING = ["options.reference=listing", "options.neutral_return_rad_s=0", "limits.envelope=listing"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--history", default="fc1", choices=histories.HISTORIES)
    ap.add_argument("--seed", type=int, default=None, help="sensor-noise seed (default: each configuration's own)")
    ap.add_argument("--listing", action="store_true", help="the core's listing behaviour (docstring)")
    args = ap.parse_args()
    core = LISTING if args.listing else []
    history = histories.load(args.history)
    rows = {}
    for label, settings in PLANTS.items():
        configs = [load_config(name, settings + core) for name in CONFIGS]
        _, summaries = replay(history, configs, seed=args.seed, source=args.history)
        rows[label] = {name: (s.frames_at_limit / history.n_frames, s.corr_az)
                       for name, s in zip(CONFIGS, summaries)}
    print(f"history {args.history}, {history.n_frames} frames, core {'as the listing' if args.listing else 'default'}; each cell: time at a limit, correlation of cab a_z "
          "with aircraft a_z")
    print("| plant | " + " | ".join(CONFIGS) + " |")
    print("|---" * (len(CONFIGS) + 1) + "|")
    for model, row in rows.items():
        print(f"| {model} | " + " | ".join(f"{100 * row[c][0]:.1f} %, {row[c][1]:+.3f}" for c in CONFIGS) + " |")
    print(f"worst_limit_frac_final={max(rows[m]['final'][0] for m in MODELS):.4f}")


if __name__ == "__main__":
    main()
