"""Flying-qualities analysis: fits against analytic signals, then the f18."""

import math

import numpy as np
import pytest
from scipy import signal

import aircraft
from flightsim.aero import flying_qualities as fq
from flightsim.errors import FlightsimError
from flightsim.aero.fdm import FDM

DT = 1.0 / 120.0
T = np.arange(0, 8.0 + DT / 2, DT)


@pytest.mark.parametrize("zeta", [0.3, 1.0, 2.0])
def test_second_order_states_match_the_analytic_step_response(zeta):
    w = 2.5
    u = np.ones_like(T)
    x, xd = fq._second_order_states(w, zeta, DT, u)
    # x'' + 2 zeta w x' + w^2 x = 1 from rest; ZOH of a step is exact at samples.
    if zeta < 1:
        wd = w * math.sqrt(1 - zeta**2)
        e = np.exp(-zeta * w * T)
        ref = (1 - e * (np.cos(wd * T) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * T))) / w**2
        ref_d = e * np.sin(wd * T) / wd
    elif zeta == 1:
        ref = (1 - np.exp(-w * T) * (1 + w * T)) / w**2
        ref_d = T * np.exp(-w * T)
    else:
        r = math.sqrt(zeta**2 - 1)
        l1, l2 = -w * (zeta - r), -w * (zeta + r)
        ref = (1 + (l2 * np.exp(l1 * T) - l1 * np.exp(l2 * T)) / (l1 - l2)) / w**2
        ref_d = (np.exp(l1 * T) - np.exp(l2 * T)) / (l1 - l2)
    np.testing.assert_allclose(x, ref, atol=1e-9)
    np.testing.assert_allclose(xd, ref_d, atol=1e-9)


def test_mode_from_eigenvalue():
    w, z = 3.0, 0.4
    lam = complex(-z * w, w * math.sqrt(1 - z * z))
    m = fq.Mode.from_eig(lam)
    assert m.omega_rad_s == pytest.approx(w) and m.zeta == pytest.approx(z)
    assert m.period_s == pytest.approx(2 * math.pi / lam.imag)


def test_pitch_loes_recovers_known_parameters():
    # Synthetic alpha and q from the LOES itself, through scipy's own lsim.
    k, inv_t2, w, z, tau = -40.0, 1.2, 3.5, 0.6, 0.07
    u = np.where((T >= 0.5) & (T < 1.0), 1.0, np.where((T >= 1.0) & (T < 1.5), -1.0, 0.0))
    ud = np.interp(T - tau, T, u, left=0.0)
    den = [1, 2 * z * w, w * w]
    _, a, _ = signal.lsim(([k], den), ud, T, interp=False)
    _, q, _ = signal.lsim(([k, k * inv_t2], den), ud, T, interp=False)
    fit = fq.pitch_loes(T, u, a, q, vt_fps=700.0)
    assert fit.mode.omega_rad_s == pytest.approx(w, rel=0.01)
    assert fit.mode.zeta == pytest.approx(z, abs=0.01)
    assert fit.inv_t_theta2_per_s == pytest.approx(inv_t2, rel=0.02)
    assert fit.tau_s == pytest.approx(tau, abs=0.005)
    assert fit.k_deg_per_norm == pytest.approx(k, rel=0.02)
    assert fit.n_per_alpha_g_rad == pytest.approx(700.0 * inv_t2 / 32.174, rel=0.02)
    assert fit.fit_rms_frac < 0.01


def test_roll_fit_recovers_a_first_order_response():
    tau_r, kp, amp, t0 = 0.4, 150.0, 0.2, 0.5
    u = np.where(T >= t0, amp, 0.0)
    p = np.where(T > t0, kp * amp * (1 - np.exp(-(T - t0) / tau_r)), 0.0)
    phi = np.cumsum(p) * DT
    r = fq.roll_fit(T, u, p, phi)
    assert r.tau_r_s == pytest.approx(tau_r, rel=0.02)
    assert r.p_per_norm_dps == pytest.approx(kp, rel=0.01)
    # time to 30 deg: kp*amp*(t - tau_r (1 - e^{-t/tau_r})) = 30
    t30 = next(t for t in np.arange(0, 5, 1e-4) if kp * amp * (t - tau_r * (1 - math.exp(-t / tau_r))) >= 30)
    assert r.t_bank_30_s == pytest.approx(t30, abs=2 * DT)


def test_phugoid_fit_recovers_a_damped_oscillation():
    w, z = 0.07, 0.06
    t = np.arange(0, 400, 0.1)
    wd = w * math.sqrt(1 - z * z)
    theta = 2.0 + 1.5 * np.exp(-z * w * t) * np.cos(wd * t + 0.3)
    m = fq.phugoid_fit(t, theta, t_start_s=20.0)
    assert m.omega_rad_s == pytest.approx(w, rel=0.01)
    assert m.zeta == pytest.approx(z, abs=0.005)
    assert fq.phugoid_fit(t, 2.0 + 0.01 * t, 20.0) is None  # a drift is no phugoid


