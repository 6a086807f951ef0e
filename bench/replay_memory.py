"""Peak memory of a streamed replay of a 10-hour history (issue 6, item 6: under 400 MB).

Writes a 10-hour 60 Hz history (2.16 M frames, about 114 MB of CSV: level
flight plus sum-of-sines formation corrections on a_z, a roll-rate sine and
a q-bar sweep) into a temporary folder, runs ``flightsim replay HISTORY --out
OUT.csv --quiet`` on it in a subprocess, reads that child's peak resident set
size (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``, the largest of the
children waited for: here the one replay), removes the folder and prints
``peak_rss_mb_10h=<MB>`` on its last line.

    python bench/replay_memory.py [--hours 10] [--keep]
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cueing.constants import G_FPS2
from maneuvers.frames import FrameTable
from maneuvers.io import FrameWriter

RATE_HZ = 60.0
CHUNK = 360_000  # frames generated and written at a time, so this script stays small too


def write_history(path: Path, hours: float) -> int:
    n = int(round(hours * 3600.0 * RATE_HZ))
    names = ("t_s", "ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")
    with FrameWriter(path, names) as w:
        for k0 in range(0, n, CHUNK):
            t = np.arange(k0, min(k0 + CHUNK, n)) / RATE_HZ
            az = -G_FPS2 + 3.0 * np.sin(2 * np.pi * 0.11 * t) + 1.5 * np.sin(2 * np.pi * 0.37 * t + 1.0)
            w.write(FrameTable({
                "t_s": t, "ax_fps2": 0.8 * np.sin(2 * np.pi * 0.05 * t), "ay_fps2": 0.5 * np.sin(2 * np.pi * 0.2 * t),
                "az_fps2": az, "p_dps": 10.0 * np.sin(2 * np.pi * 0.1 * t),
                "qbar_psf": 134.0 + 138.5 * (1.0 - np.cos(2 * np.pi * t / 3600.0)),
            }))
    return n


def flightsim_command() -> list[str]:
    script = Path(sys.executable).with_name("flightsim")
    return [str(script)] if script.exists() else [sys.executable, "-m", "flightsim.cli"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=10.0)
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder (its path is printed)")
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="flightsim-bench-"))
    try:
        hist, out = folder / "long.csv", folder / "out.csv"
        t0 = time.perf_counter()
        n = write_history(hist, args.hours)
        print(f"history: {n} frames, {hist.stat().st_size / 1e6:.0f} MB, written in {time.perf_counter() - t0:.0f} s")
        t0 = time.perf_counter()
        proc = subprocess.run([*flightsim_command(), "replay", str(hist), "--out", str(out), "--quiet"],
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            print(proc.stdout + proc.stderr, file=sys.stderr)
            return 1
        rows = sum(1 for _ in open(out, "rb")) - 1
        if rows != n:
            print(f"output has {rows} rows, expected {n}", file=sys.stderr)
            return 1
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0  # Linux: KiB
        print(f"replay: {wall:.0f} s, output {out.stat().st_size / 1e6:.0f} MB, {rows} rows")
        print(f"peak_rss_mb_{args.hours:g}h={peak_mb:.0f}")
    finally:
        if args.keep:
            print(f"kept {folder}", file=sys.stderr)
        else:
            shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
