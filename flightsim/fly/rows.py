"""The frame's recorded row, declared once: the flight's extra topics (``/aircraft/state``,
``/tanker/state``, ``/formation/error``, ``/pilot/controls``), each a list of fields in order with
unit and meaning (numba-free; imports nothing of the kernels); and the frame kernel's own layouts
(``LAYOUTS``: what it reads from JSBSim with each slot's property, the flight's fixed data, what a
frame leaves, a person's hand slots, the statuses, the work buffer's parts).

The row is the topics' fields one after the other, in the order of ``ROW_TOPICS``. From this one
table come

* the kernel's slot of every field, explicit constants ``<PREFIX>_<FIELD>`` (and ``N_ROW``) in the
  generated ``flightsim.fly._rows``, which ``flightsim.fly.frame`` writes each value into by name;
* the recording's per-topic fields (``TOPIC_FIELDS``), their columns in the row (``ROW_SLICES``)
  and their MCAP schemas' descriptions (``TOPIC_DOCS``);
* the kernel layouts' constants (``LAT``, ``N_X``, ``W_HAND`` ...) in the same generated module, and
  the JSBSim properties the loop reads (``RECEIVER_READS``, ``TANKER_READS``) from the x tables.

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
    its ``t_s`` field's meaning and its fields in order, each (name, unit, meaning); ``own_rate``:
    recorded at its source's own rate (one message per new state), not once per frame."""

    name: str
    prefix: str
    description: str
    t_s: str
    fields: tuple[tuple[str, str, str], ...]
    own_rate: bool = False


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
          ), own_rate=True),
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
OWN_RATE_TOPICS = tuple(t.name for t in ROW_TOPICS if t.own_rate)
"""The row's topics recorded at their source's own rate (the tanker's state: ``rates.tanker_hz``)."""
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
# ---- the frame kernel's own layouts (flightsim.fly.frame), each slot (constant, name with unit, meaning) --------
# x: what the frame reads from JSBSim, the receiver's every frame, the tanker's when it has stepped; each
# slot's meaning is the JSBSim property it is read from (flightsim.fly.loop reads them in this order)
X_RECEIVER = (
    ("LAT", "lat_rad", "position/lat-geod-rad"), ("LON", "lon_rad", "position/long-gc-rad"),
    ("H", "h_ft", "position/h-sl-ft"), ("PHI", "phi_rad", "attitude/phi-rad"),
    ("THETA", "theta_rad", "attitude/theta-rad"), ("PSI", "psi_rad", "attitude/psi-rad"),
    ("ALPHA", "alpha_deg", "aero/alpha-deg"), ("BETA", "beta_deg", "aero/beta-deg"),
    ("VT", "vt_fps", "velocities/vt-fps"), ("VC", "vc_kts", "velocities/vc-kts"), ("MACH", "mach", "velocities/mach"),
    ("NZ", "nz_norm", "accelerations/n-pilot-z-norm"), ("HDOT", "hdot_fps", "velocities/h-dot-fps"),
    ("Q", "q_rps", "velocities/q-rad_sec"), ("R", "r_rps", "velocities/r-rad_sec"),
    ("VN", "vn_fps", "velocities/v-north-fps"), ("VE", "ve_fps", "velocities/v-east-fps"),
    ("HAGL", "hagl_ft", "position/h-agl-ft"), ("FUEL", "fuel_lbs", "propulsion/total-fuel-lbs"),
    ("AX", "ax_fps2", "accelerations/a-pilot-x-ft_sec2"), ("AY", "ay_fps2", "accelerations/a-pilot-y-ft_sec2"),
    ("AZ", "az_fps2", "accelerations/a-pilot-z-ft_sec2"), ("P", "p_rps", "velocities/p-rad_sec"),
    ("QBAR", "qbar_psf", "aero/qbar-psf"), ("T", "t_s", "simulation/sim-time-sec"),
)
X_TANKER = (
    ("T_LAT", "t_lat_rad", "position/lat-geod-rad"), ("T_LON", "t_lon_rad", "position/long-gc-rad"),
    ("T_H", "t_h_ft", "position/h-sl-ft"), ("T_PHI", "t_phi_rad", "attitude/phi-rad"),
    ("T_THETA", "t_theta_rad", "attitude/theta-rad"), ("T_PSI", "t_psi_rad", "attitude/psi-rad"),
    ("T_VT", "t_vt_fps", "velocities/vt-fps"), ("T_HDOT", "t_hdot_fps", "velocities/h-dot-fps"),
    ("T_VN", "t_vn_fps", "velocities/v-north-fps"), ("T_VE", "t_ve_fps", "velocities/v-east-fps"),
    ("T_T", "t_t_s", "simulation/sim-time-sec"),
)
GEO = (  # the fixed data of the flight: local frame, formation point and limits
    ("LAT0", "lat0_rad", "the local frame's origin, geodetic latitude"), ("LON0", "lon0_rad", "its longitude"),
    ("H0", "h0_ft", "its altitude"), ("R_M", "r_m_ft_per_rad", "meridian radius of curvature"),
    ("R_N_COS", "r_n_cos_ft_per_rad", "prime-vertical radius times cos(latitude)"),
    ("OFF_X", "off_x_ft", "formation point from the tanker, north (-aft)"),
    ("OFF_Y", "off_y_ft", "formation point from the tanker, east (right)"),
    ("OFF_Z", "off_z_ft", "formation point from the tanker, down (below)"),
    ("CAPTURE", "capture_ft", "formation.capture_ft"), ("LOST", "lost_ft", "formation.lost_ft"),
    ("RENDEZVOUS_MAX", "rendezvous_max_ft", "formation.rendezvous_max_ft"),
    ("SETTLE", "settle_frames", "frames the pilot holds the trim"), ("THR_TRIM", "throttle_trim", "trimmed throttle"),
    ("DT", "dt_s", "frame time"),
)
FS = (  # what a frame leaves: the controls, the largest error, in formation now / ever
    ("STICK_P", "pitch_stick", "pitch stick to JSBSim"), ("STICK_R", "roll_stick", "roll stick to JSBSim"),
    ("THR", "throttle", "throttle to JSBSim"), ("ERR", "err_max_ft", "the largest formation error"),
    ("INSIDE", "inside", "1 while in formation"), ("CAPTURED", "captured", "1 once in formation"),
)
HAND = (  # a person's hands (flightsim.pilot)
    ("HAND_ON", "on", "1: the hand slots replace the scripted pilot's stick and throttle after the settle"),
    ("HAND_PITCH", "pitch_stick", "the person's pitch stick"), ("HAND_ROLL", "roll_stick", "the person's roll stick"),
    ("HAND_THR", "throttle", "the person's throttle"),
    ("HAND_LOST", "lost", "1: the device is gone (the core gets QBAR_NO_PILOT_PSF and fades)"),
)
STATUS = (  # a frame's status, the first check that holds (FLYING: none)
    ("FLYING", "flying", "go on"), ("NOT_FINITE", "not_finite", "a state not finite"),
    ("GROUND", "ground", "within the ground clearance"), ("DEPARTED", "departed", "alpha, bank or speed out of range"),
    ("NO_FUEL", "no_fuel", "fuel below the reserve"), ("LOST_FORMATION", "lost_formation", "formation lost"),
    ("NO_RENDEZVOUS", "no_rendezvous", "rendezvous failed"),
)
WORK = (  # the parts of the flat buffer frame() runs on, in order
    ("W_X", "x", "X_RECEIVER + X_TANKER"), ("W_GEO", "geo", "GEO"), ("W_FS", "fs", "FS"),
    ("W_G", "g", "the guidance's row"), ("W_OPP", "opp", "the operators' parameters"),
    ("W_OPS", "ops", "the operators' state"), ("W_BUF", "buf", "the operators' delay lines"),
    ("W_NOISE", "noise", "the operators' remnant"), ("W_T", "t_s", "the block's frame times"),
    ("W_U", "u", "the block's cueing inputs"), ("W_ROWS", "rows", "the block's recorded rows"),
    ("W_HAND", "hand", "HAND"),
)
X_NAMES = tuple(name for _, name, _ in X_RECEIVER + X_TANKER)
"""The frame's x, slot by slot (named with units)."""
RECEIVER_READS = tuple(prop for _, _, prop in X_RECEIVER)
TANKER_READS = tuple(prop for _, _, prop in X_TANKER)
"""The JSBSim properties the frame reads, the receiver's every frame and the tanker's when it has stepped,
in the order of x."""
LAYOUTS = (("x", "N_X", X_RECEIVER + X_TANKER), ("geo", "N_GEO", GEO), ("fs", "N_FS", FS),
           ("hand", "N_HAND", HAND), ("status", None, STATUS), ("work buffer", None, WORK))
