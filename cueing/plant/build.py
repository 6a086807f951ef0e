"""Build a plant: continuous models, their ZOH discretisation, the parameter vector."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import math
import os
import warnings
from pathlib import Path

import numpy as np

from cueing import _numba_cache_dir
from cueing.errors import ConfigError
from cueing.constants import D2R, G_FPS2
from cueing.plant import layout as L
from cueing.plant.config import LTI_MAX_ORDER, PlantConfig

# Thesis App. B tf4 (FR2TF.m K = 6500, wn = 45, zeta = 1.1/2, as printed by ClassicalPI.m).
HXY_NUM = (6500.0, 0.0)
HXY_DEN = (1.0, 99.0, 6500.0, 200500.0, 4101000.0)
# Frequency at which the identified model's gain is matched to the beam kinematics.
CALIBRATION_RAD_S = 2.0 * math.pi



def zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: [Ad Bd; 0 I] = expm([A B; 0 0] dt)."""
    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = expm(big * dt_s)
    return e[:n, :n], e[:n, n:]


def expm(x: np.ndarray) -> np.ndarray:
    """scipy.linalg.expm(x) (Pade, scaling and squaring: a well-kept implementation), memoised on disk.

    Importing scipy.linalg costs 0.3-0.5 s, more than the whole replay it
    serves, so each result is kept as ``expm-<hash of x>.npy`` in the numba
    cache folder of these sources (``cueing``: cleaned with it); a warm run
    loads the exact float64 scipy returned and never imports scipy. Without
    a writable cache it just computes.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    key = hashlib.sha256(repr(x.shape).encode() + x.tobytes()).hexdigest()[:32]
    folder = Path(os.environ.get("NUMBA_CACHE_DIR") or _numba_cache_dir()) / "expm"
    path = folder / f"expm-{key}.npy"
    try:
        e = np.load(path, allow_pickle=False)
        if e.shape == x.shape and e.dtype == np.float64:
            return e
    except (OSError, ValueError):  # not cached yet, or a damaged entry: recompute and replace it
        pass
    import scipy.linalg

    e = scipy.linalg.expm(x)
    tmp = folder / f".expm-{key}-{os.getpid()}.tmp"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            np.save(f, e, allow_pickle=False)
        os.replace(tmp, path)  # whole or not at all, for concurrent runs
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return e


def servo2(wn: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """x = [angle, rate]: angle'' = wn^2 (u - angle) - 2 zeta wn angle'."""
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    b = np.array([[0.0], [wn * wn]])
    return a, b