@pytest.mark.parametrize("w,zeta,n_alpha,expect", [
    (3.0, 0.7, 20.0, True),     # CAP 0.45
    (3.0, 0.25, 20.0, False),   # damping below 0.35
    (3.0, 1.4, 20.0, False),    # damping above 1.30
    (1.5, 0.7, 20.0, False),    # CAP 0.11 < 0.28
    (0.9, 0.7, 2.0, False),     # CAP fine (0.41) but w < 1 rad/s
    (9.0, 0.7, 20.0, False),    # CAP 4.05 > 3.6
])
def test_mil_f_8785c_short_period_check(w, zeta, n_alpha, expect):
    assert fq.short_period_level1_cat_a(fq.Mode(w, zeta), n_alpha)["level1"] is expect


def test_unknown_fcs_switch_is_an_error():
    f = FDM("c172p")
    with pytest.raises(FlightsimError, match="c172p"):
        fq.set_fcs(f, on=False)


def test_linearisation_leaves_the_fdm_flyable():
    f = fq.trimmed("f16", 300.0, 10000.0, fcs_on=True)
    fq.linear_modes(f)
    f.step(60)
    assert f.t_s == pytest.approx(0.5)
    assert f["velocities/vt-fps"] == pytest.approx(300.0 * 1.68781, rel=1e-3)


# -- the f18 ------------------------------------------------------------------

needs_f18 = pytest.mark.skipif(not (aircraft.ROOT / "f18" / "f18.xml").is_file(),
                               reason="f18 model file missing (aircraft/f18/f18.xml)")
CONDITIONS = [(205.0, 2000.0), (440.0, 15000.0)]


def _doublet_loes(ktas, alt, fcs_on):
    """(LOES, linear modes or None); augmented: q fit with the bare 1/T_theta2."""
    f = fq.trimmed("f18", ktas, alt, False)
    lin = fq.linear_modes(f)
    _, _, bare = fq._pitch_doublet_fit("f18", ktas, alt, False, 0.05, lin)
    if not fcs_on:
        return bare, lin
    r, u, joint = fq._pitch_doublet_fit("f18", ktas, alt, True, 0.05, None)
    loes = fq.pitch_loes(r["t_s"], u, r["alpha_deg"] - r["alpha_deg"][0], r["q_dps"],
                         r["vt_fps"][0], guess=joint.mode, inv_t_theta2=bare.inv_t_theta2_per_s)
    return loes, joint


@needs_f18
@pytest.mark.parametrize("ktas,alt", CONDITIONS)
def test_bare_airframe_doublet_fit_agrees_with_the_linearisation(ktas, alt):
    # Two independent routes to the bare short period.
    loes, lin = _doublet_loes(ktas, alt, fcs_on=False)
    assert loes.fit_rms_frac < 0.06
    assert loes.mode.omega_rad_s == pytest.approx(lin.short_period.omega_rad_s, rel=0.03)
    assert loes.mode.zeta == pytest.approx(lin.short_period.zeta, abs=0.03)
    assert loes.n_per_alpha_g_rad == pytest.approx(lin.n_per_alpha_g_rad, rel=0.15)
    assert loes.tau_s < 0.02  # the stabilator actuator only


@needs_f18
@pytest.mark.parametrize("ktas,alt", CONDITIONS)
def test_fcs_short_period_is_level1_category_a(ktas, alt):
    loes, joint = _doublet_loes(ktas, alt, fcs_on=True)
    chk = fq.short_period_level1_cat_a(loes.mode, loes.n_per_alpha_g_rad)
    assert chk["level1"], (loes, chk)
    assert loes.tau_s <= fq.EQUIV_DELAY_MAX_L1_S
    assert loes.fit_rms_frac < 0.25
    # the FCS raises the frequency and damping over the bare airframe's
    bare, _ = _doublet_loes(ktas, alt, fcs_on=False)
    assert loes.mode.omega_rad_s > bare.mode.omega_rad_s and loes.mode.zeta > bare.mode.zeta + 0.2
    # the joint alpha/q fit with 1/T_theta2 free tells the same frequency
    assert joint.mode.omega_rad_s == pytest.approx(loes.mode.omega_rad_s, rel=0.15)


@needs_f18
def test_fcs_roll_mode_meets_class_iv_level1():
    f = fq.trimmed("f18", 440.0, 15000.0, fcs_on=True)
    r = fq.simulate(f, fq.STICK_ROLL, fq.step(0.2, 0.5), 3.0)
    rf = fq.roll_fit(r["t_s"], r["u"], r["p_dps"], r["phi_deg"])
    assert rf.tau_r_s <= fq.ROLL_TAU_MAX_CLASS_IV_CAT_A_S
    assert rf.p_per_norm_dps > 0  # right stick, right roll