"""The frame kernel's layouts: (what, its length constant or None, its slots)."""
_GENERATED = Path(__file__).with_name("_rows.py")


def slot_name(topic: Topic, field: str) -> str:
    """The constant naming ``field``'s slot of ``topic`` in the row."""
    return f"{topic.prefix}_{field.upper()}"


def render() -> str:
    """The text of ``flightsim/fly/_rows.py``: every field's slot in the row, and ``N_ROW``."""
    lines = ['"""Generated by ``python -m flightsim.fly.rows`` from ``flightsim.fly.rows`` (``ROW_TOPICS``,',
             '``LAYOUTS``): do not edit.', "",
             "The slot of every recorded field in the frame's row, and of the frame kernel's own layouts.", '"""', ""]
    for t in ROW_TOPICS:
        lines += ["", f"# ---- {t.name}: columns {ROW_SLICES[t.name].start} .. {ROW_SLICES[t.name].stop - 1}"]
        for i, (f, unit, meaning) in enumerate(t.fields):
            line = f"{slot_name(t, f)} = {ROW_SLICES[t.name].start + i}  # {unit}, {meaning}"
            lines += [line] if len(line) <= 120 else [f"# {unit}, {meaning}", line[:line.index("  #")]]
    lines += ["", f"N_ROW = {N_ROW}", ""]
    for what, count, slots in LAYOUTS:
        lines += ["", f"# ---- the frame kernel's {what}"]
        for i, (const, name, meaning) in enumerate(slots):
            line = f"{const} = {i}  # {name}: {meaning}"
            lines += [line] if len(line) <= 120 else [f"# {name}: {meaning}", f"{const} = {i}"]
        if count:
            lines.append(f"{count} = {len(slots)}")
    lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    _GENERATED.write_text(render())
    print(f"wrote {_GENERATED}", file=sys.stderr)