def pitch_servo4(wn: float, zeta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cascade of two servo2 sections: theta/theta_c = wn^4/(s^2 + 2 zeta wn s + wn^2)^2.

    Returns (A, B, C_alpha) with C_alpha x = theta'' (the angular acceleration).
    """
    a1, b1 = servo2(wn, zeta)
    a = np.zeros((4, 4))
    a[:2, :2] = a1
    a[2:, 2:] = a1
    a[3, 0] = wn * wn
    b = np.zeros((4, 1))
    b[:2] = b1
    c_alpha = np.array([wn * wn, 0.0, -wn * wn, -2.0 * zeta * wn])
    return a, b, c_alpha


def rigid_beam_accel_tf(cfg: PlantConfig) -> tuple[np.ndarray, np.ndarray]:
    """Small-signal pitch command volts -> accelerometer volts of the rigid beam.

    G(s) = (S/g) L (pi/180) / (V/deg) * s^2 wn^4 / (s^2 + 2 zeta wn s + wn^2)^2
    (the h theta'^2 term is second order and drops out at small signal).
    """
    wn, z = cfg.pitch_wn_rad_s, cfg.pitch_zeta
    k = cfg.sensor.sensitivity_v_per_g / G_FPS2 * cfg.arm_ft * D2R / cfg.pitch_v_per_deg
    pair = np.array([1.0, 2.0 * z * wn, wn * wn])
    return np.array([k * wn**4, 0.0, 0.0]), np.polymul(pair, pair)


def identified_band_tf(cfg: PlantConfig) -> tuple[np.ndarray, np.ndarray]:
    """Thesis H_xy shape K s / (s^4 + 99 s^3 + 6500 s^2 + 200500 s + 4101000), gain calibrated: the
    identified model inside the band it was measured in (0.1-25 Hz).

    |K| makes |H(j 2 pi)| equal the rigid beam's |G(j 2 pi)|; the sign of K is the
    sign of the beam gain (the wiring's V/deg), so that the cab first moves the way
    the beam's does (``cue_sign``).
    """
    s = 1j * CALIBRATION_RAD_S
    num_b, den_b = rigid_beam_accel_tf(cfg)
    beam = abs(np.polyval(num_b, s) / np.polyval(den_b, s))
    thesis = abs(np.polyval(HXY_NUM, s) / np.polyval(HXY_DEN, s))
    k = math.copysign(HXY_NUM[0] * beam / thesis, cfg.pitch_v_per_deg)
    return np.array([k, 0.0]), np.array(HXY_DEN)


def identified_accel_tf(cfg: PlantConfig) -> tuple[np.ndarray, np.ndarray]:
    """The identified model: H_id(s) s/(s + w_c), w_c = ``identified_crossover_rad_s``.

    In the band (0.63 rad/s up) it is H_id (``identified_band_tf``) within
    w_c/|j w + w_c| (0.5 % in magnitude, 5.7 deg in phase at 0.628 rad/s for the
    default w_c = 0.0628 rad/s); below w_c the second zero at the origin gives the s^2 of a
    rigid cab on a position servo (acceleration L theta'', zero at DC). w_c = 0: H_id alone.
    """
    num, den = identified_band_tf(cfg)
    wc = cfg.identified_crossover_rad_s
    if wc == 0.0:
        return num, den
    return np.polymul(num, [1.0, 0.0]), np.polymul(den, [1.0, wc])


def cue_sign(num, den, cfg: PlantConfig) -> int:
    """+1 when a pitch-command step moves the accelerometer path first the way the rigid beam of
    ``cfg`` moves it, -1 when it is inverted.

    A step's response starts as (b_0/a_0) t^r / r! (r the relative degree, b_0, a_0 the leading
    coefficients: its first Markov parameter); the beam's starts with the sign of its gain, that
    of the wiring's V/deg.
    """
    num = np.trim_zeros(np.asarray(num, float), "f")
    lead = num[0] / float(den[0])
    return 1 if math.copysign(1.0, lead) == math.copysign(1.0, cfg.pitch_v_per_deg) else -1


class PlantSignWarning(UserWarning):
    """An "lti" accelerometer path whose cab moves against the command (``cue_sign`` -1)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Plant:
    """A built plant: ``params`` feeds ``plant_step``/``plant_output``; state has ``n_state`` entries."""

    model: str
    params: np.ndarray
    n_state: int
    dt_s: float
    config: PlantConfig

    def initial_state(self) -> np.ndarray:
        """Cab at rest at neutral, servo settled, accelerometer path at rest, no drift."""
        return np.zeros(self.n_state)

    def pitch_accel_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous small-signal pitch command volts -> accelerometer volts (num, den) at every frequency."""
        if self.model == "rigid-beam":
            return rigid_beam_accel_tf(self.config)
        if self.model == "identified":
            return identified_accel_tf(self.config)
        return np.array(self.config.lti_num), np.array(self.config.lti_den)


def build_plant(cfg: PlantConfig, dt_s: float) -> Plant:
    """Discretise ``cfg`` once (exact ZOH at frame time ``dt_s``) into a parameter vector."""
    if not isinstance(cfg, PlantConfig):
        raise ConfigError("plant", f"expected a PlantConfig, got {type(cfg).__name__}")
    if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)) or not math.isfinite(dt_s) or dt_s <= 0:
        raise ConfigError("dt_s", f"frame time must be a positive finite number, got {dt_s!r}")
    dt_s = float(dt_s)
    p = np.zeros(L.N_PARAMS)
    p[L.P_MODEL] = L.PLANT_MODEL.code(cfg.model)
    p[L.P_DT_S] = dt_s
    p[L.P_PITCH_DEG_PER_V] = 1.0 / cfg.pitch_v_per_deg
    p[L.P_ROLL_DEG_PER_V] = 1.0 / cfg.roll_v_per_deg
    p[L.P_YAW_DEG_PER_V] = 1.0 / cfg.yaw_v_per_deg

    a, b, c_alpha = pitch_servo4(cfg.pitch_wn_rad_s, cfg.pitch_zeta)
    ad, bd = zoh(a, b, dt_s)
    p[L.P_PITCH_A:L.P_PITCH_A + 16] = ad.ravel()
    p[L.P_PITCH_B:L.P_PITCH_B + 4] = bd.ravel()
    p[L.P_PITCH_C_ALPHA:L.P_PITCH_C_ALPHA + 4] = c_alpha
    for axis, ia, ib in (("roll", L.P_ROLL_A, L.P_ROLL_B), ("yaw", L.P_YAW_A, L.P_YAW_B)):
        ad, bd = zoh(*servo2(getattr(cfg, f"{axis}_wn_rad_s"), getattr(cfg, f"{axis}_zeta")), dt_s)
        p[ia:ia + 4] = ad.ravel()
        p[ib:ib + 2] = bd.ravel()

    for axis in ("pitch", "roll", "yaw"):
        up = axis.upper()
        p[getattr(L, f"P_{up}_MAX_DEG")] = getattr(cfg, f"{axis}_max_deg")
        p[getattr(L, f"P_{up}_MIN_DEG")] = getattr(cfg, f"{axis}_min_deg")
        p[getattr(L, f"P_{up}_RATE_DPS")] = getattr(cfg, f"{axis}_rate_max_dps")
    p[L.P_ARM_FT] = cfg.arm_ft
    p[L.P_SENSOR_HEIGHT_FT] = cfg.sensor.height_ft
    p[L.P_PILOT_HEIGHT_FT] = cfg.pilot_height_ft

    sen = cfg.sensor
    p[L.P_SENS_V_PER_FPS2] = sen.sensitivity_v_per_g / G_FPS2
    p[L.P_OFFSET_V] = sen.offset_v + sen.bias_v
    p[L.P_NOISE_V] = sen.noise_v_rms
    p[L.P_DRIFT_STEP_V] = sen.drift_v_per_sqrt_s * math.sqrt(dt_s)
    p[L.P_SEED] = float(sen.seed)
    p[L.P_ADC_LSB_V] = sen.adc_lsb_v
    p[L.P_ADC_MAX_V] = sen.adc_range_v

    if cfg.model != "rigid-beam":
        num, den = identified_accel_tf(cfg) if cfg.model == "identified" else (cfg.lti_num, cfg.lti_den)
        if cfg.model == "lti" and cue_sign(num, den, cfg) < 0:
            warnings.warn(f"plant 'lti' ({_poly(num)})/({_poly(den)}) inverts the cue: a pitch-command step "
                          f"moves the cab first against the rigid beam with plant.pitch_v_per_deg = "
                          f"{cfg.pitch_v_per_deg:g} (docs/plant.md, \"Sign conventions\")", PlantSignWarning,
                          stacklevel=2)
        _put_state_space(p, num, den, dt_s)
    return Plant(model=cfg.model, params=p, n_state=L.N_STATE, dt_s=dt_s, config=cfg)


def _poly(c) -> str:
    return ", ".join(f"{v:.6g}" for v in c)


def _put_state_space(p: np.ndarray, num, den, dt_s: float) -> None:
    """Realise num/den (controllable canonical form), ZOH-discretise, store A_a, B_a, C_a, D_a.

    Only the identified / lti models need scipy.signal (its import costs ~0.5 s).
    """
    import scipy.signal

    a, b, c, d = scipy.signal.tf2ss(np.asarray(num, float), np.asarray(den, float))
    n = a.shape[0]
    ad, bd = zoh(a, b, dt_s)
    p[L.P_ACC_N] = n
    for i in range(n):
        p[L.P_ACC_A + i * LTI_MAX_ORDER:L.P_ACC_A + i * LTI_MAX_ORDER + n] = ad[i]
    p[L.P_ACC_B:L.P_ACC_B + n] = bd[:, 0]
    p[L.P_ACC_C:L.P_ACC_C + n] = c[0]
    p[L.P_ACC_D] = d[0, 0]
