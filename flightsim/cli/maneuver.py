"""``flightsim maneuver``: write a MANGEN history (level flight + one generated signal).

The written history must be one the cueing core accepts: every sample of the
driven channel, and its change from one frame to the next, inside the input
envelope of ``cueing.constants`` (the bounds past which the core holds an input
as implausible), no content at or above the frames' Nyquist frequency, and the
signal must start before the history ends. ``replay --mangen`` makes the same
checks (:func:`flightsim.cli.common.check_overrides`), against its configurations' ``safety`` bounds.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
from typer.core import TyperCommand

from flightsim.cli.common import InputEnvelope, check_nyquist, check_start
from flightsim.errors import FlightsimError

KIND_NAMES = "sine, step, doublet, ramp, chirp, sum_of_sines, pulse, time_history"  # maneuvers.generators.KINDS


def _epilog() -> str:
    from maneuvers.generators import describe_kinds

    # "\b" keeps click from re-wrapping the paragraph that follows
    lines = ["\b", "Kinds and their parameters (name=default; no default = required):"]
    lines += [f"  {line}" for line in describe_kinds()]
    lines += ["", "\b", "Examples:",
              "  flightsim maneuver chirp -p amplitude=3 -p f0_hz=0.1 -p f1_hz=2 -p duration_s=50 --duration-s 60 --out chirp.mcap",
              "  flightsim maneuver sum_of_sines -p amplitudes=2,1 -p freqs_hz=0.2,0.9 --out sos.csv",
              "  flightsim maneuver step -p amplitude=50 -p start_s=5 --channel qbar_psf --out qbar_step.csv"]
    return "\n".join(lines)


class _KindsEpilog(TyperCommand):
    """The kinds table is built from the generators (numpy) only when this command's help is shown."""

    @property
    def epilog(self) -> str:
        return _epilog()

    @epilog.setter
    def epilog(self, value) -> None:
        pass


def _params(items: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise FlightsimError(f"--param {item!r}: write it as NAME=VALUE, e.g. --param amplitude=3")
        if name in out:
            raise FlightsimError(f"--param {name} given twice")
        out[name] = value
    return out


def build(kind: str, params: dict[str, str], duration_s: float, rate_hz: float, channel: str,
          mode: str, qbar_psf: float):
    """Level flight of ``duration_s`` at ``rate_hz`` with the maneuver applied to ``channel``."""
    from maneuvers.frames import level_flight
    from maneuvers.generators import Override, apply_overrides, parse_signal

    if mode not in ("replace", "add"):
        raise FlightsimError(f"--mode must be 'replace' or 'add', got {mode!r}")
    signal = parse_signal(kind, params)
    base = level_flight(duration_s, rate_hz, qbar_psf)
    check_nyquist(signal, rate_hz, "-p ")
    check_start(signal, float(base["t_s"][-1]), "-p ", f"--duration-s {duration_s:g}")
    table = apply_overrides(base, [Override(channel, signal, mode)])
    env = InputEnvelope.on(channel)
    if env is not None:
        env.check(table["t_s"], table[channel], kind)
    table.metadata["maneuver"] = {
        "kind": kind, "params": json.dumps(params), "channel": channel, "mode": mode,
        "duration_s": repr(float(duration_s)), "rate_hz": repr(float(rate_hz)), "qbar_psf": repr(float(qbar_psf)),
    }
    return table


def register(app: typer.Typer) -> None:
    """Add ``maneuver`` to the app."""

    @app.command("maneuver", cls=_KindsEpilog)
    def maneuver_cmd(
        kind: str = typer.Argument(..., metavar="KIND", help=f"one of: {KIND_NAMES}"),
        param: Optional[list[str]] = typer.Option(None, "--param", "-p", metavar="NAME=VALUE",
                                                  help="generator parameter (repeat); lists comma-separated"),
        duration_s: float = typer.Option(60.0, "--duration-s", metavar="S", help="length of the history, s"),
        rate_hz: float = typer.Option(60.0, "--rate-hz", metavar="HZ", help="frame rate, Hz"),
        channel: str = typer.Option("az_fps2", "--channel", metavar="COLUMN", help="column the maneuver drives"),
        mode: str = typer.Option("add", "--mode", metavar="add|replace", help="'add' to level flight, or 'replace' the column"),
        qbar_psf: float = typer.Option(134.0, "--qbar-psf", metavar="PSF", help="dynamic pressure of the level-flight base, psf"),
        out: Path = typer.Option(..., "--out", metavar="PATH", help="output file, .csv or .mcap"),
    ) -> None:
        """Write a maneuver history: trimmed level flight plus a generated signal on one channel.

        The base is level flight (ax = ay = p = 0, az = -32.174 ft/s^2, constant qbar);
        the signal is added to (or replaces) CHANNEL, MANGEN-style. Every sample of
        CHANNEL must stay inside the cueing core's input envelope.
        """
        from flightsim.cli.common import check_output
        from maneuvers.io import write_frames

        if out.suffix.lower() not in (".csv", ".mcap"):
            raise FlightsimError(f"--out {out}: a history is written as CSV or MCAP; use .csv or .mcap")
        check_output(out, "--out")
        table = build(kind, _params(param or []), duration_s, rate_hz, channel, mode, qbar_psf)
        write_frames(out, table)
        verb = "added to" if mode == "add" else "replacing"
        print(f"wrote {out}: {table.n_frames} frames at {rate_hz:g} Hz, {kind} {verb} {channel}")
