"""MANGEN signal generators and overrides (thesis Section 5.4.1).

CASTLE's maneuver generator overwrites a variable of the simulation with a
sine, a step or a recorded time history; here every generator is a frozen,
validated dataclass called on a time array, and an :class:`Override` either
replaces a frame-table column with the signal or adds the signal to it.

With ``tau = t - start_s``, every generator is zero before its start
(``tau < 0``) except :class:`TimeHistory`, which holds its first value.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from maneuvers.errors import ManeuverError
from maneuvers.frames import FrameTable
from maneuvers.io import read_history

TWO_PI = 2.0 * math.pi


class Signal:
    """Base of the generators: ``signal(t_s) -> float64 array`` of the same shape."""

    def __call__(self, t_s) -> np.ndarray:
        t = np.asarray(t_s, dtype=np.float64)
        return np.asarray(self._eval(t), dtype=np.float64)

    def _eval(self, t: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def top_frequency(self) -> tuple[str, float] | None:
        """(parameter, Hz) of the highest frequency a periodic kind reaches (sine, chirp, sum of sines),
        for the sampling check against the frame rate's Nyquist frequency; None for the others."""
        return None

    def _fail(self, message: str):
        raise ManeuverError(type(self).__name__, message)

    def _finite(self, *names: str) -> None:
        for name in names:
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value):
                self._fail(f"{name} must be a finite number, got {value!r}")

    def _positive(self, *names: str) -> None:
        self._finite(*names)
        for name in names:
            if getattr(self, name) <= 0:
                self._fail(f"{name} must be positive, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Sine(Signal):
    """y = offset + A sin(2 pi f tau + phase_deg pi/180) for tau = t - start_s >= 0, else 0.

    Peaks ``offset + A`` at ``tau = (1/4 - phase_deg/360) / f`` (mod 1/f).
    """

    amplitude: float
    freq_hz: float
    phase_deg: float = 0.0
    offset: float = 0.0
    start_s: float = 0.0

    def __post_init__(self):
        self._finite("amplitude", "phase_deg", "offset", "start_s")
        self._positive("freq_hz")

    def _eval(self, t):
        tau = t - self.start_s
        y = self.offset + self.amplitude * np.sin(TWO_PI * self.freq_hz * tau + math.radians(self.phase_deg))
        return np.where(tau >= 0, y, 0.0)

    def top_frequency(self):
        return "freq_hz", float(self.freq_hz)


@dataclass(frozen=True)
class Step(Signal):
    """y = A for t >= start_s, else 0 (a Heaviside step A H(t - start_s), H(0) = 1)."""

    amplitude: float
    start_s: float = 0.0

    def __post_init__(self):
        self._finite("amplitude", "start_s")

    def _eval(self, t):
        return np.where(t >= self.start_s, float(self.amplitude), 0.0)


@dataclass(frozen=True)
class Doublet(Signal):
    """y = +A for 0 <= tau < w, -A for w <= tau < 2w, else 0 (tau = t - start_s, w = width_s).

    Zero area: the integral over the doublet is A w - A w = 0.
    """

    amplitude: float
    width_s: float
    start_s: float = 0.0

    def __post_init__(self):
        self._finite("amplitude", "start_s")
        self._positive("width_s")

    def _eval(self, t):
        tau = t - self.start_s
        a = float(self.amplitude)
        return np.where((tau >= 0) & (tau < self.width_s), a,
                        np.where((tau >= self.width_s) & (tau < 2 * self.width_s), -a, 0.0))


@dataclass(frozen=True)
class Ramp(Signal):
    """y = r (min(t, end_s) - start_s) for t >= start_s, else 0: slope r, held after end_s."""

    rate_per_s: float
    start_s: float = 0.0
    end_s: float = math.inf

    def __post_init__(self):
        self._finite("rate_per_s", "start_s")
        if not _is_real(self.end_s) or math.isnan(self.end_s):
            self._fail(f"end_s must be a number or inf, got {self.end_s!r}")
        if self.end_s <= self.start_s:
            self._fail(f"end_s ({self.end_s!r}) must be after start_s ({self.start_s!r})")

    def _eval(self, t):
        return self.rate_per_s * (np.clip(t, self.start_s, self.end_s) - self.start_s)


@dataclass(frozen=True)
class Chirp(Signal):
    """y = A sin(phi(tau)) for 0 <= tau = t - start_s <= T (T = duration_s), else 0.

    The phase is the integral of the instantaneous frequency f(tau), phi(0) = 0:

    - linear:      f = f0 + (f1 - f0) tau / T,   phi = 2 pi (f0 tau + (f1 - f0) tau^2 / (2 T))
    - logarithmic: f = f0 k^(tau / T), k = f1/f0, phi = 2 pi f0 T (k^(tau / T) - 1) / ln k

    so f(0) = f0 and f(T) = f1.  The sweep goes up (f0 < f1); the logarithmic
    sweep needs f0 > 0.
    """

    amplitude: float
    f0_hz: float
    f1_hz: float
    duration_s: float
    start_s: float = 0.0
    method: str = "linear"

    def __post_init__(self):
        self._finite("amplitude", "f0_hz", "f1_hz", "start_s")
        self._positive("duration_s", "f1_hz")
        if self.method not in ("linear", "logarithmic"):
            self._fail(f"method must be 'linear' or 'logarithmic', got {self.method!r}")
        if self.f0_hz < 0 or (self.method == "logarithmic" and self.f0_hz == 0):
            need = "positive" if self.method == "logarithmic" else "zero or positive"
            self._fail(f"f0_hz must be {need} for a {self.method} sweep, got {self.f0_hz!r}")
        if self.f0_hz >= self.f1_hz:
            self._fail(f"f0_hz ({self.f0_hz!r}) must be below f1_hz ({self.f1_hz!r}); the sweep goes up")

    def phase(self, tau) -> np.ndarray:
        """phi(tau) in radians (formula in the class docstring), for any tau."""
        tau = np.asarray(tau, dtype=np.float64)
        f0, f1, big_t = self.f0_hz, self.f1_hz, self.duration_s
        if self.method == "linear":
            return TWO_PI * (f0 * tau + (f1 - f0) * tau**2 / (2.0 * big_t))
        k = f1 / f0
        return TWO_PI * f0 * big_t * np.expm1(tau / big_t * math.log(k)) / math.log(k)

    def _eval(self, t):
        tau = t - self.start_s
        return np.where((tau >= 0) & (tau <= self.duration_s), self.amplitude * np.sin(self.phase(tau)), 0.0)

    def top_frequency(self):
        return "f1_hz", float(self.f1_hz)


@dataclass(frozen=True)
class SumOfSines(Signal):
    """y = sum_i A_i sin(2 pi f_i tau + phase_i pi/180) for tau = t - start_s >= 0, else 0.

    ``phases_deg`` empty (the default) means all phases zero, so y starts at 0.
    """

    amplitudes: Sequence[float]
    freqs_hz: Sequence[float]
    phases_deg: Sequence[float] = ()
    start_s: float = 0.0

    def __post_init__(self):
        amps = _floats(self, "amplitudes", self.amplitudes)
        freqs = _floats(self, "freqs_hz", self.freqs_hz)
        phases = _floats(self, "phases_deg", self.phases_deg)
        if not amps:
            self._fail("needs at least one component")
        if len(freqs) != len(amps) or (phases and len(phases) != len(amps)):
            self._fail(f"amplitudes, freqs_hz and phases_deg must have equal lengths, "
                       f"got {len(amps)}, {len(freqs)} and {len(phases) if phases else 'none'}")
        phases = phases or (0.0,) * len(amps)
        if any(f <= 0 for f in freqs):
            self._fail(f"every frequency must be positive, got {freqs}")
        for name, value in (("amplitudes", amps), ("freqs_hz", freqs), ("phases_deg", phases)):
            object.__setattr__(self, name, value)
        self._finite("start_s")

    def _eval(self, t):
        tau = t - self.start_s
        y = np.zeros_like(tau)
        for a, f, ph in zip(self.amplitudes, self.freqs_hz, self.phases_deg):
            y = y + a * np.sin(TWO_PI * f * tau + math.radians(ph))
        return np.where(tau >= 0, y, 0.0)

    def top_frequency(self):
        return "freqs_hz", max(self.freqs_hz)


@dataclass(frozen=True)
class Pulse(Signal):
    """Raised-cosine pulse: y = A (1 - cos(2 pi tau / w)) / 2 for 0 <= tau <= w, else 0.

    Smooth (zero slope at both ends), peak A at tau = w/2, area A w / 2.
    A pilot's pull-up or push-over is about one pulse.
    """

    amplitude: float
    width_s: float
    start_s: float = 0.0

    def __post_init__(self):
        self._finite("amplitude", "start_s")
        self._positive("width_s")

    def _eval(self, t):
        tau = t - self.start_s
        y = 0.5 * self.amplitude * (1.0 - np.cos(TWO_PI * tau / self.width_s))
        return np.where((tau >= 0) & (tau <= self.width_s), y, 0.0)


@dataclass(frozen=True, eq=False)
class TimeHistory(Signal):
    """A recorded signal: y(t) linearly interpolated between samples (t_i, v_i).

    y = v_i + (v_{i+1} - v_i) (t - t_i) / (t_{i+1} - t_i) for t_i <= t <= t_{i+1};
    y = v_0 before t_0 and v_last after t_last (end values held).
    """

    t_s: np.ndarray = field(repr=False)
    values: np.ndarray = field(repr=False)

    def __post_init__(self):
        t = np.array(self.t_s, dtype=np.float64)
        v = np.array(self.values, dtype=np.float64)
        if t.ndim != 1 or v.ndim != 1 or t.size != v.size:
            self._fail(f"t_s and values must be 1-D of equal length, got shapes {t.shape} and {v.shape}")
        if t.size < 2:
            self._fail("needs at least two samples")
        if not (np.isfinite(t).all() and np.isfinite(v).all()):
            self._fail("t_s and values must be finite")
        if np.any(np.diff(t) <= 0):
            i = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
            self._fail(f"t_s must strictly increase; sample {i + 1} (t = {t[i]!r}) is not after the previous one")
        t.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "values", v)

    @classmethod
    def from_table(cls, table: FrameTable, column: str) -> TimeHistory:
        """The column ``column`` of a frame table against its ``t_s``."""
        if not table.has(column):
            raise ManeuverError("TimeHistory", f"no column '{column}'; the table has: {', '.join(table.names)}")
        return cls(table["t_s"], table[column])

    def _eval(self, t):
        return np.interp(t, self.t_s, self.values)

    def __repr__(self):
        return f"TimeHistory({self.t_s.size} samples, t_s {self.t_s[0]!r} .. {self.t_s[-1]!r})"


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _floats(sig: Signal, name: str, values) -> tuple[float, ...]:
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        sig._fail(f"{name} must be a list of numbers, got {values!r}")
    out = []
    for v in values:
        if not _is_real(v) or not math.isfinite(v):
            sig._fail(f"{name} must hold finite numbers, got {v!r}")
        out.append(float(v))
    return tuple(out)


