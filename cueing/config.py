"""The cueing configuration: every parameter of the thesis algorithm, typed.

Defaults are the listing's (``VPI_MOTION``, App. A.2 of Gutridge's thesis),
which is the thesis's final choice: AF1, tau_IL = 0.3 s, KP scheduled from 2.5
at 134 psf to 0.6 at 411 psf. Field names carry units; each field's comment
names the listing variable it stands for.

Beyond the thesis (each off by default): washout order 2 and 3, anti-windup,
soft-limit tables, tilt coordination added to the commands, exact gain-schedule
line, and the listing's own start-up values (``options.startup = "listing"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Literal

from cueing.errors import ConfigError
from cueing.plant.config import PlantConfig
from cueing.tables import TiltMode
from cueing.typedconfig import check_nonnegative, check_positive, check_range

from cueing.constants import (ACCEL_JUMP_MAX_FPS2, ACCEL_MAX_FPS2, ACCEL_V_JUMP_MAX_V, ACCEL_V_MAX,
                              FEEDBACK_ANGLE_JUMP_MAX_DEG, FEEDBACK_ANGLE_MAX_DEG, QBAR_JUMP_MAX_PSF,
                              QBAR_MAX_PSF, QBAR_MIN_PSF, ROLL_RATE_JUMP_MAX_DPS, ROLL_RATE_MAX_DPS)
from cueing.constants import G_FPS2, R2D  # noqa: F401  (re-exported)

Algorithm = Literal["CW", "AF1", "AF2"]


def _check_washout(obj, order_name: str = "washout_order") -> None:
    if getattr(obj, order_name) not in (1, 2, 3):
        raise ConfigError(f"{obj.SECTION}.{order_name}", f"must be 1, 2 or 3, got {getattr(obj, order_name)!r}")
    check_positive(obj, "washout_zeta")
    check_nonnegative(obj, "washout_wb_rad_s")


@dataclass(frozen=True)
class HeaveConfig:
    """Pitch from a_z: classical washout (CW) or acceleration feedback (AF1, AF2)."""

    SECTION: ClassVar[str] = "heave"
    algorithm: Algorithm = "AF1"  # CW: PIMOT 0; AF1: PIMOT 1, OLHP 0; AF2: PIMOT 1, OLHP 1
    sc2: float = 0.1  # AZSCALE: CW scaling, AF loop-gain scaling
    tau_il_s: float = 0.3  # HIRATEZ: in-loop (CW: the) high-pass time constant
    tau_ol_s: float = 4.0  # HIRATEZOL: out-of-loop high-pass (AF2)
    kp: float = 1.5  # KP
    ki_per_s: float = 0.0  # KI
    sc1: float = 50.0  # ACC_SCALE: aircraft a_z to accelerometer scale
    accel_lp_rad_s: float = 3.0  # LPBF: accelerometer and reference low-pass break
    washout_order: int = 1  # 1 = thesis first-order high-pass; 2, 3 = Reid & Nahon style
    washout_zeta: float = 1.0  # damping of the second-order factor (orders 2, 3)
    washout_wb_rad_s: float = 0.0  # extra first-order break (order 3); 0 = 1/tau_il_s

    def __post_init__(self):
        check_positive(self, "tau_il_s", "tau_ol_s", "sc1", "accel_lp_rad_s")
        check_nonnegative(self, "sc2", "kp", "ki_per_s")
        _check_washout(self)

    @property
    def feedback(self) -> bool:
        return self.algorithm != "CW"


@dataclass(frozen=True)
class SurgeConfig:
    """Pitch tilt coordination from a_x (eq. 2.2)."""

    SECTION: ClassVar[str] = "surge"
    scale: float = 0.4  # AXSCALE
    tau_lp_s: float = 5.0  # LOWRATEX

    def __post_init__(self):
        check_positive(self, "tau_lp_s")


@dataclass(frozen=True)
class SwayConfig:
    """Yaw from high-passed a_y (eq. 2.3) and roll tilt from low-passed a_y (eq. 2.4)."""

    SECTION: ClassVar[str] = "sway"
    scale: float = 0.1  # AYSCALE
    tau_lp_s: float = 5.0  # LOWRATEY
    tau_hp_s: float = 1.0  # HIRATEY
    washout_order: int = 1
    washout_zeta: float = 1.0
    washout_wb_rad_s: float = 0.0  # 0 = 1/tau_hp_s

    def __post_init__(self):
        check_positive(self, "tau_lp_s", "tau_hp_s")
        _check_washout(self)


@dataclass(frozen=True)
class RollConfig:
    """Roll from p: scaled, high-passed, integrated once."""

    SECTION: ClassVar[str] = "roll"
    scale: float = 0.15  # PBSCALE
    tau_hp_s: float = 1.0  # HIRATEPB

    def __post_init__(self):
        check_positive(self, "tau_hp_s")


@dataclass(frozen=True)
class TiltConfig:
    """Tilt coordination. The printed listing computes but does not add it (and
    Section 4.4.3 removes it for AF), so ``enabled`` is off by default."""

    SECTION: ClassVar[str] = "tilt"
    enabled: bool = False  # add THETMOT/PHIMOT to PITCHPOS/ROLLPOS
    pitch_rate_limit_dps: float = 3.0  # TLTLIM_TH
    roll_rate_limit_dps: float = 3.0  # TLTLIM_PH
    mode: TiltMode = "output"  # TLTLIMMODE, coded by cueing.tables.TILT_MODE

    def __post_init__(self):
        check_positive(self, "pitch_rate_limit_dps", "roll_rate_limit_dps")


@dataclass(frozen=True)
class ScheduleConfig:
    """Gain scheduling on qbar (ADAPT): KP for AF, Sc2 for CW (Section 5.5.2).

    A line through (qbar_lo_psf, lo) and (qbar_hi_psf, hi), held above
    qbar_hi_psf, not floored below qbar_lo_psf, unchanged at exactly qbar_hi_psf.
    ``listing_constants`` keeps the listing's rounded intercept coefficients
    (1.484, 0.484) instead of the exact line's (1.48375, 0.48375).
    """

    SECTION: ClassVar[str] = "schedule"
    enabled: bool = True  # ADAPT
    qbar_lo_psf: float = 134.0
    qbar_hi_psf: float = 411.0
    kp_lo: float = 2.5  # KP_LO
    kp_hi: float = 0.6  # KP_HI
    sc2_lo: float = 0.3  # AZSC_200
    sc2_hi: float = 0.1  # AZSC_500
    listing_constants: bool = True

    def __post_init__(self):
        check_nonnegative(self, "qbar_lo_psf", "kp_lo", "kp_hi", "sc2_lo", "sc2_hi")
        if not self.qbar_hi_psf > self.qbar_lo_psf:
            raise ConfigError("schedule.qbar_hi_psf", f"must exceed qbar_lo_psf ({self.qbar_lo_psf}), got {self.qbar_hi_psf}")


@dataclass(frozen=True)
class AccelConfig:
    """Cockpit accelerometer as the core reads it (start-up bias, cos-pitch correction)."""

    SECTION: ClassVar[str] = "accel"
    g_per_v: float = 2.0  # the code's 1/(0.5 V/g)
    bias_first_frame: int = 50  # first bias sample at J = 50
    bias_stride_frames: int = 5
    bias_samples: int = 8  # J = 50, 55, ..., 85
    cos_correction: bool = True  # TEST

    def __post_init__(self):
        check_positive(self, "g_per_v")
        check_range(self, "bias_first_frame", 0, 100000)
        check_range(self, "bias_stride_frames", 1, 10000)
        check_range(self, "bias_samples", 1, 8)


@dataclass(frozen=True)
class LimitsConfig:
    """Geometry, the command clamps and the volt I/O scaling.

    ``envelope``: "travel" (default) keeps every command inside the plant's
    travel less ``travel_margin_deg`` (and inside the clamps below, whichever
    is tighter), and brakes each axis toward its limit at no more than
    ``brake_accel_dps2``: the rate is limited to the speed that can still stop
    before the limit, so the cab neither drives into a stop nor jolts on
    leaving it. "listing": the clamps below as hard clamps (the listing's
    [-25, 40], +-20, +-10 deg), outside the plant's -10/+20 deg pitch travel.
    """

    SECTION: ClassVar[str] = "limits"
    xmp_ft: float = 12.0  # XMP: gimbal to pilot station
    qdot_limit_dps2: float = 9999.0  # QDOTLIM
    rdot_limit_dps2: float = 9999.0  # RDOTLIM
    pitch_min_deg: float = -25.0
    pitch_max_deg: float = 40.0
    roll_max_deg: float = 20.0
    yaw_max_deg: float = 10.0
    pitch_v_per_deg: float = -0.04
    roll_v_per_deg: float = -0.015
    yaw_v_per_deg: float = 0.03
    volt_limit_v: float = 0.999
    tau_floor_s: float = 0.01  # floor on LOWRATE*/HIRATE* (not HIRATEZOL)
    envelope: Literal["travel", "listing"] = "travel"
    travel_margin_deg: float = 1.0
    brake_accel_dps2: float = 20.0

    def __post_init__(self):
        check_positive(self, "xmp_ft", "qdot_limit_dps2", "rdot_limit_dps2", "roll_max_deg", "yaw_max_deg",
                       "volt_limit_v", "brake_accel_dps2")
        check_nonnegative(self, "tau_floor_s", "travel_margin_deg")
        if not self.pitch_min_deg < 0.0 < self.pitch_max_deg:
            raise ConfigError("limits.pitch_min_deg", "pitch clamps must bracket 0 (min < 0 < max)")
        for n in ("pitch_v_per_deg", "roll_v_per_deg", "yaw_v_per_deg"):
            if getattr(self, n) == 0.0:
                raise ConfigError(f"limits.{n}", "must be nonzero")


SOFTLIMIT_MAX_POINTS = 8


def _check_table(section: str, name: str, table: tuple) -> None:
    if len(table) == 0:
        return
    if len(table) < 2 or len(table) > SOFTLIMIT_MAX_POINTS:
        raise ConfigError(f"{section}.{name}", f"needs 2 to {SOFTLIMIT_MAX_POINTS} [deg, factor] points, got {len(table)}")
    xs = [p[0] for p in table]
    if any(b <= a for a, b in zip(xs, xs[1:])):
        raise ConfigError(f"{section}.{name}", "positions must increase strictly")
    if any(not 0.0 <= p[1] <= 1.0 for p in table):
        raise ConfigError(f"{section}.{name}", "factors must lie in [0, 1]")


@dataclass(frozen=True)
class SoftLimitConfig:
    """Soft-limit tables in place of the listing's ``*_FTP`` look-ups: a factor
    in [0, 1] against measured position (deg), linear between points, held
    beyond the ends. Empty (default, thesis-faithful) = factor 1."""

    SECTION: ClassVar[str] = "softlimit"
    pitch_up: tuple[tuple[float, float], ...] = ()  # QDOTPOS_FTP: used when QDOTMOT > 0
    pitch_down: tuple[tuple[float, float], ...] = ()  # QDOTNEG_FTP
    roll: tuple[tuple[float, float], ...] = ()  # PDOTCUE_FTP
    yaw: tuple[tuple[float, float], ...] = ()  # RDOTCUE_FTP

    def __post_init__(self):
        for n in ("pitch_up", "pitch_down", "roll", "yaw"):
            _check_table(self.SECTION, n, getattr(self, n))


@dataclass(frozen=True)
class SafetyConfig:
    """Always-on envelope: an input that is non-finite, outside its plausible
    range, or changes by more than its plausible jump in one frame (relative to
    the last good value, the allowance growing by one jump per held frame) is
    replaced by the last good one; past ``hold_timeout_s`` the core latches a
    fault and fades every axis to neutral within the rate and acceleration
    limits (reset to resume). Defaults: ``cueing.constants``."""

    SECTION: ClassVar[str] = "safety"
    hold_timeout_s: float = 0.25
    fade_rate_dps: float = 5.0
    fade_accel_dps2: float = 10.0
    accel_max_fps2: float = ACCEL_MAX_FPS2  # |ax|, |ay|, |az|
    roll_rate_max_dps: float = ROLL_RATE_MAX_DPS  # |p|
    qbar_min_psf: float = QBAR_MIN_PSF
    qbar_max_psf: float = QBAR_MAX_PSF
    angle_max_deg: float = FEEDBACK_ANGLE_MAX_DEG  # |measured theta, phi, psi|
    accel_v_max: float = ACCEL_V_MAX  # |accelerometer volts|
    accel_jump_fps2: float = ACCEL_JUMP_MAX_FPS2  # per frame, each axis
    roll_rate_jump_dps: float = ROLL_RATE_JUMP_MAX_DPS  # per frame
    qbar_jump_psf: float = QBAR_JUMP_MAX_PSF  # per frame
    angle_jump_deg: float = FEEDBACK_ANGLE_JUMP_MAX_DEG  # per frame, each measured angle
    accel_v_jump_v: float = ACCEL_V_JUMP_MAX_V  # per frame

    def __post_init__(self):
        check_nonnegative(self, "hold_timeout_s")
        check_positive(self, "fade_rate_dps", "fade_accel_dps2")
        bounds = ("accel_max_fps2", "roll_rate_max_dps", "qbar_max_psf", "angle_max_deg", "accel_v_max",
                  "accel_jump_fps2", "roll_rate_jump_dps", "qbar_jump_psf", "angle_jump_deg", "accel_v_jump_v")
        check_positive(self, *bounds)
        for name in bounds + ("qbar_min_psf",):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"safety.{name}", f"must be finite (a bound), got {getattr(self, name)!r}")
        if not self.qbar_min_psf < self.qbar_max_psf:
            raise ConfigError("safety.qbar_min_psf",
                              f"must be below qbar_max_psf = {self.qbar_max_psf!r}, got {self.qbar_min_psf!r}")


@dataclass(frozen=True)
class OptionsConfig:
    """Project options beyond the thesis (cueing-frame-spec "Deviations").

    ``reference``: "engage" (default) forms the heave input as a_z less a
    reference a_ref that starts at the first good a_z (the trim at engage,
    -g cos(alpha) in level flight) and re-centres on a_z as a first-order lag,
    a_ref = 1/(tau_ref s + 1) a_z (forward Euler), so a trim change (fuel, a
    climb) is washed out over ``reference_tau_s`` instead of ramping the
    double integrators; "listing" keeps the listing's AZP/g + 1 (AF) and
    AZSCALE AZP (CW). ``reference_tau_s = inf`` holds the engage value.

    ``neutral_return_rad_s`` (w_r, 0: the listing) and ``neutral_return_zeta``
    (z_r) make the pitch and yaw position integrators return to neutral:
    theta_HI = 1/(s^2 + 2 z_r w_r s + w_r^2) qdot instead of 1/s^2, so the
    heave chain a_z -> cab acceleration is the washout times
    s^2/(s^2 + 2 z_r w_r s + w_r^2): a sustained a_z leaves no position offset
    and no ramp (w_r 0.15 rad/s, z_r 0.7: gain 1.00, phase +12 deg at 1 rad/s).
    """

    SECTION: ClassVar[str] = "options"
    startup: Literal["settled", "listing"] = "settled"  # see cueing-frame-spec "Deviations"
    anti_windup: bool = False  # position integrators behind the clamps, error integral when KI > 0
    reference: Literal["engage", "listing"] = "engage"
    reference_tau_s: float = 60.0
    neutral_return_rad_s: float = 0.15
    neutral_return_zeta: float = 0.7

    def __post_init__(self):
        check_positive(self, "reference_tau_s", "neutral_return_zeta")
        check_nonnegative(self, "neutral_return_rad_s")


@dataclass(frozen=True)
class CueingConfig:
    """One complete run configuration: the cueing algorithm on all three axes
    and the motion-base plant it drives (``plant``, see ``cueing.plant``)."""

    name: str = "final"
    description: str = ""
    heave: HeaveConfig = field(default_factory=HeaveConfig)
    surge: SurgeConfig = field(default_factory=SurgeConfig)
    sway: SwayConfig = field(default_factory=SwayConfig)
    roll: RollConfig = field(default_factory=RollConfig)
    tilt: TiltConfig = field(default_factory=TiltConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    accel: AccelConfig = field(default_factory=AccelConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    softlimit: SoftLimitConfig = field(default_factory=SoftLimitConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    options: OptionsConfig = field(default_factory=OptionsConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)

    def command_limits(self) -> tuple[float, float, float, float]:
        """The core's command envelope (pitch min, pitch max, roll +-max, yaw +-max; deg):
        the clamps of ``limits``, and with ``limits.envelope = "travel"`` no further
        than the plant's travel less ``limits.travel_margin_deg``."""
        lim, pl = self.limits, self.plant
        if lim.envelope == "listing":
            return lim.pitch_min_deg, lim.pitch_max_deg, lim.roll_max_deg, lim.yaw_max_deg
        m = lim.travel_margin_deg
        out = (max(lim.pitch_min_deg, pl.pitch_min_deg + m), min(lim.pitch_max_deg, pl.pitch_max_deg - m),
               min(lim.roll_max_deg, -pl.roll_min_deg - m, pl.roll_max_deg - m),
               min(lim.yaw_max_deg, -pl.yaw_min_deg - m, pl.yaw_max_deg - m))
        if not (out[0] < 0.0 < out[1] and out[2] > 0.0 and out[3] > 0.0):
            raise ConfigError("limits.travel_margin_deg", f"{m} deg leaves no travel around neutral")
        return out
