"""A full 120 s fc1 flight against bare JSBSim stepping of the same aircraft.

The flight is everything `flightsim fly fc1` does after start-up: receiver and
tanker, scripted pilot, cueing core and plant at 60 Hz, and the MCAP recording
(its writer process included: from its fork to the file committed on disk). The
same flight without the recording is timed too, to split the cost, and the
CPU time of its helper processes per round (the recording's writer and the
tanker's process, which run on the machine's other core) is reported.
The bare run steps a trimmed f18 for the same simulated time (14,400 steps at
120 Hz) with nothing else. All three run in this process, alternately, after
one untimed round (first-use costs: page faults, the first fork), best of
--repeat; the ratio is what the speed target bounds (<= 2.0), and the flight's
own speed against real time is reported too (target >= 100x). The machine's
load average is printed with the figures: on a shared machine the helper
processes compete for a core, which the ratio then shows.

    python bench/fly_speed.py [--repeat 5]

Last line: fly_over_bare_jsbsim=<ratio>
"""

from __future__ import annotations

import argparse
import gc
import multiprocessing
import os
import resource
import tempfile
import time
from pathlib import Path

from cueing.presets import load_config
from flightsim.aero.fdm import FDM
from flightsim.fly.loop import Flight
from flightsim.fly.record import fly_recorded
from flightsim.fly.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    sc = load_scenario("fc1")
    steps = int(round(sc.duration_s * sc.rates.fdm_hz))
    fly_s, bare_s, norec_s = [], [], []
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.repeat + 1):          # round 0 untimed
            flight = Flight(sc, [load_config(sc.cueing.config)])
            t0 = time.perf_counter()
            fly_recorded(flight, [Path(tmp) / "fc1.mcap"])
            fly_s.append(time.perf_counter() - t0)
            flight = Flight(sc, [load_config(sc.cueing.config)])
            t0 = time.perf_counter()
            flight.run()
            norec_s.append(time.perf_counter() - t0)
            f = FDM(sc.receiver.aircraft, sc.rates.fdm_hz)
            f.trim(sc.receiver.ktas, sc.receiver.alt_ft, lat_deg=sc.lat_deg)
            run = f.exec.run
            t0 = time.perf_counter()
            for _ in range(steps):
                run()
            bare_s.append(time.perf_counter() - t0)
            if i == 0:
                fly_s, norec_s, bare_s = [], [], []
    while multiprocessing.active_children():      # the writers, reaped (they exit after their reply)
        time.sleep(0.01)
    del flight
    gc.collect()
    Flight(sc, [load_config(sc.cueing.config)])   # reaps the last tanker process (its own is never started)
    gc.collect()
    now = resource.getrusage(resource.RUSAGE_CHILDREN)
    helpers_s = (now.ru_utime + now.ru_stime - children.ru_utime - children.ru_stime) / (a.repeat + 1)
    fly, bare = min(fly_s), min(bare_s)
    print(f"flight {fly * 1e3:.1f} ms for {sc.duration_s:g} s ({sc.duration_s / fly:.0f}x real time), "
          f"{min(norec_s) * 1e3:.1f} ms without the recording; "
          f"bare JSBSim {bare * 1e3:.1f} ms for {steps} steps ({bare / steps * 1e6:.2f} us/step); "
          f"helper processes CPU {helpers_s * 1e3:.0f} ms a round (one writer, two tankers); "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"fly_over_bare_jsbsim={fly / bare:.3f}")


if __name__ == "__main__":
    main()
