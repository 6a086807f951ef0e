"""Validated configuration of the motion-base plant and its sensors.

Every default is documented in ``docs/plant.md`` with its origin (thesis
number or stated assumption). Each field declares its allowed values, checked by
``cueing.typedconfig.validate`` as the core's are; errors name the dotted field
(``plant.pitch_zeta``, ``plant.sensor.noise_v_rms``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Literal

from cueing.errors import ConfigError
from cueing.typedconfig import NONNEGATIVE, NONZERO, POSITIVE, Rule, setting, validate, within

from cueing.tables import LTI_MAX_ORDER, PLANT_MODEL

PLANT_MODELS = PLANT_MODEL.names

IDENTIFIED_BAND_RAD_S = (2.0 * math.pi * 0.1, 2.0 * math.pi * 25.0)
"""The band the thesis measured the pitch accelerometer path in (Sec. 3.3: "0.1 to 25 Hz"), rad/s."""


# Seeds are stored exactly in a float64 parameter vector.
SEED_LIMIT = 2**53
# Widest A/D converter accepted (a 32-bit step over +-10 V is 5 nV, far below any sensor noise).
ADC_MAX_BITS = 32

PlantModel = Literal[PLANT_MODELS]
# travel: neutral inside it, and within +-90 deg (the beam kinematics' range)
TRAVEL_MAX = Rule(lo=0.0, hi=90.0, lo_open=True, hi_open=True, note="neutral inside the travel, within +-90 deg")
TRAVEL_MIN = Rule(lo=-90.0, hi=0.0, lo_open=True, hi_open=True, note="neutral inside the travel, within +-90 deg")


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    """Cockpit z accelerometer (axis up in the cab frame) and its A/D converter.

    ``accel_meas_v = Q(offset_v + bias_v + drift(t) + sensitivity_v_per_g * f_up / g + noise)``,
    with ``f_up`` the specific force along the cab up axis (+1 g at rest level),
    ``noise`` white with RMS ``noise_v_rms`` per frame sample, ``drift`` a random
    walk of ``drift_v_per_sqrt_s`` per sqrt(second), both from ``seed``, and Q an
    ``adc_bits`` converter over +-``adc_range_v`` (``adc_bits = 0``: none).
    Defaults: a servo (force-balance) accelerometer of the Q-Flex QA-2000 class
    read by a 24-bit converter (docs/plant.md, "Accelerometer and converter").
    """

    SECTION: ClassVar[str] = "plant.sensor"
    sensitivity_v_per_g: float = setting(0.1, POSITIVE)
    offset_v: float = 0.0
    bias_v: float = 0.0
    noise_v_rms: float = setting(5.0e-7, NONNEGATIVE)
    drift_v_per_sqrt_s: float = setting(0.0, NONNEGATIVE)
    height_ft: float = 1.0
    adc_bits: int = setting(24, within(0, ADC_MAX_BITS, "0: no converter"))
    adc_range_v: float = setting(10.0, POSITIVE)
    seed: int = setting(0, Rule(lo=0, hi=SEED_LIMIT, hi_open=True, note="2**53: stored exactly as a float64"))

    def __post_init__(self):
        validate(self)

    @property
    def adc_lsb_v(self) -> float:
        """Converter step: full span 2 adc_range_v over 2**adc_bits codes (0 without a converter)."""
        return 2.0 * self.adc_range_v / 2**self.adc_bits if self.adc_bits else 0.0


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """Motion base: per-axis servo, travel and rate limits, beam kinematics, sensors.

    ``model`` selects the pitch-axis accelerometer path: ``"rigid-beam"`` (beam
    kinematics of the servo angle), ``"identified"`` (thesis H_xy shape, gain
    calibrated to the beam at 1 Hz, times s/(s + ``identified_crossover_rad_s``):
    a second zero at the origin below the identified band) or ``"lti"``
    (``lti_num``/``lti_den``, pitch command volts -> accelerometer volts, dynamic part;
    default: the thesis tf4 with its sign taken from the -0.04 V/deg wiring).
    ``*_v_per_deg`` is the servo card's view of the command wiring
    (command volts per degree of commanded cab angle).
    """

    SECTION: ClassVar[str] = "plant"
    model: PlantModel = "rigid-beam"
    pitch_v_per_deg: float = setting(-0.04, NONZERO)
    roll_v_per_deg: float = setting(-0.015, NONZERO)
    yaw_v_per_deg: float = setting(0.03, NONZERO)
    pitch_wn_rad_s: float = setting(45.0, POSITIVE)
    pitch_zeta: float = setting(0.55, POSITIVE)
    roll_wn_rad_s: float = setting(18.0, POSITIVE)
    roll_zeta: float = setting(0.2, POSITIVE)
    yaw_wn_rad_s: float = setting(17.0, POSITIVE)
    yaw_zeta: float = setting(0.15, POSITIVE)
    pitch_max_deg: float = setting(20.0, TRAVEL_MAX)
    pitch_min_deg: float = setting(-10.0, TRAVEL_MIN)
    roll_max_deg: float = setting(20.0, TRAVEL_MAX)
    roll_min_deg: float = setting(-20.0, TRAVEL_MIN)
    yaw_max_deg: float = setting(20.0, TRAVEL_MAX)
    yaw_min_deg: float = setting(-20.0, TRAVEL_MIN)
    pitch_rate_max_dps: float = setting(30.0, POSITIVE)
    roll_rate_max_dps: float = setting(30.0, POSITIVE)
    yaw_rate_max_dps: float = setting(30.0, POSITIVE)
    arm_ft: float = setting(12.0, POSITIVE)
    pilot_height_ft: float = 0.0
    identified_crossover_rad_s: float = setting(2.0 * math.pi * 0.01, within(
        0.0, IDENTIFIED_BAND_RAD_S[0], "below the identified band's lower edge, 0.1 Hz; 0: eq. 3.4 alone"))
    lti_num: tuple[float, ...] = (-6500.0, 0.0)
    lti_den: tuple[float, ...] = (1.0, 99.0, 6500.0, 200500.0, 4101000.0)
    sensor: SensorConfig = dataclasses.field(default_factory=SensorConfig)

    def __post_init__(self):
        validate(self)
        p = "plant."
        num, den = self.lti_num, self.lti_den
        for name, c in (("lti_num", num), ("lti_den", den)):
            if len(c) == 0:
                raise ConfigError(p + name, "must not be empty")
        if den[0] == 0.0:
            raise ConfigError(p + "lti_den", "leading coefficient must not be 0")
        if len(den) < 2:
            raise ConfigError(p + "lti_den", "needs at least one pole (two coefficients)")
        if len(den) - 1 > LTI_MAX_ORDER:
            raise ConfigError(p + "lti_den", f"order {len(den) - 1} exceeds the maximum {LTI_MAX_ORDER}")
        if len(num) > len(den):
            raise ConfigError(p + "lti_num", "transfer function must be proper (len(num) <= len(den))")
        if all(c == 0.0 for c in num):
            raise ConfigError(p + "lti_num", "must have a nonzero coefficient")