@dataclass(frozen=True)
class Override:
    """MANGEN's "overwrite a variable": ``replace`` sets ``channel`` to signal(t_s); ``add`` adds it."""

    channel: str
    signal: Signal
    mode: str = "replace"

    def __post_init__(self):
        if self.mode not in ("replace", "add"):
            raise ManeuverError("Override", f"mode must be 'replace' or 'add', got {self.mode!r}")
        if not isinstance(self.signal, Signal):
            raise ManeuverError("Override", f"signal must be a generator (Sine, Step, ...), got {self.signal!r}")
        if self.channel == "t_s":
            raise ManeuverError("Override", "t_s is the frame time and cannot be overridden")


def apply_overrides(table: FrameTable, overrides: Iterable[Override]) -> FrameTable:
    """A new table with each override applied in order (later ones see earlier ones' results)."""
    cols: dict[str, np.ndarray] = {}
    t = table["t_s"]
    for ov in overrides:
        if not table.has(ov.channel):
            raise ManeuverError("Override", f"unknown channel '{ov.channel}'; the table has: "
                                            f"{', '.join(n for n in table.names if n != 't_s')}")
        y = ov.signal(t)
        base = cols.get(ov.channel, table[ov.channel])
        cols[ov.channel] = y if ov.mode == "replace" else base + y
        if not np.isfinite(cols[ov.channel]).all():
            raise ManeuverError("Override", f"{type(ov.signal).__name__} on '{ov.channel}' produced non-finite values")
    return table.with_columns(cols) if cols else table.select(table.names)


