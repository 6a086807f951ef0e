"""``flightsim import``: a MAVLink flight log (.tlog, dataflash .bin) as a history the replay reads."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

IMPORT_EPILOG = """\b
Examples:
  flightsim import flight.tlog --out flight.csv
  flightsim import 00000042.BIN --out flight.mcap --lever-arm-ft 12.5,0,-2 --rate-hz 50
  flightsim replay flight.csv -c final --out replay.csv
"""


def parse_triple(spec: str, what: str) -> tuple[float, float, float]:
    """``X,Y,Z`` as three finite floats."""
    parts = spec.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise FlightsimError(f"{what} {spec!r}: write three finite numbers X,Y,Z (ft, body axes x fwd, y right, z down)")
    return vals


def import_cmd(
    log: Annotated[Path, typer.Argument(metavar="LOG", help="MAVLink telemetry log (.tlog) or ArduPilot dataflash log (.bin).")],
    out: Annotated[Path, typer.Option("--out", "-o", metavar="HISTORY.csv|.mcap", help="The history to write.")],
    lever_arm_ft: Annotated[str, typer.Option(
        metavar="X,Y,Z", help="Pilot station relative to the IMU, ft, body axes (x fwd, y right, z down).")] = "0,0,0",
    rate_hz: Annotated[float, typer.Option(metavar="R", help="Frame rate of the history.")] = 60.0,
    max_gap_s: Annotated[float, typer.Option(
        metavar="S", help="Longest gap in a stream bridged by linear interpolation (longer ones are an error).")] = 1.0,
    qbar_psf: Annotated[Optional[float], typer.Option(
        metavar="PSF", help="Constant dynamic pressure for a log without airspeed (VFR_HUD / ARSP).")] = None,
    raw_imu_scale: Annotated[str, typer.Option(
        metavar="G,RAD_S", help="RAW_IMU scaling: g per accelerometer count, rad/s per gyro count "
                                "(ArduPilot sends mG and mrad/s).")] = "0.001,0.001",
) -> None:
    """Import a MAVLink log: pilot-station specific force, roll rate and q-bar at an even frame rate."""
    if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= 1000.0):
        raise FlightsimError(f"--rate-hz: must be above 0 and at most 1000, got {rate_hz:g}")
    if not (math.isfinite(max_gap_s) and max_gap_s > 0.0):
        raise FlightsimError(f"--max-gap-s: must be a positive number of seconds, got {max_gap_s:g}")
    if qbar_psf is not None and not (math.isfinite(qbar_psf) and qbar_psf >= 0.0):
        raise FlightsimError(f"--qbar-psf: must be zero or positive, got {qbar_psf:g}")
    arm = parse_triple(lever_arm_ft, "--lever-arm-ft")
    scale = raw_imu_scale.split(",")
    try:
        scale_v = tuple(float(s) for s in scale)
    except ValueError:
        scale_v = ()
    if len(scale_v) != 2 or not all(math.isfinite(s) and s > 0 for s in scale_v):
        raise FlightsimError(f"--raw-imu-scale {raw_imu_scale!r}: write two positive numbers G,RAD_S")
    if out.suffix.lower() not in (".csv", ".mcap"):
        raise FlightsimError(f"--out {out}: a history ends in .csv or .mcap")
    from flightsim.cli.common import check_output

    check_output(out, "--out")

    from flightsim.mavlink import require_pymavlink

    require_pymavlink("flightsim import")
    from flightsim.mavlink.logimport import import_log
    from maneuvers.io import write_frames

    res = import_log(log, rate_hz, arm, max_gap_s, qbar_psf, scale_v)
    write_frames(out, res.table)   # a CSV keeps the columns, an MCAP the import's metadata too
    t = res.table["t_s"]
    n = len(res.repairs)
    typer.echo(f"imported {log}: {res.table.n_frames} frames at {rate_hz:g} Hz ({t[-1]:.2f} s); "
               f"IMU {res.sources['imu']}; q-bar from {res.sources['qbar']}; "
               + (f"{n} kind{'s' if n > 1 else ''} of repair:" if n else "no repairs"))
    for r in res.repairs:
        typer.echo(f"  {r}")
    typer.echo(f"wrote {out}")


def register(app: typer.Typer) -> None:
    app.command("import", epilog=IMPORT_EPILOG)(import_cmd)
