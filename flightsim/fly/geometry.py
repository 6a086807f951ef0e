"""Positions of the formation in a local flat-earth frame.

North/east/down feet from an origin (the receiver's start), from JSBSim's
geodetic position by the WGS-84 radii of curvature at the origin:

    north = (lat - lat0) R_M,   east = (lon - lon0) R_N cos(lat0),   down = -(h - h0)
    R_M = a (1 - e^2) / (1 - e^2 sin^2 lat0)^1.5,   R_N = a / (1 - e^2 sin^2 lat0)^0.5

Over the few nautical miles of a rendezvous the flat-earth error is below a foot
per nautical mile. The formation frame is the tanker's reference track: x along
the track (forward), y to its right, z down; its errors are the receiver's
position less the formation point, in that frame.
"""

from __future__ import annotations

import math

from cueing.constants import M_PER_FT

A_FT = 6378137.0 / M_PER_FT         # WGS-84 semi-major axis
E2 = 6.69437999014e-3              # WGS-84 first eccentricity squared


class LocalFrame:
    """Geodetic (rad, rad, ft) to local north/east/down feet about an origin."""

    def __init__(self, lat0_rad: float, lon0_rad: float, h0_ft: float) -> None:
        s2 = math.sin(lat0_rad) ** 2
        self.lat0_rad, self.lon0_rad, self.h0_ft = lat0_rad, lon0_rad, h0_ft
        self.r_m_ft = A_FT * (1.0 - E2) / (1.0 - E2 * s2) ** 1.5
        self.r_n_cos_ft = A_FT / math.sqrt(1.0 - E2 * s2) * math.cos(lat0_rad)

    def ned_ft(self, lat_rad: float, lon_rad: float, h_ft: float) -> tuple[float, float, float]:
        return ((lat_rad - self.lat0_rad) * self.r_m_ft, (lon_rad - self.lon0_rad) * self.r_n_cos_ft,
                self.h0_ft - h_ft)

    def geodetic(self, north_ft: float, east_ft: float, down_ft: float) -> tuple[float, float, float]:
        """The inverse: local feet to (lat rad, lon rad, altitude ft)."""
        return (self.lat0_rad + north_ft / self.r_m_ft, self.lon0_rad + east_ft / self.r_n_cos_ft,
                self.h0_ft - down_ft)


def track_axes(track_deg: float) -> tuple[float, float]:
    """(cos, sin) of a track angle from north, clockwise positive."""
    t = math.radians(track_deg)
    return math.cos(t), math.sin(t)
