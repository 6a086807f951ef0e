"""A person's hands on the flight: a game controller or the keyboard, through pygame (SDL).

Axis mapping (each of pitch, roll, throttle; ``a`` the raw SDL axis value in -1..1, ``c``
its rest value, ``lo``/``hi`` its travel, ``d`` the dead band, all from the settings):

    x = (a - c)/(hi - c)  for a >= c,   (a - c)/(c - lo)  below,   clamped to -1..1
    y = 0 for |x| <= d,   sign(x) (|x| - d)/(1 - d)  beyond        (no jump at the band's edge)
    y = -y  if invert
    pitch stick = y (forward, nose down, positive), roll stick = y (right positive), throttle = (y + 1)/2

SDL reports a stick pushed forward and a throttle lever pushed up as negative, so the
defaults invert pitch and throttle. A throttle ``axis = -1`` means none: the throttle keys
move it (as with the keyboard). Keyboard (``--pilot keys``, the director window focused):
arrows up/down push/pull, left/right roll, each held key moving its stick at
``stick_rate_per_s`` and a released stick centring at ``return_rate_per_s``; Page Up/Down
(or Q/A) move the throttle at ``throttle_rate_per_s``; it stays where it is left.

Input comes from pygame's event queue (joystick axis motion, key presses), so a test posts
synthetic events and the flight flies them. Until an axis first moves the control holds
its trim (stick centred, the trimmed throttle): a throttle lever resting away from trim
does not jump the engines at the start.

Device loss (SDL's JOYDEVICEREMOVED for the stick in use): the hands hold their last
values, one line says so on stderr, and the frame kernel's ``lost`` slot is set: the cueing
core then gets an implausible q-bar (``flightsim.fly.frame.QBAR_NO_PILOT_PSF``), so its
safety envelope holds its last good input, latches its fault after
``safety.hold_timeout_s`` and fades every axis to neutral within the fade rate and
acceleration limits: the core's own fade, no second one (as a networked base that stops
answering does).

A frame's work here (:meth:`Hands.__call__`) is a queue peek (a bool: only the events read
here are let into the queue) and, only when events wait, reading them (pygame builds each
event object); the director draws every ``director.every`` frames.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from cueing.errors import ConfigError
from cueing.typedconfig import POSITIVE, from_mapping, read_toml, setting, to_mapping, validate, within
from flightsim.errors import FlightsimError
from flightsim.fly._rows import HAND_LOST, HAND_ON, HAND_PITCH, HAND_ROLL, HAND_THR

AXIS_MAX = 15           # SDL axis index limit we accept (controllers have at most a few)


def _axis_rules(self) -> None:
    validate(self)
    if not self.lo < self.center < self.hi:
        raise ConfigError(f"{self.SECTION}.center",
                          f"must lie strictly between lo = {self.lo!r} and hi = {self.hi!r}, got {self.center!r}")


@dataclass(frozen=True)
class _Axis:
    """A stick axis (SDL index), rest value, travel, dead band (fraction of travel), inversion; each
    control's class below sets its section and the defaults that differ."""

    SECTION: ClassVar[str] = ""
    axis: int = setting(0, within(0, AXIS_MAX))
    invert: bool = False
    center: float = setting(0.0, within(-1.0, 1.0))
    lo: float = setting(-1.0, within(-1.0, 1.0))
    hi: float = setting(1.0, within(-1.0, 1.0))
    dead_band: float = setting(0.05, within(0.0, 0.5, "a fraction of the travel"))

    __post_init__ = _axis_rules


@dataclass(frozen=True)
class PitchAxis(_Axis):
    SECTION: ClassVar[str] = "pitch"
    axis: int = setting(1, within(0, AXIS_MAX))
    invert: bool = True


@dataclass(frozen=True)
class RollAxis(_Axis):
    SECTION: ClassVar[str] = "roll"


@dataclass(frozen=True)
class ThrottleAxis(_Axis):
    """``axis = -1``: no throttle axis (the throttle keys move it)."""

    SECTION: ClassVar[str] = "throttle"
    axis: int = setting(3, within(-1, AXIS_MAX, "-1: none, the keys"))
    invert: bool = True
    dead_band: float = setting(0.0, within(0.0, 0.5, "a fraction of the travel"))


@dataclass(frozen=True)
class KeysConfig:
    SECTION: ClassVar[str] = "keys"
    stick_rate_per_s: float = setting(1.5, POSITIVE)       # stick travel per s while an arrow is held
    return_rate_per_s: float = setting(3.0, POSITIVE)      # centring per s once released
    throttle_rate_per_s: float = setting(0.25, POSITIVE)   # throttle per s while its key is held


