"""The live 3D scene: the tanker at the origin, the receiver at its place behind it, and the motion base's cab.

Frame ``tanker``: origin at the tanker, axes north, west, up (m), so the panel follows the
formation. An aircraft's attitude (JSBSim Euler angles psi, theta, phi: body x forward, y right, z
down in north-east-down) becomes a quaternion in north-west-up by conjugation with the half turn
about north: q_NED = (w, x, y, z) gives q_NWU = (w, x, -y, -z). The receiver sits at its offset from
the tanker, north = dlat R_M, east = dlon R_N cos(lat), up = dalt, with the meridian and
prime-vertical radii of the flight's local frame (``flightsim.fly.geometry.LocalFrame``, at the
receiver's start). The cab, a box above the receiver drawn with the base's measured pitch and roll
(theta_meas, phi_meas, level otherwise), turns red while any axis is at a command clamp or the cab
at a travel stop (``LimitCounter.hits``).
"""

from __future__ import annotations

import math

import foxglove.messages as fm

FT_TO_M = 0.3048
FRAME_ID = "tanker"
CAB_ABOVE_M = 12.0
"""Height of the cab's box above the receiver (m), clear of its wings."""
# boxes (m): fuselage length, width, height; wing chord, span, thickness
RECEIVER_BOXES = ((17.1, 1.8, 2.0), (4.0, 12.3, 0.3))   # F/A-18
TANKER_BOXES = ((61.6, 6.0, 6.5), (9.0, 51.7, 0.8))     # MD-11
CAB_BOX = (3.0, 2.0, 2.0)
COLORS = {"receiver": (0.2, 0.5, 1.0), "tanker": (0.6, 0.6, 0.6), "cab": (0.1, 0.8, 0.3), "stop": (0.95, 0.1, 0.1)}


def quaternion_nwu(phi_deg: float, theta_deg: float, psi_deg: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the body-to-NWU rotation of the Euler angles (z-y-x: yaw psi, pitch theta, roll phi)."""
    h, t, f = (math.radians(a) / 2 for a in (psi_deg, theta_deg, phi_deg))
    ch, sh, ct, st, cf, sf = math.cos(h), math.sin(h), math.cos(t), math.sin(t), math.cos(f), math.sin(f)
    w = cf * ct * ch + sf * st * sh
    x = sf * ct * ch - cf * st * sh
    y = cf * st * ch + sf * ct * sh
    z = cf * ct * sh - sf * st * ch
    return w, x, -y, -z


def offset_nwu_m(at, origin, radii_ft: tuple[float, float]) -> tuple[float, float, float]:
    """Position (m) north, west, up of ``at`` (lat_deg, lon_deg, alt_ft) from ``origin`` (the same);
    ``radii_ft``: the local frame's R_M and R_N cos(lat) (``LocalFrame.r_m_ft``, ``r_n_cos_ft``)."""
    north = math.radians(at[0] - origin[0]) * radii_ft[0]
    east = math.radians(at[1] - origin[1]) * radii_ft[1]
    return north * FT_TO_M, -east * FT_TO_M, (at[2] - origin[2]) * FT_TO_M


def _boxes(position, q, boxes, color) -> list:
    pose = fm.Pose(position=fm.Vector3(x=position[0], y=position[1], z=position[2]),
                   orientation=fm.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3]))
    c = fm.Color(r=color[0], g=color[1], b=color[2], a=1.0)
    return [fm.CubePrimitive(pose=pose, size=fm.Vector3(x=s[0], y=s[1], z=s[2]), color=c) for s in boxes]


def scene(t: fm.Timestamp, receiver, tanker, cab_deg: tuple[float, float], at_limit: bool,
          radii_ft: tuple[float, float]) -> fm.SceneUpdate:
    """One frame's scene. ``receiver``, ``tanker``: (lat_deg, lon_deg, alt_ft, phi_deg, theta_deg, psi_deg);
    ``cab_deg``: the cab's measured (pitch, roll); ``radii_ft`` as :func:`offset_nwu_m`'s."""
    pos = offset_nwu_m(receiver[:3], tanker[:3], radii_ft)
    cab_pos = (pos[0], pos[1], pos[2] + CAB_ABOVE_M)
    entities = [
        fm.SceneEntity(timestamp=t, frame_id=FRAME_ID, id="tanker",
                       cubes=_boxes((0.0, 0.0, 0.0), quaternion_nwu(*tanker[3:6]), TANKER_BOXES, COLORS["tanker"])),
        fm.SceneEntity(timestamp=t, frame_id=FRAME_ID, id="receiver",
                       cubes=_boxes(pos, quaternion_nwu(*receiver[3:6]), RECEIVER_BOXES, COLORS["receiver"])),
        fm.SceneEntity(timestamp=t, frame_id=FRAME_ID, id="cab",
                       cubes=_boxes(cab_pos, quaternion_nwu(cab_deg[1], cab_deg[0], 0.0), (CAB_BOX,),
                                    COLORS["stop" if at_limit else "cab"])),
    ]
    return fm.SceneUpdate(entities=entities)
