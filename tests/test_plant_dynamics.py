"""Motion-base plant dynamics against the thesis numbers and analytic responses.

Reference numbers (Gutridge thesis): pitch servo wn = 45 rad/s, zeta = 0.55
(App. B FR2TF.m, double pair); roll mode 18 rad/s, yaw mode 17 rad/s (Sec. 3.3);
12 ft gimbal-to-pilot arm and -0.04 V/deg (ClassicalPI.m K2, K3); 0.5 V/g
accelerometer assumed by the code (Sec. 4.2.2); H_xy = 6500 s/(s^4 + 99 s^3 +
6500 s^2 + 200500 s + 4101000) (App. B tf4). Damping of roll/yaw (0.2/0.15) and the
true sensitivity 0.1 V/g are the documented assumptions of docs/plant.md and are
passed explicitly here.

Frequency responses are checked against the *exact* ZOH-sampled response of the
stated continuous transfer function H(s), computed independently of the code's
discretisation by the Poisson sum
    H_d(e^{jwT}) = (1 - e^{-jwT})/(jT) * sum_k H(j w_k)/w_k,  w_k = w + 2 pi k/T,
so the tolerance can be tight (1e-6 relative): it only has to cover the residual
start-up transient and the truncation of the sum.
"""

import math

import numpy as np
import pytest

from cueing.plant import (
    N_OUT, OUT_ACCEL_MEAS_V, OUT_AZ_CAB_FPS2, OUT_PHI_MEAS_DEG, OUT_PSI_MEAS_DEG,
    OUT_THETA_MEAS_DEG, PlantConfig, SensorConfig, build_plant, plant_output, plant_step,
)
from cueing.plant.build import PlantSignWarning

G = 32.174
D2R = math.pi / 180.0
WN_P, ZETA_P = 45.0, 0.55
WN_R, ZETA_R = 18.0, 0.2
WN_Y, ZETA_Y = 17.0, 0.15
ARM_FT = 12.0
PITCH_V_PER_DEG, ROLL_V_PER_DEG, YAW_V_PER_DEG = -0.04, -0.015, 0.03
S_TRUE = 0.1
S_CODE = 0.5
HXY_NUM = [6500.0, 0.0]
HXY_DEN = [1.0, 99.0, 6500.0, 200500.0, 4101000.0]
WC_ID = 2.0 * math.pi * 0.01  # the identified model's crossover below its band (docs/plant.md)

# no noise, no drift, no converter: the analog signal the dynamics tests compare with
QUIET = SensorConfig(sensitivity_v_per_g=S_TRUE, noise_v_rms=0.0, drift_v_per_sqrt_s=0.0,
                     offset_v=0.0, bias_v=0.0, height_ft=0.0, adc_bits=0)


def cfg(**kw):
    base = dict(pitch_wn_rad_s=WN_P, pitch_zeta=ZETA_P, roll_wn_rad_s=WN_R, roll_zeta=ZETA_R,
                yaw_wn_rad_s=WN_Y, yaw_zeta=ZETA_Y, arm_ft=ARM_FT, pilot_height_ft=0.0,
                pitch_v_per_deg=PITCH_V_PER_DEG, roll_v_per_deg=ROLL_V_PER_DEG,
                yaw_v_per_deg=YAW_V_PER_DEG, sensor=QUIET)
    base.update(kw)
    return PlantConfig(**base)


def pair(wn, zeta):
    return np.array([1.0, 2.0 * zeta * wn, wn * wn])


def zoh_sampled(num, den, w, dt, n_terms=20000):
    """Exact frequency response of the ZOH-driven, sampled H = num/den at w (Poisson sum)."""
    k = np.arange(-n_terms, n_terms + 1)
    wk = w + 2.0 * np.pi * k / dt
    h = np.polyval(num, 1j * wk) / np.polyval(den, 1j * wk)
    return (1.0 - np.exp(-1j * w * dt)) / (1j * dt) * np.sum(h / wk)


def simulate(plant, cmds):
    """Run the kernel over an (n, 3) array of command volts; return (n, N_OUT) outputs."""
    ps = plant.initial_state()
    out = np.zeros(N_OUT)
    rows = np.zeros((len(cmds), N_OUT))
    for k, (p, r, y) in enumerate(cmds):
        plant_step(plant.params, ps, p, r, y, k, out)
        rows[k] = out
    return rows


