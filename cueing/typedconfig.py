"""Typed, validated configuration trees built from frozen dataclasses: the one validator of
the core's settings (``cueing.config``) and the plant's (``cueing.plant.config``).

A configuration is a tree of frozen dataclasses whose fields carry plain types
(float, int, bool, str, Literal, tuples of those). Each setting is declared once, in its
field: the type by the annotation, the unit by the name's suffix (``UNITS``: ``tau_il_s``
is in s, ``pitch_wn_rad_s`` in rad/s) and the allowed values by a :class:`Rule` given
with :func:`setting`. ``validate``, called first in each dataclass's ``__post_init__``,
checks every field against these (so a value is rejected the same way wherever it comes
from: a preset, a TOML file, ``--set``, Python) and normalises it (int to float, list to
tuple); ``__post_init__`` then checks only the relations between fields. Every error is a
one-line ``ConfigError`` naming the dotted setting (the class's ``SECTION`` and the field).

``from_mapping`` builds a tree from a nested dict (as TOML gives), refusing unknown keys
(with the nearest known name, if one is close) and naming the source on any error;
``to_mapping`` gives the dict back (for TOML output); ``assignments_to_mapping`` reads
``name=value`` settings such as ``heave.kp=3``.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Mapping

from cueing.errors import ConfigError


# the unit each name suffix stands for (the project names every setting with its unit)
UNITS = {"_s": "s", "_per_s": "1/s", "_rad_s": "rad/s", "_deg": "deg", "_dps": "deg/s", "_dps2": "deg/s^2",
         "_ft": "ft", "_fps2": "ft/s^2", "_psf": "psf", "_v": "V", "_v_rms": "V rms", "_v_per_deg": "V/deg",
         "_v_per_g": "V/g", "_v_per_sqrt_s": "V/sqrt(s)", "g_per_v": "g/V", "_frames": "frames"}
_SUFFIXES = sorted(UNITS, key=len, reverse=True)


def unit_of(name: str) -> str:
    """The unit of setting ``name`` from its suffix ("" for a plain number: a gain, a damping ratio)."""
    return next((UNITS[s] for s in _SUFFIXES if name.endswith(s)), "")


def _num(x: float) -> str:
    return repr(x) if isinstance(x, int) else f"{x:.6g}"


@dataclasses.dataclass(frozen=True)
class Rule:
    """The values a numeric setting allows: ``lo`` <= value <= ``hi`` (None: unbounded; a bound
    itself excluded with ``lo_open``/``hi_open``), 0 excluded with ``nonzero``, +-inf admitted
    only with ``infinite``; ``note`` says why, in the error."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    nonzero: bool = False
    infinite: bool = False
    note: str = ""

    def problem(self, value: float, unit: str) -> str | None:
        """What is wrong with ``value`` (in ``unit``), or None if it is allowed."""
        lo_ok = self.lo is None or (value > self.lo if self.lo_open else value >= self.lo)
        hi_ok = self.hi is None or (value < self.hi if self.hi_open else value <= self.hi)
        u = f" {unit}" if unit else ""
        if self.nonzero and value == 0.0:
            need = "must not be 0"
        elif lo_ok and hi_ok:
            return None
        elif self.hi is None and self.lo == 0.0:  # the project's words for the common case
            return f"must be {'positive' if self.lo_open else 'zero or positive'}{_why(self.note)}, got {value!r}{u}"
        elif self.hi is None:
            need = f"must be {'>' if self.lo_open else '>='} {_num(self.lo)}{u}"
        elif self.lo is None:
            need = f"must be {'<' if self.hi_open else '<='} {_num(self.hi)}{u}"
        else:
            need = (f"must lie in {'(' if self.lo_open else '['}{_num(self.lo)}, {_num(self.hi)}"
                    f"{')' if self.hi_open else ']'}{u}")
        return f"{need}{_why(self.note)}, got {value!r}"


def _why(note: str) -> str:
    return f" ({note})" if note else ""


POSITIVE = Rule(lo=0.0, lo_open=True)
NONNEGATIVE = Rule(lo=0.0)
NONZERO = Rule(nonzero=True)


def within(lo: float, hi: float, note: str = "") -> Rule:
    """The closed interval [lo, hi]."""
    return Rule(lo=lo, hi=hi, note=note)


def setting(default: Any, rule: Rule | None = None) -> Any:
    """A dataclass field with ``default`` whose value ``validate`` checks against ``rule``
    (its type and finiteness are checked without one)."""
    return dataclasses.field(default=default, metadata={"rule": rule} if rule else {})