@dataclass(frozen=True)
class StickConfig:
    """The human pilot's settings (``flightsim calibrate`` writes them; ``fly --stick-config`` reads them)."""

    device: int = setting(0, within(0, 15, "the controller's index, as pygame counts them"))
    pitch: PitchAxis = field(default_factory=PitchAxis)
    roll: RollAxis = field(default_factory=RollAxis)
    throttle: ThrottleAxis = field(default_factory=ThrottleAxis)
    keys: KeysConfig = field(default_factory=KeysConfig)

    def __post_init__(self):
        validate(self)
        seen: dict[int, str] = {}
        for name in ("pitch", "roll", "throttle"):
            axis = getattr(self, name).axis
            if axis in seen:
                raise ConfigError(f"{name}.axis", f"two controls on one axis: {axis} is {seen[axis]}'s too")
            if axis >= 0:
                seen[axis] = name


def default_config_path() -> Path:
    """Where ``calibrate`` writes and ``fly`` looks by default: $XDG_CONFIG_HOME/flightsim/stick.toml."""
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "flightsim" / "stick.toml"


def load_stick_config(path: Path | None) -> StickConfig:
    """The settings of ``path``; None: the default file if there is one, else the defaults."""
    if path is None:
        path = default_config_path()
        if not path.is_file():
            return StickConfig()
    return from_mapping(StickConfig, read_toml(path, "--stick-config"), source=str(path))


def stick_config_toml(cfg: StickConfig) -> str:
    """The settings as TOML (``load_stick_config`` reads it back to the same settings)."""
    lines = [f"device = {cfg.device}"]
    for name, table in to_mapping(cfg).items():
        if isinstance(table, dict):
            lines.append(f"\n[{name}]")
            for k, v in table.items():
                lines.append(f"{k} = {str(v).lower() if isinstance(v, bool) else repr(v)}")
    return "\n".join(lines) + "\n"


def map_axis(a: float, ax) -> float:
    """The mapped control (-1..1) of raw value ``a`` on axis settings ``ax`` (the equations above)."""
    c = ax.center
    x = (a - c) / (ax.hi - c) if a >= c else (a - c) / (c - ax.lo)
    x = max(-1.0, min(1.0, x))
    d = ax.dead_band
    y = 0.0 if abs(x) <= d else math.copysign((abs(x) - d) / (1.0 - d), x)
    return -y if ax.invert else y


def pygame_module():
    """pygame, or a one-line FlightsimError saying how to get it."""
    try:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame
    except ImportError:
        raise FlightsimError("--pilot: needs pygame (pip install 'flightsim[pilot]')") from None
    return pygame


def open_joystick(index: int):
    """Controller ``index`` opened: (its SDL instance id, its name, the pygame joystick, to keep while
    it is used); none there is a one-line FlightsimError."""
    pg = pygame_module()
    pg.joystick.init()
    n = pg.joystick.get_count()
    if index >= n:
        raise FlightsimError(f"--pilot stick: no game controller {index} (pygame sees {n}); plug one in, set "
                             "device in --stick-config, or fly --pilot keys")
    js = pg.joystick.Joystick(index)
    js.init()
    return js.get_instance_id(), js.get_name(), js


