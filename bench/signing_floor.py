"""What keeping the signing floor costs: one durable write, and the main thread's steps around one.

A floor write (``FloorFile.write``: a temporary file written and fsync'd, renamed over the floor,
the folder fsync'd) is timed ``--writes`` times in a temporary folder beside ``--dir``. Then the main
thread repeats a ~30 us numpy step for ``--seconds`` while the writer thread (``FloorFile.put``)
writes every 0.25 s (ten times as often as a live session renews it), and the steps that start
within 30 ms of a put are compared with the others: median, 99th and 99.9th percentile, largest.

    python bench/signing_floor.py
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from flightsim.mavlink.link import FloorFile  # noqa: E402

PUT_EVERY_S = 0.25
NEAR_S = 0.03


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default=tempfile.gettempdir(), help="where the floor file is written (its disk)")
    ap.add_argument("--writes", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=12.0)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=a.dir) as d:
        ff = FloorFile(str(Path(d) / "k.key.base-floor"))
        ms = []
        for i in range(a.writes):
            t0 = time.perf_counter()
            ff.write(i)
            ms.append((time.perf_counter() - t0) * 1e3)
        print(f"floor write: median {np.median(ms):.1f} ms, largest {max(ms):.1f} ms ({a.writes} writes in {a.dir})")
        x = np.zeros(64)
        near, far = [], []
        t_put = -1.0
        end = time.perf_counter() + a.seconds
        next_put = time.perf_counter() + PUT_EVERY_S
        while (t := time.perf_counter()) < end:
            if t >= next_put:
                ff.put(int(t * 1e5))
                t_put, next_put = t, t + PUT_EVERY_S
            t0 = time.perf_counter()
            for _ in range(40):
                x += 1.0
            (near if t0 - t_put < NEAR_S else far).append((time.perf_counter() - t0) * 1e6)
        ff.close(0)
    for name, us in ((f"steps within {NEAR_S * 1e3:g} ms of a put", near), ("other steps", far)):
        us = np.array(us)
        print(f"{name}: {len(us)} steps, median {np.median(us):.0f} us, p99 {np.percentile(us, 99):.0f} us, "
              f"p99.9 {np.percentile(us, 99.9):.0f} us, largest {us.max():.0f} us")


if __name__ == "__main__":
    main()