def sine_gain(plant, axis, f_hz, amp_v, channel, dt, t_settle=14.0, periods=4):
    """Complex steady-state gain output/command of a held sampled sine on one axis."""
    n_per = round(1.0 / (f_hz * dt))
    assert abs(n_per * f_hz * dt - 1.0) < 1e-12
    n = int(t_settle / dt) // n_per * n_per + periods * n_per
    t = np.arange(n) * dt
    w = 2.0 * np.pi * f_hz
    cmds = np.zeros((n, 3))
    cmds[:, axis] = amp_v * np.sin(w * t)
    y = simulate(plant, cmds)[:, channel]
    # out[k] is the sample at t_{k+1}
    tk = t[-periods * n_per:] + dt
    yk = y[-periods * n_per:]
    a = 2.0 * np.mean(yk * np.sin(w * tk))
    b = 2.0 * np.mean(yk * np.cos(w * tk))
    return (a + 1j * b) / amp_v


DT = 0.01


@pytest.mark.parametrize("f_hz", [0.5, 1.0, 2.0, 5.0, 10.0])
def test_pitch_angle_frequency_response(f_hz):
    plant = build_plant(cfg(), DT)
    got = sine_gain(plant, 0, f_hz, 0.004, OUT_THETA_MEAS_DEG, DT)
    den = np.polymul(pair(WN_P, ZETA_P), pair(WN_P, ZETA_P))
    want = zoh_sampled([WN_P**4 / PITCH_V_PER_DEG], den, 2 * np.pi * f_hz, DT)
    assert abs(got - want) <= 1e-6 * abs(want)


@pytest.mark.parametrize("f_hz", [0.5, 1.0, 2.0, 5.0, 10.0])
def test_rigid_beam_accelerometer_frequency_response(f_hz):
    """Accel volts per pitch volt: (S/g) L (pi/180)/(-0.04) s^2 wn^4/(s^2+2 zeta wn s+wn^2)^2."""
    plant = build_plant(cfg(), DT)
    got = sine_gain(plant, 0, f_hz, 0.004, OUT_ACCEL_MEAS_V, DT)
    den = np.polymul(pair(WN_P, ZETA_P), pair(WN_P, ZETA_P))
    k = S_TRUE / G * ARM_FT * D2R / PITCH_V_PER_DEG * WN_P**4
    want = zoh_sampled([k, 0.0, 0.0], den, 2 * np.pi * f_hz, DT)
    assert abs(got - want) <= 1e-6 * abs(want)


@pytest.mark.parametrize("axis,channel,wn,zeta,v_per_deg", [
    (1, OUT_PHI_MEAS_DEG, WN_R, ZETA_R, ROLL_V_PER_DEG),
    (2, OUT_PSI_MEAS_DEG, WN_Y, ZETA_Y, YAW_V_PER_DEG),
])
@pytest.mark.parametrize("f_hz", [1.0, 2.0, 2.5, 4.0])
def test_roll_yaw_frequency_response(axis, channel, wn, zeta, v_per_deg, f_hz):
    plant = build_plant(cfg(), DT)
    got = sine_gain(plant, axis, f_hz, 0.1 * abs(v_per_deg), channel, DT)
    want = zoh_sampled([wn * wn / v_per_deg], pair(wn, zeta), 2 * np.pi * f_hz, DT)
    assert abs(got - want) <= 1e-6 * abs(want)


def test_pitch_resonance_matches_thesis_mode_at_60_hz_frames():
    """Same check at a 60 Hz frame rate near the 45 rad/s mode (7.5 Hz = 8 frames/period)."""
    plant = build_plant(cfg(), 1.0 / 60.0)
    got = sine_gain(plant, 0, 7.5, 0.002, OUT_THETA_MEAS_DEG, 1.0 / 60.0)
    den = np.polymul(pair(WN_P, ZETA_P), pair(WN_P, ZETA_P))
    want = zoh_sampled([WN_P**4 / PITCH_V_PER_DEG], den, 2 * np.pi * 7.5, 1.0 / 60.0)
    assert abs(got - want) <= 1e-6 * abs(want)


@pytest.mark.parametrize("axis,channel,volts,deg", [
    (0, OUT_THETA_MEAS_DEG, -0.2, 5.0),     # -0.04 V/deg: -0.2 V is 5 deg nose up
    (0, OUT_THETA_MEAS_DEG, 0.2, -5.0),
    (1, OUT_PHI_MEAS_DEG, -0.15, 10.0),     # -0.015 V/deg
    (2, OUT_PSI_MEAS_DEG, 0.3, 10.0),       # +0.03 V/deg
])
def test_servo_unity_dc_gain_and_io_scaling(axis, channel, volts, deg):
    plant = build_plant(cfg(), DT)
    cmds = np.zeros((2000, 3))
    cmds[:, axis] = volts
    y = simulate(plant, cmds)
    assert y[-1, channel] == pytest.approx(deg, abs=1e-9)


