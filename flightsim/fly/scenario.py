"""Scenarios as data: the formation task of thesis Section 5.3.2 in a TOML file.

A scenario names the start states of the receiver and the tanker, the
formation point, duration, turbulence, the scripted pilot's parameters, the
seed, the cueing configuration (a preset name or a TOML file, with ``set``
overrides), the plant model, the frame rates and MANGEN overrides on any
cueing input channel. ``fc1`` and ``fc2`` ship with the package; any other
file uses the same fields (missing ones take the defaults below, which are
fc1's). Every field is checked on load: a bad one is a one-line error naming
it and the file.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from cueing.errors import ConfigError
from cueing.typedconfig import from_mapping, merge, read_toml, to_mapping
from flightsim.fly.guidance import PilotParams
from maneuvers.errors import ManeuverError
from maneuvers.generators import parse_signal

BUILTIN = ("fc1", "fc2")
START_UTC = "2000-01-01T12:00:00Z"
"""The default start time of a flight (J2000): its recording's log times are this plus t_s."""


def _positive(obj, section: str, *names: str) -> None:
    for n in names:
        if not getattr(obj, n) > 0:
            raise ConfigError(f"{section}.{n}", f"must be positive, got {getattr(obj, n)!r}")


@dataclass(frozen=True)
class AircraftStart:
    """An aircraft's start: wings level, trimmed, at this airspeed and altitude."""

    aircraft: str = "f18"
    ktas: float = 205.0
    alt_ft: float = 1000.0
    heading_deg: float = 0.0


@dataclass(frozen=True)
class TankerStart:
    """The tanker's start relative to the receiver, and its reference track."""

    aircraft: str = "MD11"
    ktas: float = 205.0
    alt_ft: float = 2000.0
    ahead_ft: float = 2000.0       # along the receiver's heading
    right_ft: float = 0.0
    refuel: bool = True            # in formation the tanker tops the receiver's tanks up to their start contents


@dataclass(frozen=True)
class Formation:
    """The formation point in the tanker's track frame, and when formation counts as lost."""

    aft_ft: float = 100.0
    below_ft: float = 20.0
    right_ft: float = 0.0
    capture_ft: float = 50.0       # all three errors within this: in formation
    lost_ft: float = 500.0         # once in formation, any error beyond this stops the flight
    rendezvous_max_ft: float = 10000.0   # before formation, a distance beyond this stops it


@dataclass(frozen=True)
class Turbulence:
    """JSBSim's own turbulence (``atmosphere/turb-type``): MIL-F-8785C (Dryden form) by
    default, with its severity index (1 light, 3 moderate, 6 severe) and the wind at 20 ft."""

    model: Literal["none", "milspec", "tustin"] = "milspec"
    severity: int = 1
    wind_20ft_kt: float = 15.0


@dataclass(frozen=True)
class Rates:
    fdm_hz: float = 120.0
    cueing_hz: float = 60.0
    tanker_hz: float = 15.0


@dataclass(frozen=True)
class Cueing:
    """The cueing configuration: preset name or TOML file, ``name=value`` overrides, plant model."""

    config: str = "final"
    set: tuple[str, ...] = ()
    plant: str = ""                # "" keeps the configuration's own plant model


