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

import datetime
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, Literal

from cueing.errors import ConfigError
from cueing.typedconfig import NONNEGATIVE, POSITIVE, Rule, from_mapping, merge, read_toml, setting, to_mapping, validate, within
from flightsim.fly.guidance import PilotParams
from maneuvers.errors import ManeuverError
from maneuvers.generators import parse_signal

BUILTIN = ("fc1", "fc2")
START_UTC = "2000-01-01T12:00:00Z"
"""The default start time of a flight (J2000): its recording's log times are this plus t_s."""


ALTITUDE_FT = within(0.0, 60000.0, "above sea level")
OFFSET_FT = within(-2000.0, 2000.0, "a formation offset")


@dataclass(frozen=True)
class AircraftStart:
    """An aircraft's start: wings level, trimmed, at this airspeed and altitude."""

    SECTION: ClassVar[str] = "receiver"
    aircraft: str = "f18"
    ktas: float = setting(205.0, POSITIVE)
    alt_ft: float = setting(1000.0, ALTITUDE_FT)
    heading_deg: float = 0.0

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class TankerStart:
    """The tanker's start relative to the receiver, and its reference track."""

    SECTION: ClassVar[str] = "tanker"
    aircraft: str = "MD11"
    ktas: float = setting(205.0, POSITIVE)
    alt_ft: float = setting(2000.0, ALTITUDE_FT)
    ahead_ft: float = 2000.0       # along the receiver's heading
    right_ft: float = 0.0
    refuel: bool = True            # in formation the tanker tops the receiver's tanks up to their start contents

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class Formation:
    """The formation point in the tanker's track frame, and when formation counts as lost."""

    SECTION: ClassVar[str] = "formation"
    aft_ft: float = setting(100.0, OFFSET_FT)
    below_ft: float = setting(20.0, OFFSET_FT)
    right_ft: float = setting(0.0, OFFSET_FT)
    capture_ft: float = setting(50.0, POSITIVE)  # all three errors within this: in formation
    lost_ft: float = setting(500.0, POSITIVE)  # once in formation, any error beyond this stops the flight
    rendezvous_max_ft: float = setting(10000.0, POSITIVE)  # before formation, a distance beyond this stops it

    def __post_init__(self):
        validate(self)
        if self.lost_ft <= self.capture_ft:
            raise ConfigError("formation.lost_ft", f"must exceed formation.capture_ft = {self.capture_ft:g} ft")


@dataclass(frozen=True)
class Turbulence:
    """JSBSim's own turbulence (``atmosphere/turb-type``): MIL-F-8785C (Dryden form) by
    default, with its severity index (1 light, 3 moderate, 6 severe) and the wind at 20 ft."""

    SECTION: ClassVar[str] = "turbulence"
    model: Literal["none", "milspec", "tustin"] = "milspec"
    severity: int = setting(1, within(0, 7, "the MIL-F-8785C index"))
    wind_20ft_kt: float = setting(15.0, within(0.0, 100.0))

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class Rates:
    SECTION: ClassVar[str] = "rates"
    fdm_hz: float = setting(120.0, POSITIVE)
    cueing_hz: float = setting(60.0, POSITIVE)
    tanker_hz: float = setting(15.0, POSITIVE)

    def __post_init__(self):
        validate(self)
        for name in ("cueing_hz", "tanker_hz"):
            ratio = self.fdm_hz / getattr(self, name)
            if getattr(self, name) > self.fdm_hz or abs(ratio - round(ratio)) > 1e-9:
                raise ConfigError(f"rates.{name}", f"must divide rates.fdm_hz = {self.fdm_hz:g} Hz into whole steps, "
                                                   f"got {getattr(self, name):g} Hz")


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
    SECTION: ClassVar[str] = ""
    name: str = "fc1"
    description: str = ""
    duration_s: float = setting(120.0, Rule(lo=0.0, hi=36000.0, lo_open=True, note="at most 10 hours"))
    settle_s: float = setting(3.0, NONNEGATIVE)  # the pilot holds the trim this long while the motion system calibrates
    seed: int = 1
    receiver: AircraftStart = field(default_factory=AircraftStart)
    tanker: TankerStart = field(default_factory=TankerStart)
    formation: Formation = field(default_factory=Formation)
    turbulence: Turbulence = field(default_factory=Turbulence)
    rates: Rates = field(default_factory=Rates)
    pilot: PilotParams = field(default_factory=PilotParams)
    cueing: Cueing = field(default_factory=Cueing)
    mangen: tuple[Mangen, ...] = ()
    lat_deg: float = setting(45.0, within(-80.0, 80.0))
    lon_deg: float = 0.0
    start_utc: str = START_UTC     # the flight's t_s = 0 in UTC, ISO 8601 (the wall clock under --realtime)

    def __post_init__(self):
        validate(self)
        if not self.settle_s < self.duration_s:
            raise ConfigError("duration_s", f"{self.duration_s:g} s is not longer than settle_s = {self.settle_s:g} s, "
                                            "the time the pilot holds the trim before the task starts")
        try:
            when = datetime.datetime.fromisoformat(self.start_utc)
        except (TypeError, ValueError):
            when = None
        if when is None or when.utcoffset() is None or not 1970 <= when.year <= 2100:
            raise ConfigError("start_utc", f"must be a UTC date and time from 1970 to 2100 with its offset, "
                                           f"e.g. \"{START_UTC}\", got {self.start_utc!r}")
        r, f = self.rates, self.formation
        if self.tanker.alt_ft - f.below_ft < 0.0:
            raise ConfigError("formation.below_ft", f"{f.below_ft:g} ft below the tanker at tanker.alt_ft = "
                                                    f"{self.tanker.alt_ft:g} ft puts the formation point below sea level")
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