def test_nose_up_acceleration_reads_up_on_the_accelerometer_and_more_negative_az():
    plant = build_plant(cfg(), DT)
    cmds = np.zeros((400, 3))
    cmds[:, 0] = -0.04 * 2.0     # 2 deg nose-up step
    y = simulate(plant, cmds)
    k = 3                        # early in the step the cab accelerates nose (pilot) up
    assert y[k, OUT_THETA_MEAS_DEG] > 0.0
    assert y[k, OUT_ACCEL_MEAS_V] > S_TRUE
    assert y[k, OUT_AZ_CAB_FPS2] < -G


def test_accelerometer_is_beam_kinematics_of_the_potentiometer_angle():
    """Dynamic accel volts = (S/g) L theta'' with theta'' from second differences of theta_meas."""
    dt = 0.001
    plant = build_plant(cfg(), dt)
    n = 3000
    t = np.arange(n) * dt
    cmds = np.zeros((n, 3))
    cmds[:, 0] = 0.04 * 1.0 * np.sin(2 * np.pi * t)
    y = simulate(plant, cmds)
    th = y[:, OUT_THETA_MEAS_DEG] * D2R
    thdd = (th[2:] - 2 * th[1:-1] + th[:-2]) / dt**2
    grav = S_TRUE * np.cos(th[1:-1])
    dyn = y[1:-1, OUT_ACCEL_MEAS_V] - grav
    want = S_TRUE / G * ARM_FT * thdd
    sl = slice(1000, None)
    assert np.max(np.abs(dyn[sl] - want[sl])) <= 1e-3 * np.max(np.abs(want[sl]))
    az = y[1:-1, OUT_AZ_CAB_FPS2]
    assert np.max(np.abs(az[sl] + ARM_FT * thdd[sl] + G * np.cos(th[1:-1][sl]))) <= 1e-3 * np.max(
        np.abs(ARM_FT * thdd[sl]))


def test_centripetal_term_of_a_sensor_above_the_beam():
    """At constant pitch rate (rate limit), f_up = g cos(theta) - h theta'^2 at height h."""
    h = 3.0
    plant = build_plant(cfg(sensor=SensorConfig(sensitivity_v_per_g=S_TRUE, noise_v_rms=0.0,
                                                drift_v_per_sqrt_s=0.0, height_ft=h, adc_bits=0),
                            pitch_rate_max_dps=20.0), DT)
    ps = plant.initial_state()
    out = np.zeros(N_OUT)
    rows = []
    for k in range(60):
        plant_step(plant.params, ps, -0.999, 0.0, 0.0, k, out)
        rows.append(out.copy())
    rows = np.array(rows)
    dtheta = np.diff(rows[:, OUT_THETA_MEAS_DEG])
    k = int(np.argmax(np.isclose(dtheta, 20.0 * DT, rtol=0, atol=1e-12))) + 1
    th = rows[k, OUT_THETA_MEAS_DEG] * D2R
    want = S_TRUE / G * (G * math.cos(th) - h * (20.0 * D2R) ** 2)
    assert rows[k, OUT_ACCEL_MEAS_V] == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("model", ["rigid-beam", "identified"])
@pytest.mark.parametrize("offset_v", [0.0, 0.2])
def test_gravity_tilt_invariant_with_the_cores_cos_correction(model, offset_v):
    """Static pitch 10 deg: ACCZ = -(ACCV - ACC_BIAS cos PPOS)*2 - 1 is exactly -1 g at zero offset.

    With a nonzero offset o the correction also scales o by cos(theta):
    ACCZ + 1 = -2 o (1 - cos theta) (in the code's g units).
    """
    sensor = SensorConfig(sensitivity_v_per_g=S_TRUE, noise_v_rms=0.0, drift_v_per_sqrt_s=0.0,
                          offset_v=offset_v, adc_bits=0)
    plant = build_plant(cfg(model=model, sensor=sensor), DT)
    ps = plant.initial_state()
    out = np.zeros(N_OUT)
    plant_output(plant.params, ps, 0, out)
    acc_bias = out[OUT_ACCEL_MEAS_V]
    assert acc_bias == pytest.approx(offset_v + S_TRUE, abs=1e-15)
    assert out[OUT_AZ_CAB_FPS2] == pytest.approx(-G, abs=1e-12)
    # held long enough to settle: 6 s for the beam, 40 time constants 1/w_c for the identified path
    for k in range(600 if model == "rigid-beam" else int(40.0 / WC_ID / DT)):
        plant_step(plant.params, ps, -0.04 * 10.0, 0.0, 0.0, k, out)
    ppos = out[OUT_THETA_MEAS_DEG]
    assert ppos == pytest.approx(10.0, abs=1e-9)
    accz = -(out[OUT_ACCEL_MEAS_V] - acc_bias * math.cos(ppos * D2R)) * 2.0 - 1.0
    assert accz + 1.0 == pytest.approx(-2.0 * offset_v * (1.0 - math.cos(10.0 * D2R)), abs=1e-9)
    assert out[OUT_AZ_CAB_FPS2] == pytest.approx(-G * math.cos(10.0 * D2R), abs=1e-7)


