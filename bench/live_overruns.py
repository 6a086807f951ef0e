"""What --live costs a real-time flight: frame overruns and start-time jitter of fc1 under
--realtime, recorded, with and without the live view, alternately.

With --live a loopback client (``python -m flightsim.live.client``, a process of its own on the
same machine, as a Foxglove beside the pilot would be) subscribes to every channel and the scene
before the flight starts, so every message is encoded and sent. A frame overruns
when it starts more than one frame late (``Flight.run``); the recording is written as ``fly``
writes it (its writer process).

    python bench/live_overruns.py [--duration 60] [--rounds 1]

Last line: overruns_live=<n> overruns_without=<n> frames=<n per flight> (summed over the rounds)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def flight(duration_s: float, live: bool, out: Path) -> dict:
    from cueing.presets import load_config
    from flightsim.fly.loop import Flight
    from flightsim.fly.record import fly_recorded, recording_channels, start_ns
    from flightsim.fly.scenario import load_scenario

    sc = load_scenario("fc1", {"duration_s": duration_s})
    f = Flight(sc, [load_config("final", [])])
    start = start_ns(sc, True)
    observers, view, client = [], None, None
    if live:
        from flightsim.live.server import LiveView

        view = LiveView(f, start, port=0)
        client = subprocess.Popen([sys.executable, "-m", "flightsim.live.client", str(view.port),
                                   str(len(recording_channels()) + 1)], stdout=subprocess.PIPE, text=True)
        assert client.stdout.readline().strip() == "subscribed"
        time.sleep(0.5)                 # the subscription reaches the server
        observers = [view]
    try:
        rec, _ = fly_recorded(f, [out], observers=observers, start=start, realtime=True)
    finally:
        if view is not None:
            view.drain()
            time.sleep(1.0)             # the last block reaches the client
            view.close()
    got = json.loads(client.communicate(timeout=30)[0].strip().splitlines()[-1]) if client else {}
    return {"overruns": rec.overruns, "jitter_ms": rec.jitter_ms, "frames": rec.n,
            "messages": sum(got.values()), "dropped": view.dropped if view else 0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="flight time of each flight (s)")
    ap.add_argument("--rounds", type=int, default=1, help="pairs of flights (without, with)")
    args = ap.parse_args()
    tot = {False: 0, True: 0}
    frames = 0
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for live in (False, True):
                res = flight(args.duration, live, Path(tmp) / f"{r}-{live}.mcap")
                tot[live] += res["overruns"]
                frames = res["frames"]
                print(f"round {r + 1} {'--live ' if live else 'without'}: {res['overruns']} overruns of "
                      f"{res['frames']} frames, start-time jitter {res['jitter_ms']:.3f} ms RMS"
                      + (f", {res['messages']} messages received by the client, {res['dropped']} blocks dropped"
                         if live else "") + f" (load {os.getloadavg()[0]:.2f})", flush=True)
    print(f"overruns_live={tot[True]} overruns_without={tot[False]} frames={frames}")


if __name__ == "__main__":
    main()