@functools.cache
def _field_types(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


@functools.cache
def _fields(cls) -> tuple[dataclasses.Field, ...]:
    return dataclasses.fields(cls)


def _check(f: dataclasses.Field, tp: Any, value: Any, path: str, source: str | None) -> Any:
    """``value`` of field ``f`` (annotation ``tp``) checked and normalised: type, then rule."""
    rule = f.metadata.get("rule")
    value = _coerce(value, tp, path, source, infinite=rule is not None and rule.infinite)
    if rule is not None:
        problem = rule.problem(value, unit_of(f.name))
        if problem:
            raise ConfigError(path, problem, source)
    return value


def validate(obj) -> None:
    """Check every field of dataclass ``obj`` against its declaration (type, unit, rule) and store the
    normalised values; a ``ConfigError`` names the first bad one as ``SECTION.field``. A nested
    configuration must already be one (``from_mapping`` builds it from a table)."""
    cls = type(obj)
    section = getattr(cls, "SECTION", "")
    hints = _field_types(cls)
    for f in _fields(cls):
        path = f"{section}.{f.name}" if section else f.name
        value, tp = getattr(obj, f.name), hints[f.name]
        if dataclasses.is_dataclass(tp):
            if not isinstance(value, tp):
                raise ConfigError(path, f"expected a {tp.__name__} (a table of settings), got {value!r}")
            continue
        checked = _check(f, tp, value, path, None)
        if checked is not value:
            object.__setattr__(obj, f.name, checked)


def _coerce(value: Any, tp: Any, path: str, source: str | None, infinite: bool = False) -> Any:
    """Check ``value`` against annotation ``tp`` (int is accepted for float; +-inf only if ``infinite``)."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(path, f"expected a table of settings, got {value!r}", source)
        return from_mapping(tp, value, source=source, prefix=path)
    if origin is typing.Literal:
        allowed = typing.get_args(tp)
        if value not in allowed:
            choices = ", ".join(repr(a) for a in allowed)
            raise ConfigError(path, f"must be one of {choices}, got {value!r}", source)
        return value
    if origin in (tuple,):
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(path, f"expected a list, got {value!r}", source)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{path}[{i}]", source) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(path, f"expected {len(args)} values, got {len(value)}", source)
        return tuple(_coerce(v, a, f"{path}[{i}]", source) for i, (v, a) in enumerate(zip(value, args)))
    if origin in (typing.Union, types.UnionType):
        errors = []
        for a in typing.get_args(tp):
            try:
                return _coerce(value, a, path, source)
            except ConfigError as exc:
                errors.append(exc.message)
        raise ConfigError(path, "; ".join(errors), source)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(path, f"expected true or false, got {value!r}", source)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, f"expected an integer, got {value!r}", source)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(path, f"expected a number, got {value!r}", source)
        value = float(value)
        if math.isnan(value) or (math.isinf(value) and not infinite):
            raise ConfigError(path, f"must be {'a number' if infinite else 'finite'}, got {value!r}", source)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(path, f"expected a string, got {value!r}", source)
        return value
    raise TypeError(f"unsupported config annotation {tp!r} at {path}")


def from_mapping(cls, data: Mapping[str, Any], source: str | None = None, prefix: str = ""):
    """Build dataclass ``cls`` from ``data``; unknown keys and bad types are errors."""
    hints = _field_types(cls)
    fields = {f.name: f for f in _fields(cls)}
    for key in data:
        if key not in fields:
            path = f"{prefix}.{key}" if prefix else key
            close = difflib.get_close_matches(str(key), fields, n=1)
            hint = f"did you mean {(prefix + '.' if prefix else '') + close[0]!r}? " if close else ""
            raise ConfigError(path, f"unknown setting ({hint}known here: {', '.join(sorted(fields))})", source)
    kwargs = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else key
        kwargs[key] = _check(fields[key], hints[key], value, path, source)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if exc.source is None and source is not None:
            raise ConfigError(exc.field, exc.message, source) from None
        raise


def to_mapping(obj) -> dict[str, Any]:
    """The dataclass tree as nested dicts of TOML-compatible values."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = to_mapping(v)
        elif isinstance(v, tuple):
            out[f.name] = [list(x) if isinstance(x, tuple) else x for x in v]
        else:
            out[f.name] = v
    return out


def merge(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """Recursive dict merge: tables merge, other values replace."""
    out = dict(base)
    for k, v in update.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out


def read_toml(path, field: str) -> dict[str, Any]:
    """The tables of TOML file ``path``; a missing, unreadable or invalid file is a
    ConfigError on ``field`` naming the file."""
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(field, "file not found", src) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(field, f"cannot read: {exc}", src) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(field, f"not valid TOML: {exc}", src) from None


def parse_assignment(text: str) -> tuple[list[str], Any]:
    """Parse ``a.b.c=value``; the value is read as TOML, a bare word as a string."""
    if "=" not in text:
        raise ConfigError(text, "expected name=value", "override")
    name, raw = text.split("=", 1)
    name = name.strip()
    parts = name.split(".")
    if not name or any(not p for p in parts):
        raise ConfigError(text, "expected name=value with a dotted name", "override")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return parts, value


def assignments_to_mapping(assignments: list[str]) -> dict[str, Any]:
    """``["heave.kp=3", "plant.model=identified"]`` as a nested dict."""
    out: dict[str, Any] = {}
    for text in assignments:
        parts, value = parse_assignment(text)
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(".".join(parts), "is set both as a value and as a table", "override")
        node[parts[-1]] = value
    return out