class Hands:
    """A person's controls written into the frame kernel's hand slots (``Flight.run(hands=...)``).

    ``director`` (``flightsim.pilot.director.Director``) draws the last frame's row every
    ``director.every`` frames, and ``feed`` sends it to FlightGear every frame. Closing the director
    window ends the flight as Ctrl-C does.
    ``lost_at_s`` is when the device was lost (None: never)."""

    kind = "hands"

    def __init__(self, cfg: StickConfig, throttle_trim: float, dt_s: float, director=None, name: str = "") -> None:
        self.pg = pygame_module()
        self.cfg = cfg
        self.dt_s = dt_s
        self.throttle_trim = throttle_trim
        self.director = director
        self.feed = None               # flightsim.aero.visual.TankerFeed: the tanker to FlightGear, once a frame
        self.name = name
        self.lost_at_s: float | None = None
        self.hand = self.rows = None
        pg = self.pg
        self._quit = pg.QUIT
        self._peek, self._get = pg.event.peek, pg.event.get
        # the only events let into the queue (others would fill it over a long flight), peeked at as one
        self._types = (pg.QUIT, pg.KEYDOWN, pg.KEYUP, pg.JOYAXISMOTION, pg.JOYDEVICEREMOVED)
        self._key_events = (pg.KEYDOWN, pg.KEYUP)
        # the keys: the hand slot each moves and which way (up arrow pushes, nose down)
        P, R, T = HAND_PITCH, HAND_ROLL, HAND_THR
        self._keys = {pg.K_UP: (P, 1.0), pg.K_DOWN: (P, -1.0), pg.K_RIGHT: (R, 1.0), pg.K_LEFT: (R, -1.0),
                      pg.K_PAGEUP: (T, 1.0), pg.K_PAGEDOWN: (T, -1.0), pg.K_q: (T, 1.0), pg.K_a: (T, -1.0)}
        self._held = [0.0] * (max(P, R, T) + 1)     # per hand slot: -1, 0, +1 while a key is held

    def _listen(self, hand, rows) -> None:
        self.hand, self.rows = hand, rows
        ev = self.pg.event
        ev.set_blocked(None)
        ev.set_allowed(list(self._types))

    def start(self, hand, rows) -> None:
        self._listen(hand, rows)
        hand[HAND_ON] = 1.0
        hand[HAND_PITCH] = hand[HAND_ROLL] = 0.0
        hand[HAND_THR] = self.throttle_trim
        hand[HAND_LOST] = 0.0

    def __call__(self, k: int, j: int) -> None:
        if self._peek(self._types):              # a bool; the events are read only when there are some
            for ev in self._get():
                self._event(ev, k)
        self._keys_step()
        if k:                                   # the last frame's row (the block's last, at a block's start)
            i = j - 1 if j else len(self.rows) - 1
            if self.feed is not None:
                self.feed.send(self.rows, i)
            d = self.director
            if d is not None and k % d.every == 0:
                d.show(self.rows[i])

    # -- events
    def _event(self, ev, k: int) -> None:
        pg = self.pg
        if ev.type == self._quit:
            raise KeyboardInterrupt          # the window closed: end the flight as Ctrl-C does
        if ev.type in self._key_events and ev.key in self._keys:
            slot, sign = self._keys[ev.key]
            self._held[slot] = sign if ev.type == pg.KEYDOWN else 0.0
        else:
            self.device_event(ev, k)

    def device_event(self, ev, k: int) -> None:
        """A stick's events (the keyboard has none)."""

    def lose(self, k: int, why: str) -> None:
        """The device is gone: hold the last input, say so once, let the core fade the motion."""
        if self.lost_at_s is not None:
            return
        self.lost_at_s = k * self.dt_s
        self.hand[HAND_LOST] = 1.0
        print(f"flightsim: {why} at t = {self.lost_at_s:.2f} s: holding its last input; the motion fades to "
              "neutral", file=sys.stderr, flush=True)

    def _keys_step(self) -> None:
        """Held keys move their controls (the stick keys only where the keyboard is the stick)."""
        h, dt, kc = self.hand, self.dt_s, self.cfg.keys
        if self.keys_fly_stick() and self.lost_at_s is None:
            for slot in (HAND_PITCH, HAND_ROLL):
                s, v = self._held[slot], h[slot]
                if s:
                    h[slot] = max(-1.0, min(1.0, v + s * kc.stick_rate_per_s * dt))
                elif v:
                    step = kc.return_rate_per_s * dt
                    h[slot] = 0.0 if abs(v) <= step else v - math.copysign(step, v)
        t = self._held[HAND_THR]
        if t and self.keys_fly_throttle() and self.lost_at_s is None:
            h[HAND_THR] = max(0.0, min(1.0, h[HAND_THR] + t * kc.throttle_rate_per_s * dt))

    def keys_fly_stick(self) -> bool:
        return True

    def keys_fly_throttle(self) -> bool:
        return True

    def close(self) -> None:
        if self.director is not None:
            self.director.close()
        if self.feed is not None:
            self.feed.close()

    def report(self) -> dict:
        return {"kind": self.kind, "device": self.name, "lost_at_s": self.lost_at_s}


class Keys(Hands):
    """The keyboard as stick and throttle (the director window must have the focus)."""

    kind = "keys"


class Watch(Hands):
    """The scripted pilot flies; the director window only shows it (the hand slots stay off)."""

    kind = "scripted"

    def start(self, hand, rows) -> None:
        self._listen(hand, rows)

    def keys_fly_stick(self) -> bool:
        return False

    def keys_fly_throttle(self) -> bool:
        return False


class Stick(Hands):
    """A game controller (SDL instance ``instance_id``) as stick and throttle, mapped by the settings."""

    kind = "stick"

    def __init__(self, cfg: StickConfig, throttle_trim: float, dt_s: float, instance_id: int, director=None,
                 name: str = "game controller") -> None:
        super().__init__(cfg, throttle_trim, dt_s, director, name)
        self.instance_id = instance_id
        pg = self.pg
        self._motion, self._removed = pg.JOYAXISMOTION, pg.JOYDEVICEREMOVED
        self._axes = {c.axis: (slot, c) for slot, c in ((HAND_PITCH, cfg.pitch), (HAND_ROLL, cfg.roll),
                                                        (HAND_THR, cfg.throttle)) if c.axis >= 0}

    def device_event(self, ev, k: int) -> None:
        if ev.type == self._motion and ev.instance_id == self.instance_id and self.lost_at_s is None:
            m = self._axes.get(ev.axis)
            if m is not None:
                slot, c = m
                y = map_axis(ev.value, c)
                self.hand[slot] = (y + 1.0) / 2.0 if slot == HAND_THR else y
        elif ev.type == self._removed and ev.instance_id == self.instance_id:
            self.lose(k, f"the stick ({self.name}) was lost")

    def keys_fly_stick(self) -> bool:
        return False

    def keys_fly_throttle(self) -> bool:
        return self.cfg.throttle.axis < 0
