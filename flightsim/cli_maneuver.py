"""``flightsim maneuver``: write a MANGEN history (level flight + one generated signal).

The written history must be one the cueing core accepts: every sample of the
driven channel, and its change from one frame to the next, inside the input
envelope of ``cueing.constants`` (the bounds past which the core holds an input
as implausible), no content at or above the frames' Nyquist frequency, and the
signal must start before the history ends. ``replay --mangen`` makes the same
checks (:func:`check_overrides`), against its configurations' ``safety`` bounds.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
from typer.core import TyperCommand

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


class InputEnvelope:
    """The cueing core's input envelope on one channel (``cueing.config.SafetyConfig``, whose defaults are
    ``cueing.constants``): every sample in ``[low, high]`` and every change from one frame to the next at
    most ``jump``; past these the core holds the input as implausible.

    ``check`` takes a history in pieces (the change across two pieces counted); with several
    configurations the bounds are the tightest of theirs.
    """

    UNITS = {"ax_fps2": "ft/s^2", "ay_fps2": "ft/s^2", "az_fps2": "ft/s^2", "p_dps": "deg/s", "qbar_psf": "psf"}

    def __init__(self, channel: str, safeties=None):
        from cueing.config import SafetyConfig

        self.channel = channel
        bounds = [self._bounds(channel, s) for s in (safeties or [SafetyConfig()])]
        self.low, self.high, self.jump = max(b[0] for b in bounds), min(b[1] for b in bounds), min(b[2] for b in bounds)
        self._last = None

    @staticmethod
    def _bounds(channel: str, s) -> tuple[float, float, float]:
        if channel == "p_dps":
            return -s.roll_rate_max_dps, s.roll_rate_max_dps, s.roll_rate_jump_dps
        if channel == "qbar_psf":
            return s.qbar_min_psf, s.qbar_max_psf, s.qbar_jump_psf
        return -s.accel_max_fps2, s.accel_max_fps2, s.accel_jump_fps2

    @classmethod
    def on(cls, channel: str, safeties=None) -> InputEnvelope | None:
        """The envelope of ``channel``, or None for a channel without one."""
        return cls(channel, safeties) if channel in cls.UNITS else None

    def describe(self) -> str:
        from cueing.constants import G_FPS2

        u = self.UNITS[self.channel]
        if self.channel == "qbar_psf":
            span = f"{self.low:g} <= qbar <= {self.high:g} psf"
        else:
            span = f"|{self.channel.split('_')[0]}| <= {self.high:g} {u}" + (
                f" ({self.high / G_FPS2:g} g)" if u == "ft/s^2" else "")
        return f"{span}, change <= {self.jump:g} {u} per frame"

    def check(self, t_s, values, what: str) -> None:
        """A ``FlightsimError`` (``what`` first) at the first sample outside the envelope."""
        import numpy as np

        bad = (values < self.low) | (values > self.high)
        if bad.any():
            k = int(bad.argmax())
            raise FlightsimError(f"{what} on {self.channel} reaches {float(values[k]):g} at t = {float(t_s[k]):g} s, "
                                 f"outside the cueing input envelope ({self.describe()}); lower the amplitude or rate")
        joined = values if self._last is None else np.concatenate(([self._last], values))
        step = np.abs(np.diff(joined))
        if (step > self.jump).any():
            k = int((step > self.jump).argmax())
            k_t = k + 1 if self._last is None else k
            raise FlightsimError(f"{what} on {self.channel} changes by {float(step[k]):g} in one frame at "
                                 f"t = {float(t_s[k_t]):g} s, outside the cueing input envelope "
                                 f"({self.describe()}); lower the amplitude or rate, or raise the frame rate")
        if values.size:
            self._last = float(values[-1])


def check_start(signal, t_end_s: float, what: str, where: str) -> None:
    """Refuse a signal that starts after the history ends (``where`` says where that end comes from)."""
    start = getattr(signal, "start_s", None)
    if start is not None and start > t_end_s:
        raise FlightsimError(f"{what}start_s={start:g}: the signal starts after the history ends at t = {t_end_s:g} s "
                             f"({where}); start it earlier or lengthen the history")


def check_nyquist(signal, rate_hz: float, what: str) -> None:
    """Refuse a signal with content at or above the Nyquist frequency ``rate_hz`` / 2: sampled at the
    frames it would alias to a lower frequency."""
    top = signal.top_frequency()
    if top is not None and top[1] >= 0.5 * rate_hz:
        raise FlightsimError(f"{what}{top[0]}: {top[1]:g} Hz is at or above the Nyquist frequency {0.5 * rate_hz:g} Hz "
                             f"of the {rate_hz:g} Hz frames, so it would alias; lower it or raise the frame rate")


def check_overrides(stream, overrides, specs: list[str], safeties) -> None:
    """The signals of ``--mangen`` (``specs``, parsed as ``overrides``) over ``stream``, before the replay:
    sampled without aliasing, starting before the end, inside the input envelope (``flightsim maneuver``'s checks)."""
    from maneuvers.generators import apply_overrides

    whats = [f"--mangen {spec!r}: " for spec in specs]
    for ov, what in zip(overrides, whats):
        check_nyquist(ov.signal, 1.0 / stream.dt_s, what)
    envelopes = {ov.channel: (InputEnvelope.on(ov.channel, safeties), what) for ov, what in zip(overrides, whats)}
    t_end_s = None
    for chunk in stream.chunks():
        chunk = apply_overrides(chunk, overrides)
        for channel, (env, what) in envelopes.items():
            if env is not None:
                env.check(chunk["t_s"], chunk[channel], what[:-2])
        if chunk.n_frames:
            t_end_s = float(chunk["t_s"][-1])
    for ov, what in zip(overrides, whats):
        check_start(ov.signal, t_end_s, what, f"its last frame, of {stream.n_frames}")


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
        from flightsim.cli import check_output
        from maneuvers.io import write_frames

        if out.suffix.lower() not in (".csv", ".mcap"):
            raise FlightsimError(f"--out {out}: a history is written as CSV or MCAP; use .csv or .mcap")
        check_output(out, "--out")
        table = build(kind, _params(param or []), duration_s, rate_hz, channel, mode, qbar_psf)
        write_frames(out, table)
        verb = "added to" if mode == "add" else "replacing"
        print(f"wrote {out}: {table.n_frames} frames at {rate_hz:g} Hz, {kind} {verb} {channel}")
