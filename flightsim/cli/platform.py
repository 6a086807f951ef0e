"""``flightsim platform``: a plant model as a separate process, a motion base on a MAVLink link."""

from __future__ import annotations

import os
import signal
import sys
import time
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

PLATFORM_EPILOG = """\b
Examples:
  flightsim platform --listen udpin:127.0.0.1:14600
  flightsim fly fc1 --duration 20 --platform udpout:127.0.0.1:14600
"""


def platform_cmd(
    listen: Annotated[str, typer.Option(metavar="udpin:HOST:PORT", help="Where the base listens for its client.")],
    config: Annotated[str, typer.Option("--config", "-c", metavar="PRESET|FILE.toml",
                                        help="Configuration whose plant, command scaling and sensor the base has.")] = "final",
    plant: Annotated[Optional[str], typer.Option(metavar="MODEL", help="Plant model: rigid-beam, identified or lti "
                                                      "(default: the configuration's).")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", "-s", metavar="NAME=VALUE",
                                                      help="Override a setting, e.g. plant.sensor.noise_v_rms=0.")] = None,
    seed: Annotated[Optional[int], typer.Option(metavar="N", help="Seed of the sensor noise.")] = None,
    idle_exit_s: Annotated[Optional[float], typer.Option(
        metavar="S", help="Exit (status 0) once a client has come and gone quiet for this long.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No messages on stderr.")] = False,
) -> None:
    """Run a motion-base plant behind MAVLink: attitude set-points in, measured attitude and accelerometer out."""
    from flightsim.mavlink import require_pymavlink

    require_pymavlink("flightsim platform")
    from flightsim.mavlink.platform import check_url

    check_url(listen, ("udpin",), "--listen")
    if seed is not None and seed < 0:
        raise FlightsimError(f"--seed: must be zero or positive, got {seed}")
    if idle_exit_s is not None and not idle_exit_s > 0:
        raise FlightsimError(f"--idle-exit-s: must be positive, got {idle_exit_s:g}")
    from cueing.presets import load_config
    from flightsim.replay import PLANT_CHOICES, with_plant

    if plant is not None and plant not in PLANT_CHOICES[:-1]:
        raise FlightsimError(f"--plant: unknown plant {plant!r} (choose from {', '.join(PLANT_CHOICES[:-1])})")
    cfg = with_plant(load_config(config, set_ or []), plant, seed)
    say = (lambda text: None) if quiet else (lambda text: print(f"flightsim platform: {text}", file=sys.stderr, flush=True))
    from flightsim.mavlink.platform import PlatformServer

    server = PlatformServer(listen, cfg, say)
    say(f"motion base ({cfg.plant.model}, configuration {cfg.name}) listening on {listen}; {_how_to_stop()}")

    def idle() -> bool:
        last = server.last_message_s
        return idle_exit_s is not None and last is not None and time.monotonic() - last > idle_exit_s

    try:
        server.serve(until=idle)
    finally:
        server.close()
        st = server.stats
        say(f"{st['setpoints']} set-points, {st['duplicate_or_late']} duplicate or late, "
            f"{st['frames_held_over']} frames held over lost set-points, {st['refused']} refused")


def _how_to_stop() -> str:
    """How this process stops: Ctrl-C, or (a job started with ``&`` from a script, or under ``nohup``,
    inherits SIGINT ignored, and the CLI keeps that) SIGTERM by its process id."""
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        return "Ctrl-C stops it"
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_IGN:
        return f"it ignores Ctrl-C (started in the background): stop it with kill {os.getpid()}"
    return f"it ignores SIGINT and SIGTERM (as its parent did): stop it with kill -KILL {os.getpid()}"


def register(app: typer.Typer) -> None:
    app.command("platform", epilog=PLATFORM_EPILOG)(platform_cmd)