@dataclass(frozen=True)
class Mangen:
    """One MANGEN override on a cueing input channel: ``kind`` and its parameters as in
    ``flightsim maneuver`` (e.g. kind = "doublet", amplitude = 3, width_s = 0.5, start_s = 10)."""

    channel: str
    kind: str
    mode: Literal["replace", "add"] = "add"
    params: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Scenario:
    name: str = "fc1"
    description: str = ""
    duration_s: float = 120.0
    settle_s: float = 3.0          # the pilot holds the trim this long while the motion system calibrates
    seed: int = 1
    receiver: AircraftStart = field(default_factory=AircraftStart)
    tanker: TankerStart = field(default_factory=TankerStart)
    formation: Formation = field(default_factory=Formation)
    turbulence: Turbulence = field(default_factory=Turbulence)
    rates: Rates = field(default_factory=Rates)
    pilot: PilotParams = field(default_factory=PilotParams)
    cueing: Cueing = field(default_factory=Cueing)
    mangen: tuple[Mangen, ...] = ()
    lat_deg: float = 45.0
    lon_deg: float = 0.0
    start_utc: str = START_UTC     # the flight's t_s = 0 in UTC, ISO 8601 (the wall clock under --realtime)

    def __post_init__(self):
        if not self.duration_s > 0:
            raise ConfigError("duration_s", f"must be positive, got {self.duration_s!r}")
        if not 0.0 <= self.settle_s:
            raise ConfigError("settle_s", f"must be zero or positive, got {self.settle_s!r}")
        if not self.settle_s < self.duration_s:
            raise ConfigError("duration_s", f"{self.duration_s:g} s is not longer than settle_s = {self.settle_s:g} s, "
                                            "the time the pilot holds the trim before the task starts")
        if self.duration_s > 36000.0:
            raise ConfigError("duration_s", f"{self.duration_s!r} s is over 10 hours")
        try:
            when = datetime.datetime.fromisoformat(self.start_utc)
        except (TypeError, ValueError):
            when = None
        if when is None or when.utcoffset() is None or not 1970 <= when.year <= 2100:
            raise ConfigError("start_utc", f"must be a UTC date and time from 1970 to 2100 with its offset, "
                                           f"e.g. \"{START_UTC}\", got {self.start_utc!r}")
        if not -80.0 <= self.lat_deg <= 80.0:
            raise ConfigError("lat_deg", f"must lie in [-80, 80], got {self.lat_deg!r}")
        r = self.rates
        _positive(r, "rates", "fdm_hz", "cueing_hz", "tanker_hz")
        for name in ("cueing_hz", "tanker_hz"):
            ratio = r.fdm_hz / getattr(r, name)
            if getattr(r, name) > r.fdm_hz or abs(ratio - round(ratio)) > 1e-9:
                raise ConfigError(f"rates.{name}", f"must divide rates.fdm_hz = {r.fdm_hz:g} Hz into whole steps, "
                                                   f"got {getattr(r, name):g} Hz")
        for sec, ac in (("receiver", self.receiver), ("tanker", self.tanker)):
            _positive(ac, sec, "ktas")
            if not 0.0 <= ac.alt_ft <= 60000.0:
                raise ConfigError(f"{sec}.alt_ft", f"must lie in [0, 60000] ft above sea level, got {ac.alt_ft!r}")
        f = self.formation
        for n in ("aft_ft", "below_ft", "right_ft"):
            if abs(getattr(f, n)) > 2000.0:
                raise ConfigError(f"formation.{n}", f"{getattr(f, n)!r} ft is no formation (|offset| <= 2000 ft)")
        if self.tanker.alt_ft - f.below_ft < 0.0:
            raise ConfigError("formation.below_ft", f"{f.below_ft:g} ft below the tanker at tanker.alt_ft = "
                                                    f"{self.tanker.alt_ft:g} ft puts the formation point below sea level")
        _positive(f, "formation", "capture_ft", "lost_ft", "rendezvous_max_ft")
        if f.lost_ft <= f.capture_ft:
            raise ConfigError("formation.lost_ft", f"must exceed formation.capture_ft = {f.capture_ft:g} ft")
        t = self.turbulence
        if not 0 <= t.severity <= 7:
            raise ConfigError("turbulence.severity", f"must be 0..7 (MIL-F-8785C index), got {t.severity!r}")
        if not 0.0 <= t.wind_20ft_kt <= 100.0:
            raise ConfigError("turbulence.wind_20ft_kt", f"must lie in [0, 100] kt, got {t.wind_20ft_kt!r}")
        for i, m in enumerate(self.mangen):
            try:
                top = parse_signal(m.kind, dict(m.params)).top_frequency()
            except ManeuverError:
                continue  # a bad generator is named where the flight builds its overrides
            if top is not None and top[1] >= 0.5 * r.cueing_hz:
                raise ConfigError(f"mangen[{i}].{top[0]}", f"{top[1]:g} Hz is at or above the Nyquist frequency "
                                                            f"{0.5 * r.cueing_hz:g} Hz of the rates.cueing_hz frames: "
                                                            "it would alias")
        for n in ("pitch", "roll", "throttle"):
            getattr(self.pilot, n).check(f"pilot.{n}")
        g = self.pilot.guidance
        for fld in dataclasses.fields(g):
            if not getattr(g, fld.name) > 0:
                raise ConfigError(f"pilot.guidance.{fld.name}", f"must be positive, got {getattr(g, fld.name)!r}")


def _mapping(spec: str) -> tuple[dict[str, Any], str]:
    if spec in BUILTIN and not Path(spec).exists():
        text = resources.files("flightsim").joinpath("scenarios", f"{spec}.toml").read_text(encoding="utf-8")
        return tomllib.loads(text), spec
    path = Path(spec)
    if not path.suffix and not path.exists():
        raise ConfigError("scenario", f"unknown scenario {spec!r} (built in: {', '.join(BUILTIN)}; or a .toml file)")
    data = read_toml(path, "scenario")
    data.setdefault("name", path.stem)
    return data, spec


def _prepare(data: dict[str, Any], source: str) -> dict[str, Any]:
    """TOML's natural spellings into the dataclass shapes: ``[[mangen]]`` tables carry their
    generator parameters inline, ``[cueing] set`` is a list of strings."""
    data = dict(data)
    mg = data.get("mangen", [])
    if not isinstance(mg, list):
        raise ConfigError("mangen", "expected an array of tables ([[mangen]])", source)
    out = []
    for i, entry in enumerate(mg):
        if not isinstance(entry, dict):
            raise ConfigError(f"mangen[{i}]", "expected a table", source)
        entry = dict(entry)
        fixed = {k: entry.pop(k) for k in ("channel", "kind", "mode") if k in entry}
        for k, v in entry.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"mangen[{i}].{k}", f"expected a number, got {v!r}", source)
        fixed["params"] = [[k, float(v)] for k, v in entry.items()]
        out.append(fixed)
    if mg:
        data["mangen"] = out
    return data


def load_scenario(spec: str, overrides: dict[str, Any] | None = None) -> Scenario:
    """A built-in scenario (``fc1``, ``fc2``) or a TOML file, with optional field overrides
    (a nested mapping, e.g. ``{"duration_s": 30.0, "seed": 4}``)."""
    data, source = _mapping(spec)
    if overrides:
        data = merge(data, overrides)
    data = merge(to_mapping(Scenario()), _prepare(data, source))
    return from_mapping(Scenario, data, source=source)


def scenario_mapping(sc: Scenario) -> dict[str, Any]:
    """The resolved scenario as TOML-ready nested tables (for recordings' metadata)."""
    m = to_mapping(sc)
    m["mangen"] = [{"channel": g.channel, "kind": g.kind, "mode": g.mode, **dict(g.params)} for g in sc.mangen]
    return m


def frames(sc: Scenario) -> int:
    """Cueing frames in the flight."""
    return int(math.floor(sc.duration_s * sc.rates.cueing_hz + 1e-9))
