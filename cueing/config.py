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

from dataclasses import dataclass, field
from typing import ClassVar, Literal

from cueing.errors import ConfigError
from cueing.mpc.config import MpcConfig
from cueing.plant.config import PlantConfig
from cueing.tables import TiltMode
from cueing.typedconfig import NONNEGATIVE, NONZERO, POSITIVE, Rule, setting, validate, within

from cueing.constants import (ACCEL_JUMP_MAX_FPS2, ACCEL_MAX_FPS2, ACCEL_V_JUMP_MAX_V, ACCEL_V_MAX,
                              FEEDBACK_ANGLE_JUMP_MAX_DEG, FEEDBACK_ANGLE_MAX_DEG, QBAR_JUMP_MAX_PSF,
                              QBAR_MAX_PSF, QBAR_MIN_PSF, ROLL_RATE_JUMP_MAX_DPS, ROLL_RATE_MAX_DPS)
from cueing.constants import G_FPS2, R2D  # noqa: F401  (re-exported)

Algorithm = Literal["CW", "AF1", "AF2"]
THESIS_ALGORITHM = "thesis"
"""The default ``CueingConfig.algorithm``: the thesis core (``cueing.core.THESIS``), the one runners
reach without looking it up (no JIT loaded for it: its drivers are compiled at install)."""


WASHOUT_ORDER = within(1, 3, "1: the thesis's first-order high-pass; 2, 3: Reid & Nahon style")


@dataclass(frozen=True)
class HeaveConfig:
    """Pitch from a_z: classical washout (CW) or acceleration feedback (AF1, AF2)."""

    SECTION: ClassVar[str] = "heave"
    algorithm: Algorithm = "AF1"  # CW: PIMOT 0; AF1: PIMOT 1, OLHP 0; AF2: PIMOT 1, OLHP 1
    sc2: float = setting(0.1, NONNEGATIVE)  # AZSCALE: CW scaling, AF loop-gain scaling
    tau_il_s: float = setting(0.3, POSITIVE)  # HIRATEZ: in-loop (CW: the) high-pass time constant
    tau_ol_s: float = setting(4.0, POSITIVE)  # HIRATEZOL: out-of-loop high-pass (AF2)
    kp: float = setting(1.5, NONNEGATIVE)  # KP
    ki_per_s: float = setting(0.0, NONNEGATIVE)  # KI
    sc1: float = setting(50.0, POSITIVE)  # ACC_SCALE: aircraft a_z to accelerometer scale
    accel_lp_rad_s: float = setting(3.0, POSITIVE)  # LPBF: accelerometer and reference low-pass break
    washout_order: int = setting(1, WASHOUT_ORDER)  # 1 = thesis first-order high-pass; 2, 3 = Reid & Nahon style
    washout_zeta: float = setting(1.0, POSITIVE)  # damping of the second-order factor (orders 2, 3)
    washout_wb_rad_s: float = setting(0.0, NONNEGATIVE)  # extra first-order break (order 3); 0 = 1/tau_il_s

    def __post_init__(self):
        validate(self)

    @property
    def feedback(self) -> bool:
        return self.algorithm != "CW"


@dataclass(frozen=True)
class SurgeConfig:
    """Pitch tilt coordination from a_x (eq. 2.2)."""

    SECTION: ClassVar[str] = "surge"
    scale: float = 0.4  # AXSCALE
    tau_lp_s: float = setting(5.0, POSITIVE)  # LOWRATEX

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class SwayConfig:
    """Yaw from high-passed a_y (eq. 2.3) and roll tilt from low-passed a_y (eq. 2.4)."""

    SECTION: ClassVar[str] = "sway"
    scale: float = 0.1  # AYSCALE
    tau_lp_s: float = setting(5.0, POSITIVE)  # LOWRATEY
    tau_hp_s: float = setting(1.0, POSITIVE)  # HIRATEY
    washout_order: int = setting(1, WASHOUT_ORDER)
    washout_zeta: float = setting(1.0, POSITIVE)
    washout_wb_rad_s: float = setting(0.0, NONNEGATIVE)  # 0 = 1/tau_hp_s

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class RollConfig:
    """Roll from p: scaled, high-passed, integrated once."""

    SECTION: ClassVar[str] = "roll"
    scale: float = 0.15  # PBSCALE
    tau_hp_s: float = setting(1.0, POSITIVE)  # HIRATEPB

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class TiltConfig:
    """Tilt coordination. The printed listing computes but does not add it (and
    Section 4.4.3 removes it for AF), so ``enabled`` is off by default."""

    SECTION: ClassVar[str] = "tilt"
    enabled: bool = False  # add THETMOT/PHIMOT to PITCHPOS/ROLLPOS
    pitch_rate_limit_dps: float = setting(3.0, POSITIVE)  # TLTLIM_TH
    roll_rate_limit_dps: float = setting(3.0, POSITIVE)  # TLTLIM_PH
    mode: TiltMode = "output"  # TLTLIMMODE, coded by cueing.tables.TILT_MODE

    def __post_init__(self):
        validate(self)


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
    qbar_lo_psf: float = setting(134.0, NONNEGATIVE)
    qbar_hi_psf: float = 411.0
    kp_lo: float = setting(2.5, NONNEGATIVE)  # KP_LO
    kp_hi: float = setting(0.6, NONNEGATIVE)  # KP_HI
    sc2_lo: float = setting(0.3, NONNEGATIVE)  # AZSC_200
    sc2_hi: float = setting(0.1, NONNEGATIVE)  # AZSC_500
    listing_constants: bool = True

    def __post_init__(self):
        validate(self)
        if not self.qbar_hi_psf > self.qbar_lo_psf:
            raise ConfigError("schedule.qbar_hi_psf", f"must exceed qbar_lo_psf ({self.qbar_lo_psf}), got {self.qbar_hi_psf}")