KINDS: dict[str, type[Signal]] = {
    "sine": Sine,
    "step": Step,
    "doublet": Doublet,
    "ramp": Ramp,
    "chirp": Chirp,
    "sum_of_sines": SumOfSines,
    "pulse": Pulse,
    "time_history": TimeHistory,
}
"""Specification names of the generators, as the CLI spells them."""

REQUIRED = dataclasses.MISSING
"""Marks a parameter without default in :func:`kind_params`."""

_HISTORY_PARAMS = {"file": REQUIRED, "column": "az_fps2"}


def kind_params(kind: str) -> dict[str, object]:
    """Parameter names of ``kind`` mapped to their defaults (:data:`REQUIRED` if none)."""
    cls = _kind_class(kind)
    if cls is TimeHistory:
        return dict(_HISTORY_PARAMS)
    return {f.name: f.default for f in dataclasses.fields(cls)}


def describe_kinds() -> list[str]:
    """One line per kind: ``name: param, param=default, ...`` (for help texts)."""
    lines = []
    for kind in KINDS:
        params = ", ".join(n if d is REQUIRED else f"{n}={_fmt(d)}" for n, d in kind_params(kind).items())
        lines.append(f"{kind}: {params}")
    return lines


def _fmt(value) -> str:
    if isinstance(value, tuple):
        return ",".join(map(repr, value)) or "0"
    return repr(value) if isinstance(value, float) else str(value)


