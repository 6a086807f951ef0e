"""``flightsim calibrate``: a game controller's axes, rest values, travel, dead bands and inversion,
from a person moving it on cue, written as the settings ``fly --pilot stick`` reads."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

STEPS = (("rest", "Let go of the stick and leave the throttle where it is"),
         ("pitch", "Move the stick fully forward and back, a few times"),
         ("pitch_fwd", "Hold the stick fully forward"),
         ("roll", "Move the stick fully left and right, a few times"),
         ("roll_right", "Hold the stick fully right"),
         ("throttle", "Move the throttle through its whole travel (no throttle: leave it)"),
         ("throttle_full", "Hold the throttle at full"))
SAMPLE_HZ = 50.0


def calibrate_cmd(
    out: Annotated[Optional[Path], typer.Option(
        "--out", "-o", help="Settings file to write. [default: ~/.config/flightsim/stick.toml]")] = None,
    device: Annotated[int, typer.Option(help="The controller's index, as pygame counts them.")] = 0,
    seconds: Annotated[float, typer.Option(help="Length of each step.")] = 3.0,
) -> None:
    """Calibrate a game controller for 'flightsim fly --pilot stick'."""
    import numpy as np

    from flightsim.cli.common import check_output
    from flightsim.pilot.calibrate import calibrate_from
    from flightsim.pilot.devices import default_config_path, open_joystick, pygame_module, stick_config_toml

    if not 0.5 <= seconds <= 30:
        raise FlightsimError(f"--seconds: must be from 0.5 to 30 s, got {seconds:g}")
    out = out if out is not None else default_config_path()
    if out == default_config_path():
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FlightsimError(f"--out {out}: cannot make its folder: {exc.strerror or exc}") from None
    check_output(out, "--out")
    pg = pygame_module()
    pg.display.init()                           # SDL's events, for the axes' updates
    try:
        _, name, js = open_joystick(device)
        n_axes = js.get_numaxes()
        typer.echo(f"calibrating {name} ({n_axes} axes); each step lasts {seconds:g} s")
        samples = {}
        for phase, say in STEPS:
            typer.echo(f"{say} ...")
            time.sleep(1.0)                      # a moment to get there
            rows = []
            t_end = time.monotonic() + seconds
            while time.monotonic() < t_end:
                pg.event.pump()
                rows.append([js.get_axis(i) for i in range(n_axes)])
                time.sleep(1.0 / SAMPLE_HZ)
            samples[phase] = np.array(rows, dtype=float).reshape(-1, n_axes)
        cfg = calibrate_from(samples, device)
    finally:
        pg.quit()
    from maneuvers.atomic import AtomicFile

    with AtomicFile(out) as f:
        f.write(stick_config_toml(cfg).encode())
    typer.echo(f"pitch axis {cfg.pitch.axis}, roll axis {cfg.roll.axis}, throttle axis "
               f"{cfg.throttle.axis if cfg.throttle.axis >= 0 else 'none (keys)'}; wrote {out}")


def register(app: typer.Typer) -> None:
    app.command("calibrate")(calibrate_cmd)
