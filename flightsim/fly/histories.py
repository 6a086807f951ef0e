"""The shipped histories (``maneuvers.histories``), recorded by flying the task:
``python -m flightsim.fly.histories`` flies ``flightsim fly fc1`` and ``fc2``
(the shipped scenarios, their seeds 1 and 2) and writes each flight's frame
table of pilot-station channels (``t_s, ax_fps2, ay_fps2, az_fps2, p_dps,
qbar_psf``: what the cueing core receives, 120 s at 60 Hz) as
``maneuvers/histories/fc1.csv`` and ``fc2.csv``; ``--check`` compares instead
of writing (exit 1 if a file differs). The pilot-station channels do not
depend on the cueing configuration (nothing flows back from the motion base to
the aircraft), so the histories are the flights' own.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from maneuvers.frames import INPUT_COLUMNS, FrameTable

SCENARIOS = ("fc1", "fc2")


def fly_history(name: str, interrupts: tuple[type[BaseException], ...] = (KeyboardInterrupt,),
                overrides: dict | None = None) -> FrameTable:
    """Fly scenario ``name`` (shipped or a file) on its defaults (with ``overrides``, as
    ``load_scenario`` takes them, e.g. ``{"seed": 3}``); its pilot-station frame table.

    A flight that stops early is an error; an exception of ``interrupts`` is re-raised."""
    from cueing.presets import load_config
    from flightsim.errors import FlightsimError
    from flightsim.fly.loop import Flight
    from flightsim.fly.scenario import load_scenario

    sc = load_scenario(name, overrides)
    parts = []
    rec = Flight(sc, [load_config(sc.cueing.config, sc.cueing.set)]).run(
        [lambda b: parts.append(np.column_stack([b.t_s, b.station]))], interrupts=interrupts)
    if rec.interrupt is not None:
        raise rec.interrupt
    if rec.stopped:
        raise FlightsimError(f"scenario {name}: the flight stopped: {rec.stopped}")
    data = np.concatenate(parts)
    return FrameTable({c: data[:, i] for i, c in enumerate(INPUT_COLUMNS)})


def main(argv: list[str] | None = None) -> int:
    from maneuvers import histories
    from maneuvers.io import _csv_bytes, write_frames

    ap = argparse.ArgumentParser(prog="python -m flightsim.fly.histories", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="folder (default: the installed maneuvers/histories)")
    ap.add_argument("--check", action="store_true", help="compare with the files instead of writing")
    args = ap.parse_args(argv)
    status = 0
    for name in SCENARIOS:
        target = (args.out / histories.HISTORIES[name]["file"]) if args.out else histories.path(name)
        table = fly_history(name)
        if args.check:
            same = target.is_file() and target.read_bytes() == _csv_bytes(table)
            print(f"{target}: {'identical' if same else 'DIFFERS'}")
            status |= not same
        else:
            write_frames(target, table)
            print(f"wrote {target} ({table.n_frames} frames)")
    return status


if __name__ == "__main__":
    sys.exit(main())