@dataclass(frozen=True)
class AccelConfig:
    """Cockpit accelerometer as the core reads it (start-up bias, cos-pitch correction)."""

    SECTION: ClassVar[str] = "accel"
    g_per_v: float = setting(2.0, POSITIVE)  # the code's 1/(0.5 V/g)
    bias_first_frame: int = setting(50, within(0, 100000))  # first bias sample at J = 50
    bias_stride_frames: int = setting(5, within(1, 10000))
    bias_samples: int = setting(8, within(1, 8, "the listing keeps 8 samples"))  # J = 50, 55, ..., 85
    cos_correction: bool = True  # TEST

    def __post_init__(self):
        validate(self)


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
    xmp_ft: float = setting(12.0, POSITIVE)  # XMP: gimbal to pilot station
    qdot_limit_dps2: float = setting(9999.0, POSITIVE)  # QDOTLIM
    rdot_limit_dps2: float = setting(9999.0, POSITIVE)  # RDOTLIM
    pitch_min_deg: float = setting(-25.0, Rule(hi=0.0, hi_open=True, note="the clamps bracket neutral"))
    pitch_max_deg: float = setting(40.0, Rule(lo=0.0, lo_open=True, note="the clamps bracket neutral"))
    roll_max_deg: float = setting(20.0, POSITIVE)
    yaw_max_deg: float = setting(10.0, POSITIVE)
    pitch_v_per_deg: float = setting(-0.04, NONZERO)
    roll_v_per_deg: float = setting(-0.015, NONZERO)
    yaw_v_per_deg: float = setting(0.03, NONZERO)
    volt_limit_v: float = setting(0.999, POSITIVE)
    tau_floor_s: float = setting(0.01, NONNEGATIVE)  # floor on LOWRATE*/HIRATE* (not HIRATEZOL)
    envelope: Literal["travel", "listing"] = "travel"
    travel_margin_deg: float = setting(1.0, NONNEGATIVE)
    brake_accel_dps2: float = setting(20.0, POSITIVE)

    def __post_init__(self):
        validate(self)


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
        validate(self)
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
    hold_timeout_s: float = setting(0.25, NONNEGATIVE)
    fade_rate_dps: float = setting(5.0, POSITIVE)
    fade_accel_dps2: float = setting(10.0, POSITIVE)
    accel_max_fps2: float = setting(ACCEL_MAX_FPS2, POSITIVE)  # |ax|, |ay|, |az|
    roll_rate_max_dps: float = setting(ROLL_RATE_MAX_DPS, POSITIVE)  # |p|
    qbar_min_psf: float = QBAR_MIN_PSF
    qbar_max_psf: float = setting(QBAR_MAX_PSF, POSITIVE)
    angle_max_deg: float = setting(FEEDBACK_ANGLE_MAX_DEG, POSITIVE)  # |measured theta, phi, psi|
    accel_v_max: float = setting(ACCEL_V_MAX, POSITIVE)  # |accelerometer volts|
    accel_jump_fps2: float = setting(ACCEL_JUMP_MAX_FPS2, POSITIVE)  # per frame, each axis
    roll_rate_jump_dps: float = setting(ROLL_RATE_JUMP_MAX_DPS, POSITIVE)  # per frame
    qbar_jump_psf: float = setting(QBAR_JUMP_MAX_PSF, POSITIVE)  # per frame
    angle_jump_deg: float = setting(FEEDBACK_ANGLE_JUMP_MAX_DEG, POSITIVE)  # per frame, each measured angle
    accel_v_jump_v: float = setting(ACCEL_V_JUMP_MAX_V, POSITIVE)  # per frame

    def __post_init__(self):
        validate(self)  # every bound finite: a float setting is, unless its rule admits inf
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
    reference_tau_s: float = setting(60.0, Rule(lo=0.0, lo_open=True, infinite=True, note="inf: the engage value held"))
    neutral_return_rad_s: float = setting(0.15, NONNEGATIVE)
    neutral_return_zeta: float = setting(0.7, POSITIVE)

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class CueingConfig:
    """One complete run configuration: the cueing algorithm on all three axes
    and the motion-base plant it drives (``plant``, see ``cueing.plant``).

    ``algorithm`` names the registered system that cues (``cueing.systems``): "thesis" (the
    thesis core: CW, AF1 or AF2 by ``heave.algorithm``) or "mpc" (``cueing.mpc``, its settings in
    ``mpc``); ``limits``, ``safety`` and ``plant`` hold for every algorithm."""

    SECTION: ClassVar[str] = ""
    name: str = "final"
    description: str = ""
    algorithm: str = THESIS_ALGORITHM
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
    mpc: MpcConfig = field(default_factory=MpcConfig)

    def __post_init__(self):
        validate(self)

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
