"""Settings of the model-predictive cueing algorithm (the ``[mpc]`` section; ``algorithm = "mpc"``).

Units in the names; weights are per squared unit of what they weigh. The plant model, its travel,
rate and acceleration limits, the input bounds and the safety envelope come from the rest of the
configuration (``plant``, ``limits``, ``safety``), as for the thesis core.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from cueing.errors import ConfigError
from cueing.typedconfig import NONNEGATIVE, POSITIVE, setting, validate, within

Solver = Literal["daqp", "osqp", "proxsuite"]


@dataclass(frozen=True)
class MpcConfig:
    """Horizon, weights, constraints' slack and solver of the MPC cueing algorithm."""

    SECTION: ClassVar[str] = "mpc"
    horizon_s: float = setting(10.0, POSITIVE)  # prediction horizon
    steps: int = setting(40, within(1, 400))  # prediction steps over the horizon
    moves: int = setting(10, within(1, 400))  # free command moves (move blocking), <= steps
    preview_s: float = setting(0.0, NONNEGATIVE)  # replay only: the history's future as the reference
    az_gain: float = setting(0.01, NONNEGATIVE)  # wanted cab / aircraft a_z deviation (its high-passed part)
    az_washout_rad_s: float = setting(0.5, NONNEGATIVE)  # first-order high-pass of the a_z reference (0: none)
    az_weight: float = setting(1.0, NONNEGATIVE)  # on the a_z error, per (ft/s^2)^2
    ay_gain: float = setting(0.5, NONNEGATIVE)  # wanted cab / aircraft a_y
    ay_weight: float = setting(1.0, NONNEGATIVE)  # per (ft/s^2)^2
    p_gain: float = setting(0.15, NONNEGATIVE)  # wanted cab / aircraft roll rate
    p_weight: float = setting(0.01, NONNEGATIVE)  # per (deg/s)^2
    effort_weight: float = setting(1e-3, NONNEGATIVE)  # on the command accelerations, per (deg/s^2)^2 per step
    neutral_weight: float = setting(3e-6, NONNEGATIVE)  # pull of the predicted angles to neutral, per deg^2
    rate_weight: float = setting(1e-5, NONNEGATIVE)  # on the predicted command rates, per (deg/s)^2
    limit_margin_deg: float = setting(0.5, NONNEGATIVE)  # constraints this far inside the command envelope
    rate_margin_dps: float = setting(3.0, NONNEGATIVE)  # constraints this far inside the plant's rate limits
    accel_max_dps2: float = setting(200.0, POSITIVE)  # cab angular acceleration limit, pitch and roll
    slack_weight: float = setting(1e4, POSITIVE)  # on the squared constraint slack (a solve never fails)
    perception: bool = False  # a_z and p errors weighed after the otolith/canal models the metrics use
    solver: Solver = "daqp"
    max_iter: int = setting(200, within(1, 100000))  # solver iteration bound
    budget_ms: float = setting(2.0, POSITIVE)  # realtime: a solve longer than this is an overrun

    def __post_init__(self):
        validate(self)
        if self.moves > self.steps:
            raise ConfigError("mpc.moves", f"must not exceed mpc.steps = {self.steps}, got {self.moves}")
