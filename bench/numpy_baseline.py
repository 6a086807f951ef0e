"""The alternative the core did not take: numpy over the configuration axis.

Runs only the AF1 heave channel (accelerometer and reference low-passes, error,
Euler washout, AB2 double integration, clamp) against a 4th-order ZOH servo and
beam accelerometer, every frame one set of array operations of shape (N,). It
is a subset of the real frame (no surge, sway, roll, tilt, schedule, safety),
so its speed is an upper bound for a full numpy core: compare with
``bench/replay_batch.py``. Last line: ``config_frames_per_s=<number>``.

    python bench/numpy_baseline.py --configs 10000 --seconds 12
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import signal

from cueing.constants import G_FPS2, R2D


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=10000)
    ap.add_argument("--seconds", type=float, default=12.0)
    args = ap.parse_args()
    n, dt = args.configs, 1.0 / 60.0
    frames = int(args.seconds / dt)
    g, sc1, sc2, w = G_FPS2, 50.0, 0.1, 3.0
    kp = np.linspace(0.3, 7.0, n)
    tau = np.linspace(0.06, 1.0, n)
    wn, z = 45.0, 0.55
    den = np.polymul([1, 2 * z * wn, wn * wn], [1, 2 * z * wn, wn * wn])
    a, b, c, d, _ = signal.cont2discrete(signal.tf2ss([wn**4], den), dt)
    t = np.arange(frames) * dt
    az = -g + 0.3 * g * np.sin(2 * np.pi * 0.5 * t)
    x = np.zeros((4, n))
    acc_filt, afdotp, ref, refdotp = np.full(n, -1.0), np.zeros(n), np.zeros(n), np.zeros(n)
    zhi, thdotp, thp, qdotp = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    accz = np.full(n, -1.0)
    t0 = time.perf_counter()
    for k in range(frames):
        afdot = (accz - acc_filt) * w
        acc_filt = acc_filt + dt / 2 * (3 * afdot - afdotp)
        afdotp = afdot
        refdot = ((az[k] / g + 1) / sc1 - ref) * w
        ref = ref + dt / 2 * (3 * refdot - refdotp)
        refdotp = refdot
        err = (ref - (acc_filt + 1)) * g * sc1
        amotz = sc2 * kp * err
        zhi = zhi + (amotz - zhi) / tau * dt
        qdot = -R2D * (amotz - zhi) / 12.0
        thdot = thdotp + dt / 2 * (3 * qdot - qdotp)
        th = np.clip(thp + dt / 2 * (3 * thdot - thdotp), -25.0, 40.0)
        qdotp, thdotp, thp = qdot, thdot, th
        x = a @ x + b @ (th[None, :] * 1.0)
        alpha = (c @ (a @ x) - c @ x)[0] / dt  # crude accelerometer: change of servo rate
        accz = -(0.1 * 12.0 * np.radians(alpha) / g) * 2.0 - 1.0
    wall = time.perf_counter() - t0
    print(f"configs={n} frames={frames} wall_s={wall:.4f}")
    print(f"config_frames_per_s={n * frames / wall:.4g}")


if __name__ == "__main__":
    main()
