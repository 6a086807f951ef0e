"""What the commands share: the check of each output before any work, the folders a run makes
(removed again when it writes nothing), and the checks of a generated signal against the history
it drives (``flightsim maneuver`` and ``replay --mangen``: no aliasing, a start before the end,
inside the cueing core's input envelope).

Standard library and the project's errors only at the top: ``--help`` stays fast.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from flightsim.errors import FlightsimError


def check_output(path, option: str, folder: bool = False, parents: bool = False) -> None:
    """Refuse, before any work, an output that cannot be written there: a ``FlightsimError`` naming
    ``option`` and the user's ``path``.

    A file (``folder=False``) must not be a folder; a folder must be one if it exists. The folder that
    will take the new entry (the file's own, or the nearest existing one with ``parents``, where missing
    folders are made) must exist and accept a file: tried for real, by creating and removing the
    output's own temporary (:class:`maneuvers.atomic.AtomicFile`), since ``os.access`` passes root
    everywhere, even in /sys, which takes no new file.
    """
    from maneuvers.atomic import AtomicFile

    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise FlightsimError(f"{option} {path}: exists and is not a folder")
    elif path.is_dir():
        raise FlightsimError(f"{option} {path}: is a folder; give a file name")
    entry = path / "flightsim-write-check" if path.is_dir() else path
    while parents and not entry.parent.exists() and entry.parent != entry.parent.parent:
        entry = entry.parent
    if not entry.parent.is_dir():
        raise FlightsimError(f"{option} {path}: folder {entry.parent} does not exist")
    try:
        AtomicFile(entry).discard()
    except OSError as exc:
        raise FlightsimError(f"{option} {path}: folder {entry.parent} is not writable "
                             f"({exc.strerror or exc})") from None


def make_folders(folder: Path) -> list[Path]:
    """Create ``folder`` and missing parents; return those created, deepest first."""
    created = []
    while not folder.exists():
        created.append(folder)
        folder = folder.parent
    for f in reversed(created):
        f.mkdir()
    return created


def remove_if_empty(folders: list[Path]) -> None:
    """Undo :func:`make_folders` where nothing was written (a failed or interrupted run)."""
    for f in folders:
        with contextlib.suppress(OSError):
            f.rmdir()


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
