"""The cue through a lossy link: fc1 flown on a networked base behind a seeded lossy proxy.

    python bench/platform_loss.py [--seeds 4] [--duration 20] [--loss 0,1,3,5,10]

A ``flightsim platform`` process on loopback (signed), a :class:`flightsim.mavlink.proxy.LossyProxy`
dropping the given per cent of datagrams each way (seed = the flight's), and ``flightsim fly fc1``
through it with frames waiting at most 0.02 s for a sample. Prints per flight the cab/aircraft
a_z correlation (on received samples), the frames without feedback and of those ridden through on
the plant model's prediction, the fault frames; the last line is the correlation at 5 % loss of the
first seed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flightsim.cli import main  # noqa: E402
from flightsim.mavlink.proxy import LossyProxy  # noqa: E402


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly(args: list[str]) -> dict:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["fly", "fc1", "--no-plot", "--json", "--quiet", *args])
    if code != 0:
        raise SystemExit(f"fly {' '.join(args)}: exit {code}")
    return json.loads(buf.getvalue())


def main_() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="4")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--loss", default="0,1,3,5,10", help="per cent each way, comma-separated")
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    losses = [float(x) / 100.0 for x in a.loss.split(",")]
    tmp = Path(tempfile.mkdtemp(prefix="platform-loss-"))
    key = tmp / "base.key"
    main(["platform", "--new-key", str(key)])
    port = free_port()
    base = subprocess.Popen([sys.executable, "-m", "flightsim.cli", "platform", "--listen", f"udpin:127.0.0.1:{port}",
                             "--key-file", str(key), "--quiet"], env={**os.environ, "PYTHONPATH": str(ROOT)})
    figure = None
    try:
        for seed in seeds:
            ref = fly(["--seed", str(seed), "--duration", str(a.duration), "--out", str(tmp / "ref.mcap")])
            print(f"seed {seed}: in-process plant corr_az={ref['cueing'][0]['corr_az']:.3f}", flush=True)
            for loss in losses:
                proxy = LossyProxy(port, seed=seed, loss_up=loss, loss_down=loss)
                try:
                    s = fly(["--seed", str(seed), "--duration", str(a.duration), "--out", str(tmp / "net.mcap"),
                             "--platform", f"udpout:127.0.0.1:{proxy.port}", "--key-file", str(key),
                             "--platform-wait-s", "0.02"])
                finally:
                    proxy.close()
                c, p = s["cueing"][0], s["platform"]
                print(f"seed {seed} loss {100 * loss:4.1f} %: corr_az={c['corr_az']:.3f} "
                      f"frames_without_feedback={p['frames_without_feedback']} predicted={p['frames_predicted']} "
                      f"fault_frames={c['fault_frames']} faults={len(p['faults'])} "
                      f"dropped up/down={proxy.counts['dropped_up']}/{proxy.counts['dropped_down']}", flush=True)
                if figure is None and abs(loss - 0.05) < 1e-9:
                    figure = c["corr_az"]
    finally:
        base.terminate()
        base.wait(20)
    print(f"corr_az_at_5pct_loss={figure:.3f}" if figure is not None else "corr_az_at_5pct_loss=nan")


if __name__ == "__main__":
    main_()
