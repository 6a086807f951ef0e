"""Maximum load factor of the f18 at the two tanker conditions: full aft stick held.

Trims at 205 KTAS / 2,000 ft (FC I) and 440 KTAS / 15,000 ft (FC II), pulls
the stick fully aft and holds it for 6 s, with full afterburner (the
throttle that best holds speed) and with the throttle left at trim. Prints
the peak body-axis load factor at the CG (``accelerations/Nz``, what the g
limiter holds below 7.5 g), the peak alpha (alpha limiter: 26 deg) and the
load factor the lift at the alpha limit gives at the trim dynamic pressure.

    python bench/max_load_factor.py [--seconds 6]

Last line: ``n_max_fc1=<g>, n_max_fc2=<g>`` (full afterburner).
"""

from __future__ import annotations

import argparse

from flightsim.aero import flying_qualities as fq

CONDITIONS = {"fc1": (205.0, 2000.0), "fc2": (440.0, 15000.0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0, help="how long the stick is held (default 6)")
    a = ap.parse_args()
    print("| condition | throttle | n max [g] | at t [s] | qbar there [psf] | alpha max [deg] |"
          " n at the alpha limit, trim qbar [g] |")
    print("|---|---|---|---|---|---|---|")
    best = {}
    for key, (ktas, alt_ft) in CONDITIONS.items():
        n_alpha_lim = fq.trimmed("f18", ktas, alt_ft, True)["fcs/pitch-n-alpha-limit-g"]
        for throttle, label in ((2.0, "full afterburner"), (None, "as trimmed")):
            r = fq.full_aft_pull("f18", ktas, alt_ft, t_s=a.seconds, throttle=throttle)
            i = int(r["nz_g"].argmax())
            print(f"| {ktas:g} KTAS / {alt_ft:,.0f} ft | {label} | {r['nz_g'][i]:.2f} | {r['t_s'][i]:.2f}"
                  f" | {r['qbar_psf'][i]:.0f} | {r['alpha_deg'].max():.1f} | {n_alpha_lim:.2f} |")
            if throttle is not None:
                best[key] = r["nz_g"][i]
    print(f"n_max_fc1={best['fc1']:.2f}, n_max_fc2={best['fc2']:.2f}")


if __name__ == "__main__":
    main()
