"""Validated configuration of the motion-base plant and its sensors.

Every default is documented in ``docs/plant.md`` with its origin (thesis
number or stated assumption). Errors name the dotted field
(``plant.pitch_zeta``, ``plant.sensor.noise_v_rms``).
"""

from __future__ import annotations

import dataclasses
import math

from cueing.errors import ConfigError

from cueing.tables import LTI_MAX_ORDER, PLANT_MODEL

PLANT_MODELS = PLANT_MODEL.names

IDENTIFIED_BAND_RAD_S = (2.0 * math.pi * 0.1, 2.0 * math.pi * 25.0)
"""The band the thesis measured the pitch accelerometer path in (Sec. 3.3: "0.1 to 25 Hz"), rad/s."""


# Seeds are stored exactly in a float64 parameter vector.
SEED_LIMIT = 2**53
# Widest A/D converter accepted (a 32-bit step over +-10 V is 5 nV, far below any sensor noise).
ADC_MAX_BITS = 32


def _number(path: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(path, f"expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(path, f"must be finite, got {value!r}")
    return value


def _positive(path: str, value) -> float:
    value = _number(path, value)
    if value <= 0.0:
        raise ConfigError(path, f"must be > 0, got {value!r}")
    return value


def _non_negative(path: str, value) -> float:
    value = _number(path, value)
    if value < 0.0:
        raise ConfigError(path, f"must be >= 0, got {value!r}")
    return value


def _nonzero(path: str, value) -> float:
    value = _number(path, value)
    if value == 0.0:
        raise ConfigError(path, "must not be 0")
    return value


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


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

    sensitivity_v_per_g: float = 0.1
    offset_v: float = 0.0
    bias_v: float = 0.0
    noise_v_rms: float = 5.0e-7
    drift_v_per_sqrt_s: float = 0.0
    height_ft: float = 1.0
    adc_bits: int = 24
    adc_range_v: float = 10.0
    seed: int = 0

    def __post_init__(self):
        p = "plant.sensor."
        _set(self, "sensitivity_v_per_g", _positive(p + "sensitivity_v_per_g", self.sensitivity_v_per_g))
        for name in ("offset_v", "bias_v", "height_ft"):
            _set(self, name, _number(p + name, getattr(self, name)))
        for name in ("noise_v_rms", "drift_v_per_sqrt_s"):
            _set(self, name, _non_negative(p + name, getattr(self, name)))
        _set(self, "adc_range_v", _positive(p + "adc_range_v", self.adc_range_v))
        bits = self.adc_bits
        if isinstance(bits, bool) or not isinstance(bits, int):
            raise ConfigError(p + "adc_bits", f"expected an integer, got {bits!r}")
        if not 0 <= bits <= ADC_MAX_BITS:
            raise ConfigError(p + "adc_bits", f"must be in [0, {ADC_MAX_BITS}] (0: no converter), got {bits!r}")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise ConfigError(p + "seed", f"expected an integer, got {seed!r}")
        if not 0 <= seed < SEED_LIMIT:
            raise ConfigError(p + "seed", f"must be in [0, 2**53), got {seed!r}")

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

    model: str = "rigid-beam"
    pitch_v_per_deg: float = -0.04
    roll_v_per_deg: float = -0.015
    yaw_v_per_deg: float = 0.03
    pitch_wn_rad_s: float = 45.0
    pitch_zeta: float = 0.55
    roll_wn_rad_s: float = 18.0
    roll_zeta: float = 0.2
    yaw_wn_rad_s: float = 17.0
    yaw_zeta: float = 0.15
    pitch_max_deg: float = 20.0
    pitch_min_deg: float = -10.0
    roll_max_deg: float = 20.0
    roll_min_deg: float = -20.0
    yaw_max_deg: float = 20.0
    yaw_min_deg: float = -20.0
    pitch_rate_max_dps: float = 30.0
    roll_rate_max_dps: float = 30.0
    yaw_rate_max_dps: float = 30.0
    arm_ft: float = 12.0
    pilot_height_ft: float = 0.0
    identified_crossover_rad_s: float = 2.0 * math.pi * 0.01
    lti_num: tuple[float, ...] = (-6500.0, 0.0)
    lti_den: tuple[float, ...] = (1.0, 99.0, 6500.0, 200500.0, 4101000.0)
    sensor: SensorConfig = dataclasses.field(default_factory=SensorConfig)

    def __post_init__(self):
        p = "plant."
        if not isinstance(self.model, str) or self.model not in PLANT_MODELS:
            choices = ", ".join(repr(m) for m in PLANT_MODELS)
            raise ConfigError(p + "model", f"must be one of {choices}, got {self.model!r}")
        for name in ("pitch_v_per_deg", "roll_v_per_deg", "yaw_v_per_deg"):
            _set(self, name, _nonzero(p + name, getattr(self, name)))
        for axis in ("pitch", "roll", "yaw"):
            _set(self, f"{axis}_wn_rad_s", _positive(f"{p}{axis}_wn_rad_s", getattr(self, f"{axis}_wn_rad_s")))
            _set(self, f"{axis}_zeta", _positive(f"{p}{axis}_zeta", getattr(self, f"{axis}_zeta")))
            _set(self, f"{axis}_rate_max_dps",
                 _positive(f"{p}{axis}_rate_max_dps", getattr(self, f"{axis}_rate_max_dps")))
            hi = _number(f"{p}{axis}_max_deg", getattr(self, f"{axis}_max_deg"))
            lo = _number(f"{p}{axis}_min_deg", getattr(self, f"{axis}_min_deg"))
            if hi <= 0.0:
                raise ConfigError(f"{p}{axis}_max_deg", f"must be > 0 (neutral inside the travel), got {hi!r}")
            if lo >= 0.0:
                raise ConfigError(f"{p}{axis}_min_deg", f"must be < 0 (neutral inside the travel), got {lo!r}")
            if max(hi, -lo) >= 90.0:
                raise ConfigError(f"{p}{axis}_max_deg" if hi >= 90.0 else f"{p}{axis}_min_deg",
                                  "travel must stay within +-90 deg")
            _set(self, f"{axis}_max_deg", hi)
            _set(self, f"{axis}_min_deg", lo)
        _set(self, "arm_ft", _positive(p + "arm_ft", self.arm_ft))
        _set(self, "pilot_height_ft", _number(p + "pilot_height_ft", self.pilot_height_ft))
        crossover = _non_negative(p + "identified_crossover_rad_s", self.identified_crossover_rad_s)
        if crossover > IDENTIFIED_BAND_RAD_S[0]:
            raise ConfigError(p + "identified_crossover_rad_s",
                              f"must lie below the identified band's lower edge {IDENTIFIED_BAND_RAD_S[0]:.4g} rad/s "
                              f"(0.1 Hz; 0: eq. 3.4 alone), got {crossover!r}")
        _set(self, "identified_crossover_rad_s", crossover)
        num = _coefficients(p + "lti_num", self.lti_num)
        den = _coefficients(p + "lti_den", self.lti_den)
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
        _set(self, "lti_num", num)
        _set(self, "lti_den", den)
        if not isinstance(self.sensor, SensorConfig):
            raise ConfigError(p + "sensor", f"expected a SensorConfig, got {type(self.sensor).__name__}")


def _coefficients(path: str, value) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ConfigError(path, f"expected a list of numbers, got {value!r}")
    if len(value) == 0:
        raise ConfigError(path, "must not be empty")
    return tuple(_number(f"{path}[{i}]", c) for i, c in enumerate(value))