def test_static_roll_tilt_reads_g_cos_phi():
    plant = build_plant(cfg(), DT)
    cmds = np.zeros((1500, 3))
    cmds[:, 1] = -0.015 * 15.0
    y = simulate(plant, cmds)
    assert y[-1, OUT_PHI_MEAS_DEG] == pytest.approx(15.0, abs=1e-9)
    assert y[-1, OUT_ACCEL_MEAS_V] == pytest.approx(S_TRUE * math.cos(15.0 * D2R), abs=1e-10)


def _one_hz_ratio(model, dt=DT):
    """|commanded cab accel| / |measured|, measured = true-sensitivity accel read through
    the core's 3 rad/s low-pass (1/|1 + j 2 pi/3| at 1 Hz)."""
    plant = build_plant(cfg(model=model), dt)
    amp_deg = 0.5
    gain = sine_gain(plant, 0, 1.0, -0.04 * amp_deg, OUT_ACCEL_MEAS_V, dt) * (-0.04 * amp_deg)
    measured_fps2 = abs(gain) / S_TRUE * G / abs(1.0 + 1j * 2 * np.pi / 3.0)
    commanded_fps2 = ARM_FT * amp_deg * D2R * (2 * np.pi) ** 2
    return commanded_fps2 / measured_fps2


@pytest.mark.parametrize("model", ["rigid-beam", "identified"])
def test_measured_accel_two_to_four_times_less_than_commanded_at_1_hz(model):
    """Thesis Sec. 5.4.2: measured accelerations typically 2-4 times less than commanded."""
    assert 2.0 <= _one_hz_ratio(model) <= 4.0


def calibrated_hxy_gain():
    """K of H_id = K s/den_B(s): |H_id(j 2 pi)| equals the beam's |G(j 2 pi)|; sign of the beam gain
    (negative with -0.04 V/deg)."""
    w1 = 2 * np.pi
    den_p = np.polymul(pair(WN_P, ZETA_P), pair(WN_P, ZETA_P))
    beam_1hz = abs(S_TRUE / G * ARM_FT * D2R / 0.04 * (1j * w1) ** 2 * WN_P**4 / np.polyval(den_p, 1j * w1))
    thesis_1hz = abs(np.polyval(HXY_NUM, 1j * w1) / np.polyval(HXY_DEN, 1j * w1))
    return -6500.0 * beam_1hz / thesis_1hz


def test_identified_model_shape_and_gain_calibration():
    """H = K s/den_B(s) * s/(s + w_c): eq. 3.4 calibrated, with the second origin zero below the band."""
    plant = build_plant(cfg(model="identified"), DT)
    k = calibrated_hxy_gain()
    # the kernel's beam and identified responses agree in magnitude at 1 Hz
    g_beam = sine_gain(build_plant(cfg(), DT), 0, 1.0, 0.004, OUT_ACCEL_MEAS_V, DT)
    g_id = sine_gain(plant, 0, 1.0, 0.004, OUT_ACCEL_MEAS_V, DT)
    assert abs(g_id) == pytest.approx(abs(g_beam), rel=2e-3)  # both ZOH-sampled; differ by aliasing only
    for f_hz in (0.5, 1.0, 2.0, 5.0, 10.0):
        # settled for 120 s: the start-up transient of the pole at -w_c decays as exp(-w_c t)
        got = sine_gain(plant, 0, f_hz, 0.004, OUT_ACCEL_MEAS_V, DT, t_settle=120.0)
        want = zoh_sampled([k, 0.0, 0.0], np.polymul(HXY_DEN, [1.0, WC_ID]), 2 * np.pi * f_hz, DT)
        assert abs(got - want) <= 1e-6 * abs(want)


def test_identified_keeps_servo_angle_for_potentiometer():
    a = simulate(build_plant(cfg(model="identified"), DT), np.tile([-0.2, -0.1, 0.1], (300, 1)))
    b = simulate(build_plant(cfg(), DT), np.tile([-0.2, -0.1, 0.1], (300, 1)))
    for ch in (OUT_THETA_MEAS_DEG, OUT_PHI_MEAS_DEG, OUT_PSI_MEAS_DEG):
        np.testing.assert_array_equal(a[:, ch], b[:, ch])


