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
  flightsim platform --new-key base.key
  flightsim platform --listen udpin:127.0.0.1:14600 --key-file base.key
  flightsim fly fc1 --duration 20 --platform udpout:127.0.0.1:14600 --key-file base.key
"""
DEFAULT_LISTEN = "udpin:127.0.0.1:14600"


def platform_cmd(
    listen: Annotated[str, typer.Option(metavar="udpin:HOST:PORT", help="Where the base listens for its client "
                                        "(loopback unless told otherwise).")] = DEFAULT_LISTEN,
    key_file: Annotated[Optional[str], typer.Option(
        metavar="PATH", help="Sign the link with this key (mode 0600; 'flightsim platform --new-key' makes one): "
                             "unsigned, wrongly signed and replayed messages are refused; its signing floor is kept beside it "
                             "in PATH.base-floor (packets signed before a restart stay refused).")] = None,
    new_key: Annotated[Optional[str], typer.Option(
        metavar="PATH", help="Write a new 32-byte key to PATH (mode 0600) and exit.")] = None,
    insecure: Annotated[bool, typer.Option(
        "--insecure", help="Listen on an address other than loopback without a key (anyone who reaches the "
                           "port can command the base until a client owns it).")] = False,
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
    from flightsim.mavlink.link import FloorFile, floor_path, is_loopback, new_key as write_key, read_key, url_parts
    from flightsim.mavlink.platform import check_url

    if new_key is not None:
        write_key(new_key)
        print(f"flightsim platform: wrote a new key to {new_key} (mode 0600); give both sides --key-file {new_key}",
              file=sys.stderr)
        return
    check_url(listen, ("udpin",), "--listen")
    key = read_key(key_file) if key_file is not None else None
    floor = FloorFile(floor_path(key_file, "base")) if key_file is not None else None
    host = url_parts(listen)[1]
    exposed = key is None and not is_loopback(host)
    if exposed and not insecure:
        raise FlightsimError(f"--listen {listen}: not loopback, and no --key-file: anyone on the network could "
                             f"command the base; give --key-file (or --insecure to accept that)")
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

    if exposed:     # said on every start, --quiet or not
        print(f"flightsim platform: warning: --insecure: listening on {host}, not loopback, with no key: any "
              f"program that reaches the port can open a session and move the cab", file=sys.stderr, flush=True)
    server = PlatformServer(listen, cfg, say, key=key, floor=floor)
    say(f"motion base ({cfg.plant.model}, configuration {cfg.name}) listening on {listen}, "
        f"{'signed' if key is not None else 'unsigned'}; {_how_to_stop()}")

    def idle() -> bool:
        last = server.last_message_s
        return (idle_exit_s is not None and last is not None and server.owner is None and not server.fading
                and time.monotonic() - last > idle_exit_s)

    try:
        server.serve(until=idle)
    finally:
        server.close()
        st = server.stats
        say(f"{st['sessions']} sessions, {st['setpoints']} set-points, {st['duplicate_or_late']} duplicate or late, "
            f"{st['frames_extrapolated']} frames extrapolated and {st['frames_held_over']} held over lost "
            f"set-points, {st['fades']} fades to neutral")
        say(f"refused: {server.refused_text()}")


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
