"""The plant below the identified band (issue 18 item 2) and the sign of the cue on every plant.

The identified model is H_id(s) s/(s + w_c): the thesis's eq. 3.4 (App. B tf4, gain calibrated to the beam
at 1 Hz) in the band it was measured in (0.1-25 Hz, Sec. 3.3), and below w_c = 0.0628 rad/s (0.01 Hz) a
second zero at the origin: the s^2 of a rigid cab on a position servo (acceleration L theta'', zero at DC).
Stated tolerance against H_id from the band's lower edge 0.628 rad/s up: |H/H_id - 1| = w_c/|j w + w_c|,
i.e. 0.5 % in magnitude and 5.7 deg in phase at 0.628 rad/s, 0.05 % and 1.8 deg from 2 rad/s.

The sign chain of the cue (docs/plant.md, "Sign conventions"): the cab a_z (``az_cab_fps2``) is z down like
the aircraft's; the core commands nose down (pilot station down) for a positive a_zHF through
QDOTMOT = -R2D a_zHF / XMP, and sends pitch volts = -0.04 V/deg x pitch, so nose down is a positive volt.
A positive pitch-volt step therefore must first accelerate the cab down: az_cab_fps2 first rises above -g.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cueing.constants import G_FPS2
from cueing.plant import N_OUT, OUT_AZ_CAB_FPS2, PLANT_MODELS, PlantConfig, SensorConfig, build_plant, plant_step
from cueing.plant.build import (PlantSignWarning, cue_sign, identified_accel_tf, identified_band_tf,
                                rigid_beam_accel_tf)
from cueing.plant.config import IDENTIFIED_BAND_RAD_S
from cueing.presets import load_config
from flightsim.replay import replay
from maneuvers.frames import FrameTable

WC = 2.0 * math.pi * 0.01
QUIET = SensorConfig(noise_v_rms=0.0, adc_bits=0)
# printed App. B tf4 denominator, written out independently of the code's constant
TF4_DEN = [1.0, 99.0, 6500.0, 200500.0, 4101000.0]


def _h(tf, w):
    num, den = tf
    return np.polyval(num, 1j * np.asarray(w)) / np.polyval(den, 1j * np.asarray(w))


def test_identified_is_h_id_in_the_band_within_the_stated_tolerance():
    cfg = PlantConfig(model="identified")
    assert cfg.identified_crossover_rad_s == pytest.approx(WC)
    w = np.geomspace(IDENTIFIED_BAND_RAD_S[0], IDENTIFIED_BAND_RAD_S[1], 200)
    ratio = _h(identified_accel_tf(cfg), w) / _h(identified_band_tf(cfg), w)
    # the stated bound, and the figures it gives at the band's edge and from 2 rad/s
    assert np.all(np.abs(ratio - 1.0) <= WC / np.abs(1j * w + WC) * (1 + 1e-9))
    edge = ratio[0]
    assert abs(edge) == pytest.approx(1.0, abs=0.005) and abs(np.degrees(np.angle(edge))) < 5.8
    hi = ratio[w >= 2.0]
    assert np.all(np.abs(np.abs(hi) - 1.0) < 5e-4) and np.all(np.abs(np.degrees(np.angle(hi))) < 1.8)


def test_identified_band_model_is_the_printed_tf4_shape():
    """H_id's poles are tf4's and its one zero is at s = 0: K s / den_tf4."""
    num, den = identified_band_tf(PlantConfig())
    np.testing.assert_array_equal(den, TF4_DEN)
    assert num[1] == 0.0 and len(num) == 2


def test_identified_has_the_rigid_beams_s2_slope_below_the_band():
    """Well below w_c both the beam and the identified model fall 40 dB a decade: zero DC gain in acceleration."""
    cfg = PlantConfig(model="identified")
    w = np.array([1e-4, 1e-3])
    for tf in (identified_accel_tf(cfg), rigid_beam_accel_tf(cfg)):
        h = np.abs(_h(tf, w))
        assert 20.0 * np.log10(h[1] / h[0]) == pytest.approx(40.0, abs=0.1)
    num, den = identified_accel_tf(cfg)
    assert num[-1] == 0.0 and num[-2] == 0.0 and den[-1] != 0.0  # two zeros at the origin
    # the eq. 3.4 model alone (w_c = 0) has one zero: 20 dB a decade, a finite DC loop gain with two integrators
    h = np.abs(_h(identified_accel_tf(PlantConfig(identified_crossover_rad_s=0.0)), w))
    assert 20.0 * np.log10(h[1] / h[0]) == pytest.approx(20.0, abs=0.1)


def _step_accel(tf, t):
    import scipy.signal

    _, y = scipy.signal.step(scipy.signal.lti(*tf), T=t)
    return y


def _first_move_sign(y, frac=1e-3):
    i = np.argmax(np.abs(y) > frac * np.max(np.abs(y)))
    return np.sign(y[i])


def test_identified_step_response_starts_with_the_rigid_beams_sign():
    cfg = PlantConfig(model="identified")
    t = np.linspace(0.0, 0.5, 5001)
    beam = _step_accel(rigid_beam_accel_tf(cfg), t)
    ident = _step_accel(identified_accel_tf(cfg), t)
    assert _first_move_sign(beam) == _first_move_sign(ident) == math.copysign(1.0, cfg.pitch_v_per_deg)
    # the larger early excursion too (the beam's step response is a doublet, the identified one a pulse)
    assert np.sign(ident[np.argmax(np.abs(ident))]) == _first_move_sign(beam)


def test_cue_sign_of_each_models_transfer_function():
    cfg = PlantConfig()
    assert cue_sign(*rigid_beam_accel_tf(cfg), cfg) == 1
    assert cue_sign(*identified_accel_tf(cfg), cfg) == 1
    assert cue_sign(cfg.lti_num, cfg.lti_den, cfg) == 1  # the default: tf4 signed by the -0.04 V/deg wiring
    assert cue_sign([6500.0, 0.0], TF4_DEN, cfg) == -1  # tf4 as printed
    flipped = PlantConfig(pitch_v_per_deg=0.04)
    assert cue_sign(*identified_accel_tf(flipped), flipped) == 1  # the calibration follows the wiring
    assert cue_sign([0.0, -6500.0, 0.0], TF4_DEN, cfg) == 1  # a leading zero coefficient is skipped


def test_a_wrong_sign_lti_is_kept_and_warned():
    cfg = PlantConfig(model="lti", lti_num=(6500.0, 0.0))
    with pytest.warns(PlantSignWarning, match="inverts the cue"):
        plant = build_plant(cfg, 1.0 / 60.0)
    assert plant.pitch_accel_tf()[0][0] == 6500.0


@pytest.mark.parametrize("model", PLANT_MODELS)
def test_a_nose_down_volt_step_first_accelerates_the_cab_down(model):
    """Open loop: +0.04 V (1 deg nose down by the -0.04 V/deg wiring) moves az_cab_fps2 first above -g."""
    plant = build_plant(PlantConfig(model=model, sensor=QUIET), 1.0 / 600.0)
    ps, out = plant.initial_state(), np.zeros(N_OUT)
    az = np.empty(600)
    for k in range(600):
        plant_step(plant.params, ps, 0.04, 0.0, 0.0, k, out)
        az[k] = out[OUT_AZ_CAB_FPS2] + G_FPS2
    assert _first_move_sign(az) == 1.0
    assert np.max(az) > 10.0 * abs(min(np.min(az[:np.argmax(az)]), 0.0))  # no opposite lobe before the peak


def _step_history(step_fps2: float, qbar_psf: float = 134.0, rate_hz: float = 60.0, duration_s: float = 8.0,
                  step_at_s: float = 3.0) -> FrameTable:
    """Still level flight at a_z = -g, then a_z steps by ``step_fps2`` (down positive) at ``step_at_s``."""
    t = np.arange(int(duration_s * rate_hz)) / rate_hz
    zero = np.zeros_like(t)
    az = -G_FPS2 + np.where(t >= step_at_s, step_fps2, 0.0)
    return FrameTable({"t_s": t, "ax_fps2": zero, "ay_fps2": zero, "az_fps2": az, "p_dps": zero,
                       "qbar_psf": zero + qbar_psf})


@pytest.mark.parametrize("config", ["fc1/cw-1", "fc1/cw-3", "final", "fc1/af1-1"])
@pytest.mark.parametrize("step_fps2", [3.0, -3.0])
def test_an_az_step_gives_a_cab_az_of_the_same_sign_on_every_plant(config, step_fps2):
    """Closed loop, core and plant: an aircraft a_z step of +-3 ft/s^2 moves the cab's a_z first the same way,
    and its largest excursion in the second after the step is that way too, on every plant."""
    history = _step_history(step_fps2)
    cfg = load_config(config)
    k0 = int(np.searchsorted(history["t_s"], 3.0))
    for model in PLANT_MODELS:
        (table,), _ = replay(history, [cfg], plant=model)
        d = table["az_cab_fps2"][k0 - 1:k0 + 60] - table["az_cab_fps2"][k0 - 1]
        assert _first_move_sign(d, 0.01) == np.sign(step_fps2), model
        assert np.sign(d[np.argmax(np.abs(d))]) == np.sign(step_fps2), model
