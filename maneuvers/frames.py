"""The frame table: one row per frame, one named float64 column per signal.

Every runner (replay, sweep, the JSBSim loop, the recorder) reads and writes
this one shape.  Units are in the column names; body axes are x forward,
y right, z down, and accelerations are specific force, so steady level
flight reads ``az_fps2 = -32.174`` (JSBSim's ``accelerations/a-pilot-z-ft_sec2``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping

import numpy as np

from cueing.constants import G_FPS2
from maneuvers.errors import ManeuverError
"""Standard gravity, ft/s^2."""

INPUT_COLUMNS = ("t_s", "ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")
"""Cueing inputs: frame time, pilot-station specific force, roll rate, dynamic pressure."""

FEEDBACK_COLUMNS = ("theta_meas_deg", "phi_meas_deg", "psi_meas_deg", "accel_meas_v")
"""Measured motion-base feedback: potentiometer angles and the z accelerometer voltage."""

COMMAND_COLUMNS = ("theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg", "pitch_cmd_v", "roll_cmd_v", "yaw_cmd_v")
"""Cueing outputs: commanded cab angles and the servo command voltages."""

TRUTH_COLUMNS = ("az_cab_fps2",)
"""Plant truth: specific force the pilot really feels in the cab (z down)."""


class FrameTable:
    """Ordered named columns of equal length (float64, read-only) plus metadata.

    ``columns`` maps a column name to a 1-D array; the order of the mapping is
    the column order of every file written from the table.  ``metadata`` holds
    MCAP-style named records, each a ``{str: str}`` dict, e.g.
    ``{"config": {"toml": "..."}}``.  The arrays are copied once and marked
    read-only, so tables derived with :meth:`with_columns` can share them.
    """

    __slots__ = ("_cols", "metadata")

    def __init__(self, columns: Mapping[str, Iterable[float]], metadata: Mapping[str, Mapping[str, str]] | None = None):
        cols: dict[str, np.ndarray] = {}
        n = None
        for name, values in columns.items():
            if not isinstance(name, str) or not name.strip() or name != name.strip():
                raise ValueError(f"column name {name!r} must be a non-empty string without surrounding blanks")
            arr = np.array(values, dtype=np.float64)
            if arr.ndim != 1:
                raise ValueError(f"column '{name}' must be 1-D, got shape {arr.shape}")
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                first = next(iter(cols))
                raise ValueError(f"column '{name}' has {arr.shape[0]} values, column '{first}' has {n}")
            arr.setflags(write=False)
            cols[name] = arr
        if not cols:
            raise ValueError("a frame table needs at least one column")
        self._cols = cols
        self.metadata = _check_metadata(metadata or {})

    @classmethod
    def _trusted(cls, cols: dict[str, np.ndarray], metadata: dict[str, dict[str, str]]) -> FrameTable:
        """Build from already-validated read-only arrays without copying."""
        self = cls.__new__(cls)
        self._cols = cols
        self.metadata = metadata
        return self

    @property
    def names(self) -> tuple[str, ...]:
        """Column names in order."""
        return tuple(self._cols)

    @property
    def n_frames(self) -> int:
        """Number of frames (rows)."""
        return next(iter(self._cols.values())).shape[0]

    @property
    def dt_s(self) -> float:
        """Mean frame time from ``t_s``: (t_last - t_first) / (n_frames - 1)."""
        t = self["t_s"]
        if t.shape[0] < 2:
            raise ValueError("frame time needs at least two frames")
        return float((t[-1] - t[0]) / (t.shape[0] - 1))

    def has(self, name: str) -> bool:
        """True if the table has column ``name``."""
        return name in self._cols

    __contains__ = has

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._cols[name]
        except KeyError:
            raise KeyError(f"no column '{name}'; the table has: {', '.join(self._cols)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._cols)

    def items(self) -> Iterator[tuple[str, np.ndarray]]:
        """(name, array) pairs in column order."""
        return iter(self._cols.items())

    def with_columns(self, columns: Mapping[str, Iterable[float]]) -> FrameTable:
        """A new table with ``columns`` replacing same-named ones in place and new ones appended."""
        new = FrameTable(columns)
        if new.n_frames != self.n_frames:
            raise ValueError(f"new columns have {new.n_frames} frames, the table has {self.n_frames}")
        merged = dict(self._cols)
        merged.update(new._cols)
        return FrameTable._trusted(merged, {k: dict(v) for k, v in self.metadata.items()})

    def select(self, names: Iterable[str]) -> FrameTable:
        """A new table with only ``names``, in that order."""
        return FrameTable._trusted({n: self[n] for n in names}, {k: dict(v) for k, v in self.metadata.items()})

    def equals(self, other: FrameTable) -> bool:
        """Bit-for-bit equality: same column order, same bytes in every column, same metadata."""
        return (
            self.names == other.names
            and all(a.tobytes() == other[n].tobytes() for n, a in self._cols.items())
            and self.metadata == other.metadata
        )

    def __repr__(self) -> str:
        return f"FrameTable({self.n_frames} frames: {', '.join(self._cols)})"


def _check_metadata(metadata: Mapping[str, Mapping[str, str]]) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for name, record in metadata.items():
        if not isinstance(name, str) or not isinstance(record, Mapping):
            raise ValueError(f"metadata record {name!r} must be a name mapped to a {{str: str}} dict")
        for k, v in record.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ValueError(f"metadata record '{name}': key {k!r} and value {v!r} must both be strings")
        out[name] = dict(record)
    return out


def level_flight(duration_s: float, rate_hz: float = 60.0, qbar_psf: float = 134.0) -> FrameTable:
    """Trimmed straight and level flight: the base every maneuver is added to.

    ``n = round(duration_s * rate_hz)`` frames at ``t_s = k / rate_hz``,
    k = 0 .. n-1; ``ax = ay = 0``, ``az = -g = -32.174 ft/s^2``, ``p = 0``,
    ``qbar`` constant.  The default 134 psf is the thesis's flight condition I
    (205 KTAS, 2,000 ft).
    """
    for name, value in (("duration_s", duration_s), ("rate_hz", rate_hz), ("qbar_psf", qbar_psf)):
        if not np.isfinite(value):
            raise ManeuverError("level_flight", f"{name} must be finite, got {value}")
    if duration_s <= 0:
        raise ManeuverError("level_flight", f"duration_s must be positive, got {duration_s}")
    if rate_hz <= 0:
        raise ManeuverError("level_flight", f"rate_hz must be positive, got {rate_hz}")
    if qbar_psf < 0:
        raise ManeuverError("level_flight", f"qbar_psf must not be negative, got {qbar_psf}")
    n = int(round(duration_s * rate_hz))
    if n < 2:
        raise ManeuverError("level_flight", f"duration_s={duration_s} at rate_hz={rate_hz} gives {n} frame(s); need at least 2")
    zeros = np.zeros(n)
    return FrameTable(
        {
            "t_s": np.arange(n) / rate_hz,
            "ax_fps2": zeros,
            "ay_fps2": zeros,
            "az_fps2": np.full(n, -G_FPS2),
            "p_dps": zeros,
            "qbar_psf": np.full(n, float(qbar_psf)),
        }
    )
