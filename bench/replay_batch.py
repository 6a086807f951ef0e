"""Throughput of N configurations in lockstep over one 60 Hz history, closed loop.

    python bench/replay_batch.py --configs 10000 --seconds 120

The configurations are a grid over the thesis's AF1 parameters (KP, tau_IL)
around ``final``; the plant is the rigid-beam model. Recording every frame of
10,000 configurations would need gigabytes, so the sweep keeps the in-kernel
fidelity sums only (``--record`` keeps every frame, for small N). The first
call compiles (or loads the numba cache) and is timed apart. The best of
``--repeat`` runs is reported, as wall time and as the process's CPU time
(all threads; on a machine shared with other jobs the CPU figure is the
steadier one). Last line: ``config_frames_per_s=<number>`` (wall).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from cueing.constants import G_FPS2
from cueing.batch import N_METRICS, run_closed_loop
from cueing.core import compile_params
from cueing.layout import N_OUTPUTS
from cueing.plant import N_OUT, build_plant
from cueing.presets import load_config
from maneuvers.frames import level_flight


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=10000)
    ap.add_argument("--seconds", type=float, default=120.0)
    ap.add_argument("--rate-hz", type=float, default=60.0)
    ap.add_argument("--record", action="store_true", help="record every frame of every configuration")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs; the best is reported")
    args = ap.parse_args()
    if args.configs < 1 or args.seconds <= 0:
        ap.error("--configs must be >= 1 and --seconds > 0")

    table = level_flight(args.seconds, args.rate_hz, 134.0)
    t = table["t_s"]
    az = table["az_fps2"] + 0.3 * G_FPS2 * np.sin(2 * np.pi * 0.5 * t) * np.exp(-((t - 10.0) / 8.0) ** 2)
    u = np.column_stack([table["ax_fps2"], table["ay_fps2"], az, table["p_dps"], table["qbar_psf"]])
    dt = table.dt_s
    base = load_config("final")
    kp = np.linspace(0.3, 7.0, max(1, int(np.sqrt(args.configs))))
    tau = np.linspace(0.06, 1.0, int(np.ceil(args.configs / len(kp))))
    P = np.empty((args.configs, compile_params(base, dt).shape[0]))
    for i in range(args.configs):
        heave = dataclasses.replace(base.heave, kp=float(kp[i % len(kp)]), tau_il_s=float(tau[i // len(kp)]))
        P[i] = compile_params(dataclasses.replace(base, heave=heave), dt)
    plant = build_plant(base.plant, dt)
    PP = plant.params[None, :]
    n_t = u.shape[0] if args.record else 0
    out = np.zeros((args.configs, n_t, N_OUTPUTS))
    fb = np.zeros((args.configs, n_t, N_OUT))
    metrics = np.zeros((args.configs, N_METRICS))

    t0 = time.perf_counter()
    run_closed_loop(P[:1], PP, plant.initial_state(), u[:2], out[:1, :0], fb[:1, :0], metrics[:1])
    print(f"compile/load: {time.perf_counter() - t0:.2f} s")
    best = best_cpu = float("inf")
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        c0 = time.process_time()
        run_closed_loop(P, PP, plant.initial_state(), u, out, fb, metrics)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    frames = args.configs * u.shape[0]
    print(f"configs={args.configs} frames={u.shape[0]} wall_s={best:.4f} cpu_s={best_cpu:.4f}")
    print(f"config_frames_per_cpu_s={frames / best_cpu:.4g}")
    print(f"config_frames_per_s={frames / best:.4g}")


if __name__ == "__main__":
    main()
