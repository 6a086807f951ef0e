"""The cab's jerk where the pitch axis meets and leaves its limit, closed loop on the rigid beam.

A CW configuration at a high gain (fc1/cw-1, no neutral return) is pushed onto
the pitch limit by a 10 s a_z push of +6 ft/s^2 and lifted off it by a pull of
the same size, once with the project's envelope (command inside the travel,
braking at limits.brake_accel_dps2) and once with the listing's clamps (the
command runs past the plant's -10 deg stop, which the cab hits). The jerk is
d(az_cab_fps2)/dt, the truth the pilot feels, in ft/s^3; "at a transition" is
within 0.5 s of a frame where the command or the cab arrives at or leaves its
limit, "free" is the largest jerk elsewhere in the run (the cue's own).

    python bench/limit_jerk.py
"""

from __future__ import annotations

import numpy as np

from cueing.constants import G_FPS2
from cueing.presets import load_config
from flightsim.replay import replay
from maneuvers.frames import FrameTable

HZ = 60
TRIM_AZ_FPS2 = -31.832


def history() -> FrameTable:
    n = 40 * HZ
    t = np.arange(n) / HZ
    az = np.full(n, TRIM_AZ_FPS2)
    az[2 * HZ:12 * HZ] += 6.0
    az[20 * HZ:30 * HZ] -= 6.0
    zero = np.zeros(n)
    return FrameTable({"t_s": t, "ax_fps2": zero, "ay_fps2": zero, "az_fps2": az, "p_dps": zero,
                       "qbar_psf": np.full(n, 134.0)})


def jerks(table, at_limit: np.ndarray) -> tuple[float, float]:
    jerk = np.abs(np.diff(table["az_cab_fps2"])) * HZ
    edges = np.flatnonzero(np.diff(at_limit.astype(int)) != 0)
    near = np.zeros(jerk.size, dtype=bool)
    for k in edges:
        near[max(0, k - HZ // 2):k + HZ // 2] = True
    return float(jerk[near].max()) if near.any() else 0.0, float(jerk[~near].max())


def main() -> None:
    base = ["options.neutral_return_rad_s=0", "options.reference_tau_s=1e12", "name=cw-1"]
    project = load_config("fc1/cw-1", base)
    listing = load_config("fc1/cw-1", base[:-1] + ["limits.envelope=listing", "name=listing"])
    (a, b), _ = replay(history(), [project, listing])
    lo = project.command_limits()[0]
    at_a = np.abs(a["theta_cmd_deg"] - lo) < 1e-9
    at_b = b["theta_meas_deg"] <= project.plant.pitch_min_deg + 1e-6
    ja, fa = jerks(a, at_a)
    jb, fb = jerks(b, at_b)
    print(f"project envelope: {at_a.sum()} frames at the {lo:g} deg limit, cab jerk at a transition "
          f"{ja:.1f} ft/s^3 (free motion {fa:.1f})")
    print(f"listing clamps:   {at_b.sum()} frames on the {project.plant.pitch_min_deg:g} deg stop, cab jerk at a "
          f"transition {jb:.1f} ft/s^3 (free motion {fb:.1f})")
    print(f"max_cab_jerk_at_limit_fps3={ja:.1f}")


if __name__ == "__main__":
    main()