def parse_signal(kind: str, params: Mapping[str, object]) -> Signal:
    """Build a generator from a kind name and text (or number) parameters.

    ``parse_signal("chirp", {"amplitude": "3", "f0_hz": "0.1", "f1_hz": "2", "duration_s": "20"})``.
    Kind names are those of :data:`KINDS` (``-`` may stand for ``_``, any case).
    List parameters (``sum_of_sines``) are comma-separated: ``"0.1,0.5,1.2"``.
    ``time_history`` takes ``file`` (a .csv or .mcap frame table) and ``column``
    (default ``az_fps2``).  Raises :class:`ManeuverError` for an unknown kind,
    an unknown, missing or non-numeric parameter, or an invalid value.
    """
    cls = _kind_class(kind)
    name = kind.strip().lower().replace("-", "_")
    allowed = kind_params(name)
    unknown = [k for k in params if k not in allowed]
    if unknown:
        raise ManeuverError(name, f"unknown parameter{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
                                  f"{name} takes: {', '.join(allowed)}")
    missing = [k for k, d in allowed.items() if d is REQUIRED and k not in params]
    if missing:
        raise ManeuverError(name, f"missing parameter{'s' if len(missing) > 1 else ''} {', '.join(missing)}; "
                                  f"{name} takes: {', '.join(allowed)}")
    if cls is TimeHistory:
        column = str(params.get("column", _HISTORY_PARAMS["column"]))
        return TimeHistory.from_table(read_history(str(params["file"]), require=("t_s", column)), column)
    hints = {f.name: f.type for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in params.items():
        hint = str(hints[key])
        if hint == "str":
            kwargs[key] = str(value).strip()
        elif hint.startswith("Sequence"):
            items = value.split(",") if isinstance(value, str) else list(value)
            kwargs[key] = tuple(_number(name, key, v) for v in items)
        else:
            kwargs[key] = _number(name, key, value)
    return cls(**kwargs)


def _kind_class(kind: str) -> type[Signal]:
    key = str(kind).strip().lower().replace("-", "_")
    if key not in KINDS:
        raise ManeuverError("maneuver", f"unknown kind '{kind}'; known kinds: {', '.join(KINDS)}")
    return KINDS[key]


def _number(kind: str, key: str, value) -> float:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    try:
        return float(str(value).strip())
    except ValueError:
        raise ManeuverError(kind, f"{key}={value!r} is not a number") from None


__all__ = [
    "Signal", "Sine", "Step", "Doublet", "Ramp", "Chirp", "SumOfSines", "Pulse", "TimeHistory",
    "Override", "apply_overrides", "KINDS", "REQUIRED", "kind_params", "describe_kinds", "parse_signal",
]