@pytest.mark.filterwarnings("ignore::cueing.plant.build.PlantSignWarning")
def test_lti_first_order_step_is_exact_at_frame_instants():
    """lti 2/(s+5): accel volts after a 1 V step = 0.4 (1 - e^{-5 t}) at every sample."""
    plant = build_plant(cfg(model="lti", lti_num=(2.0,), lti_den=(1.0, 5.0)), DT)
    y = simulate(plant, np.tile([1.0, 0.0, 0.0], (200, 1)))
    t = (np.arange(200) + 1) * DT
    theta = y[:, OUT_THETA_MEAS_DEG] * D2R
    dyn = y[:, OUT_ACCEL_MEAS_V] - S_TRUE * np.cos(theta)
    np.testing.assert_allclose(dyn, 0.4 * (1 - np.exp(-5 * t)), rtol=0, atol=1e-12)


@pytest.mark.filterwarnings("ignore::cueing.plant.build.PlantSignWarning")
def test_lti_feedthrough_uses_the_held_command():
    """lti s/(s+5) (biproper): after a 1 V step, y = e^{-5 t} at the samples t = dt, 2 dt, ..."""
    plant = build_plant(cfg(model="lti", lti_num=(1.0, 0.0), lti_den=(1.0, 5.0)), DT)
    y = simulate(plant, np.tile([1.0, 0.0, 0.0], (100, 1)))
    t = (np.arange(100) + 1) * DT
    dyn = y[:, OUT_ACCEL_MEAS_V] - S_TRUE * np.cos(y[:, OUT_THETA_MEAS_DEG] * D2R)
    np.testing.assert_allclose(dyn, np.exp(-5 * t), rtol=0, atol=1e-12)


def test_lti_with_thesis_tf4_is_the_uncalibrated_identified_shape():
    """lti = App. B tf4 exactly (its printed sign: warned, kept); identified without its low-frequency
    extension (crossover 0) = tf4 * K/6500: responses scale by that factor."""
    with pytest.warns(PlantSignWarning):
        lti_plant = build_plant(cfg(model="lti", lti_num=tuple(HXY_NUM), lti_den=tuple(HXY_DEN)), DT)
    lti = simulate(lti_plant, np.tile([0.1, 0.0, 0.0], (100, 1)))
    idn = simulate(build_plant(cfg(model="identified", identified_crossover_rad_s=0.0), DT),
                   np.tile([0.1, 0.0, 0.0], (100, 1)))
    grav = S_TRUE * np.cos(lti[:, OUT_THETA_MEAS_DEG] * D2R)
    scale = calibrated_hxy_gain() / 6500.0
    # atol: round-off of the 0.1 V gravity term the dynamic part is extracted from
    np.testing.assert_allclose(idn[:, OUT_ACCEL_MEAS_V] - grav, (lti[:, OUT_ACCEL_MEAS_V] - grav) * scale,
                               rtol=1e-9, atol=1e-13)


def test_plant_output_matches_the_step_output_of_the_same_sample():
    plant = build_plant(cfg(sensor=SensorConfig(seed=3)), DT)
    ps = plant.initial_state()
    out = np.zeros(N_OUT)
    again = np.zeros(N_OUT)
    for k in range(50):
        plant_step(plant.params, ps, 0.01 * k, -0.002 * k, 0.003 * k, k, out)
        plant_output(plant.params, ps, k + 1, again)
        np.testing.assert_array_equal(out, again)


def test_default_config_is_the_documented_rigid_beam():
    c = PlantConfig()
    assert (c.model, c.pitch_wn_rad_s, c.pitch_zeta, c.roll_wn_rad_s, c.yaw_wn_rad_s, c.arm_ft) == (
        "rigid-beam", WN_P, ZETA_P, WN_R, WN_Y, ARM_FT)
    assert (c.pitch_v_per_deg, c.roll_v_per_deg, c.yaw_v_per_deg) == (PITCH_V_PER_DEG, ROLL_V_PER_DEG, YAW_V_PER_DEG)
    assert (c.pitch_max_deg, c.pitch_min_deg, c.roll_max_deg, c.yaw_max_deg) == (20.0, -10.0, 20.0, 20.0)
    # path gain: true sensitivity is 1/5 of the 0.5 V/g the core assumes
    assert c.sensor.sensitivity_v_per_g / S_CODE == pytest.approx(0.2)
