"""The frame's recorded row, declared once: the flight's extra topics (``/aircraft/state``,
``/tanker/state``, ``/formation/error``, ``/pilot/controls``), each a list of fields in order with
unit and meaning (numba-free; imports nothing of the kernels).

The row is the topics' fields one after the other, in the order of ``ROW_TOPICS``. From this one
table come

* the kernel's slot of every field, explicit constants ``<PREFIX>_<FIELD>`` (and ``N_ROW``) in the
  generated ``flightsim.fly._rows``, which ``flightsim.fly.frame`` writes each value into by name;
* the recording's per-topic fields (``TOPIC_FIELDS``), their columns in the row (``ROW_SLICES``)
  and their MCAP schemas' descriptions (``TOPIC_DOCS``).

``python -m flightsim.fly.rows`` rewrites ``flightsim/fly/_rows.py``; ``tests/test_fly_rows.py``
checks that regenerating gives the committed text, so the table and the kernel's slots cannot drift.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import NamedTuple

from maneuvers.io import describe


class Topic(NamedTuple):
    """One topic of the row: its name, the slot constants' prefix, its schema's description,
    its ``t_s`` field's meaning and its fields in order, each (name, unit, meaning)."""

    name: str
    prefix: str
    description: str
    t_s: str
    fields: tuple[tuple[str, str, str], ...]


_FRAME_T = "the frame's own time, 0 at the first frame"
_FROM = "of the receiver from its formation point (the tanker's position plus the formation offset)"
_POSE = (  # an aircraft's position and attitude, the first fields of both aircraft's states
    ("lat_deg", "deg", "geodetic latitude"),
    ("lon_deg", "deg", "longitude, east positive"),
    ("alt_ft", "ft", "altitude above sea level"),
    ("phi_deg", "deg", "bank angle, right wing down positive"),
    ("theta_deg", "deg", "pitch attitude, nose up positive"),
    ("psi_deg", "deg", "true heading"),
)

ROW_TOPICS = (
    Topic("/aircraft/state", "AC", "The receiver aircraft's JSBSim state; one message per frame.", _FRAME_T, (
        *_POSE,
        ("alpha_deg", "deg", "angle of attack"),
        ("beta_deg", "deg", "sideslip angle"),
        ("ktas", "kt", "true airspeed"),
        ("kcas", "kt", "calibrated airspeed"),
        ("mach", "1", "Mach number"),
        ("nz_g", "g", "normal load factor at the pilot station, up positive: level flight 1"),
        ("hdot_fps", "ft/s", "climb rate"),
        ("q_dps", "deg/s", "body pitch rate, nose up positive"),
        ("r_dps", "deg/s", "body yaw rate, nose right positive"),
        ("fuel_lbs", "lb", "fuel on board"),
    )),
    Topic("/tanker/state", "TK", "The tanker's JSBSim state: one message per tanker state the flight used, at the "
          "tanker's own rate (rates.tanker_hz), t_s the state's own time.",
          "the tanker state's own time, 0 at the first frame", (
              *_POSE,
              ("ktas", "kt", "true airspeed"),
              ("hdot_fps", "ft/s", "climb rate"),
          )),
    Topic("/formation/error", "FE", "The receiver's position and velocity relative to its formation point behind the "
          "tanker (the tanker carried forward to the frame's time); one message per frame.", _FRAME_T, (
              ("dx_ft", "ft", f"distance north {_FROM}"),
              ("dy_ft", "ft", f"distance east {_FROM}"),
              ("dz_ft", "ft", f"distance down {_FROM}"),
              ("vx_fps", "ft/s", "receiver minus tanker velocity, north"),
              ("vy_fps", "ft/s", "receiver minus tanker velocity, east"),
              ("vz_fps", "ft/s", "receiver minus tanker velocity, down (tanker climb rate minus the receiver's)"),
              ("in_formation", "1", "1 while every error is within formation.capture_ft, else 0"),
          )),
    Topic("/pilot/controls", "PC", "The scripted pilot's controls and its guidance commands; one message per frame.",
          _FRAME_T, (
              ("pitch_stick", "1", "pitch stick, -1..1 (JSBSim fcs/elevator-cmd-norm), pull (nose up) negative"),
              ("roll_stick", "1", "roll stick, -1..1 (JSBSim fcs/aileron-cmd-norm), right positive"),
              ("throttle", "1", "throttle, 0..1 (JSBSim fcs/throttle-cmd-norm)"),
              ("theta_cmd_deg", "deg", "the pilot's commanded pitch attitude (guidance), nose up positive"),
              ("phi_cmd_deg", "deg", "the pilot's commanded bank angle (guidance), right wing down positive"),
              ("vx_cmd_fps", "ft/s", "the pilot's commanded velocity relative to the tanker, north (along its "
                                     "track, toward the formation point)"),
          )),
)

TOPIC_FIELDS: dict[str, tuple[str, ...]] = {t.name: tuple(f for f, _, _ in t.fields) for t in ROW_TOPICS}
"""Each topic's fields in order (``t_s`` not among them: the recording puts it first)."""
ROW_SLICES: dict[str, slice] = {}
"""Each topic's columns in the row."""
_at = 0
for _t in ROW_TOPICS:
    ROW_SLICES[_t.name] = slice(_at, _at + len(_t.fields))
    _at += len(_t.fields)
N_ROW = _at
TOPIC_DOCS = {t.name: (t.description, {"t_s": describe("s", t.t_s),
                                        **{f: describe(unit, meaning) for f, unit, meaning in t.fields}})
              for t in ROW_TOPICS}
"""The recording's schema of each topic: (description, {field: description})."""
_GENERATED = Path(__file__).with_name("_rows.py")


def slot_name(topic: Topic, field: str) -> str:
    """The constant naming ``field``'s slot of ``topic`` in the row."""
    return f"{topic.prefix}_{field.upper()}"


def render() -> str:
    """The text of ``flightsim/fly/_rows.py``: every field's slot in the row, and ``N_ROW``."""
    lines = ['"""Generated by ``python -m flightsim.fly.rows`` from ``flightsim.fly.rows.ROW_TOPICS``: do not edit.',
             "", "The slot of every recorded field in the frame's row.", '"""', ""]
    for t in ROW_TOPICS:
        lines += ["", f"# ---- {t.name}: columns {ROW_SLICES[t.name].start} .. {ROW_SLICES[t.name].stop - 1}"]
        for i, (f, unit, meaning) in enumerate(t.fields):
            line = f"{slot_name(t, f)} = {ROW_SLICES[t.name].start + i}  # {unit}, {meaning}"
            lines += [line] if len(line) <= 120 else [f"# {unit}, {meaning}", line[:line.index("  #")]]
    lines += ["", f"N_ROW = {N_ROW}", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    _GENERATED.write_text(render())
    print(f"wrote {_GENERATED}", file=sys.stderr)
