"""The core's safety envelope, property-based: whatever the configuration and
the inputs (flight-like, extreme up to 1e12, NaN/inf in any column), the
commands stay finite and inside the clamps, volts follow degrees, a short
input dropout is an exact hold, a long one latches a fault that fades every
axis to neutral within the rate and acceleration limits, and with finite
inputs the envelope is inert (thesis-faithful runs are untouched)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from cueing.batch import run_open_loop
from cueing.config import CueingConfig
from cueing.errors import ConfigError
from cueing.core import compile_params
from cueing.layout import (N_INPUTS, N_OUTPUTS, O_ACCEL_FILT_G, O_AMOTZ_FPS2, O_AZHF_FPS2, O_AZOL_G, O_ERR_FPS2, O_FAULT, O_INPUT_HELD, O_PHI_CMD_DEG,
                           O_PSI_CMD_DEG, O_PITCH_CMD_V, O_ROLL_CMD_V, O_THETA_CMD_DEG, O_YAW_CMD_V, OUTPUT_NAMES, U_ACCEL_MEAS_V, U_AX_FPS2, U_AY_FPS2, U_AZ_FPS2, U_P_DPS, U_PHI_MEAS_DEG,
                           U_PSI_MEAS_DEG, U_QBAR_PSF, U_THETA_MEAS_DEG)
from cueing.presets import load_config, preset_names
from cueing.typedconfig import from_mapping
from flightsim.replay import replay
from maneuvers import histories
from maneuvers.frames import FrameTable

G = 32.174
RATE_HZ = 60.0
DT = 1.0 / RATE_HZ
N_FRAMES = 300
NONFINITE = (math.nan, math.inf, -math.inf)
ABSURD = (1e308, -1e308, 1e5, -1e5)  # finite, beyond every channel's plausible range
BAD = NONFINITE + ABSURD
AXES = (O_THETA_CMD_DEG, O_PHI_CMD_DEG, O_PSI_CMD_DEG)

FAST = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def run(cfg: CueingConfig, u: np.ndarray, dt: float = DT) -> np.ndarray:
    """Open-loop outputs (T, N_OUTPUTS) of one configuration."""
    out = np.zeros((1, u.shape[0], N_OUTPUTS))
    run_open_loop(compile_params(cfg, dt)[None], np.ascontiguousarray(u, dtype=np.float64), out)
    return out[0]


# compile (or load the numba cache) once, outside every timed example
run(CueingConfig(), np.tile([0.0, 0.0, -G, 0.0, 134.0, 0.0, 0.0, 0.0, 0.5], (4, 1)))


# ---------------------------------------------------------------- strategies

def pos(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def configs(draw, absurd: bool = False, safety: bool = True):
    """A random valid configuration whose filters are numerically stable at 60 Hz
    (time constants above dt/2, accelerometer break below 1/dt); ``absurd`` draws
    loop gains far beyond anything flyable and filter settings the validators
    accept but whose explicit discretisations diverge at 60 Hz (forward Euler
    needs tau > dt/2, Adams-Bashforth 2 needs w dt < 1)."""
    alg = draw(st.sampled_from(["CW", "AF1", "AF2"]))
    heave = {
        "algorithm": alg,
        "kp": draw(pos(1e3, 1e9) if absurd else pos(0.0, 20.0)),
        "sc2": draw(pos(0.0, 10.0) if absurd else pos(0.0, 1.0)),
        "tau_il_s": draw(pos(1e-3, 5.0) if absurd else pos(0.02, 5.0)),
        "tau_ol_s": draw(pos(1e-3, 20.0) if absurd else pos(0.02, 20.0)),
        "ki_per_s": draw(st.one_of(st.just(0.0), pos(1e2, 1e6) if absurd else pos(0.0, 2.0))),
        "washout_order": draw(st.integers(1, 3)),
        "washout_zeta": draw(pos(0.3, 2.0)),
    }
    if absurd:
        heave["accel_lp_rad_s"] = draw(st.sampled_from([3.0, 30.0, 100.0, 1000.0]))
    v_per_deg = st.floats(0.001, 0.2).flatmap(lambda m: st.sampled_from([m, -m]))
    limits = {
        "pitch_min_deg": -draw(pos(0.5, 60.0)),
        "pitch_max_deg": draw(pos(0.5, 60.0)),
        "roll_max_deg": draw(pos(0.5, 60.0)),
        "yaw_max_deg": draw(pos(0.5, 60.0)),
        "volt_limit_v": draw(pos(0.05, 10.0)),
        "pitch_v_per_deg": draw(v_per_deg),
        "roll_v_per_deg": draw(v_per_deg),
        "yaw_v_per_deg": draw(v_per_deg),
        "qdot_limit_dps2": draw(st.sampled_from([9999.0, 100.0, 1e9])),
    }
    if absurd:
        limits["tau_floor_s"] = draw(st.sampled_from([0.01, 0.0]))
    data = {
        "name": "random",
        "heave": heave,
        "sway": {"washout_order": draw(st.integers(1, 3))},
        "tilt": {"enabled": draw(st.booleans()), "mode": draw(st.sampled_from(["output", "command", "off"]))},
        "schedule": {"enabled": draw(st.booleans())},
        "options": {"startup": draw(st.sampled_from(["settled", "listing"])), "anti_windup": draw(st.booleans())},
        "limits": limits,
    }
    if safety:
        data["safety"] = {"hold_timeout_s": draw(pos(0.0, 0.5)), "fade_rate_dps": draw(pos(1.0, 30.0)),
                          "fade_accel_dps2": draw(pos(2.0, 100.0))}
    return from_mapping(CueingConfig, data, source="test")


def flight_inputs(rng: np.random.Generator, n: int) -> np.ndarray:
    """Smooth flight-like inputs (T, 9) in layout U_*: a few sines plus noise."""
    t = np.arange(n) * DT

    def wave(amp):
        f = rng.uniform(0.05, 3.0, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        a = rng.uniform(0, amp, 3)
        return (a[:, None] * np.sin(2 * np.pi * f[:, None] * t + ph[:, None])).sum(0) + rng.normal(0, amp / 50, n)

    u = np.empty((n, N_INPUTS))
    u[:, U_AX_FPS2] = wave(6.0)
    u[:, U_AY_FPS2] = wave(4.0)
    u[:, U_AZ_FPS2] = -G + wave(16.0)
    u[:, U_P_DPS] = wave(40.0)
    u[:, U_QBAR_PSF] = rng.uniform(100.0, 500.0) + wave(30.0)
    u[:, U_THETA_MEAS_DEG] = wave(8.0)
    u[:, U_PHI_MEAS_DEG] = wave(8.0)
    u[:, U_PSI_MEAS_DEG] = wave(5.0)
    u[:, U_ACCEL_MEAS_V] = 0.5 + wave(0.1)
    return u


@st.composite
def finite_inputs(draw, n: int = N_FRAMES, extreme: bool = True):
    """Flight-like inputs, optionally with samples of magnitude up to 1e12 anywhere."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    u = flight_inputs(rng, n)
    if extreme and draw(st.booleans()):
        k = draw(st.integers(1, 60))
        rows, cols = rng.integers(0, n, k), rng.integers(0, N_INPUTS, k)
        u[rows, cols] = rng.choice([-1.0, 1.0], k) * 10.0 ** rng.uniform(2.0, 12.0, k)
    return u


@st.composite
def inputs_with_bad(draw, n: int = N_FRAMES):
    """Finite inputs with NaN/+inf/-inf sprinkled over any columns (isolated
    samples and runs), the four feedback columns included."""
    u = draw(finite_inputs(n))
    spots = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, N_INPUTS - 1), st.sampled_from(BAD),
                                    st.integers(1, 40)), max_size=12))
    for k, c, v, length in spots:
        u[k:k + length, c] = v
    return u


def input_table(u: np.ndarray) -> FrameTable:
    n = u.shape[0]
    return FrameTable({"t_s": np.arange(n) * DT, "ax_fps2": u[:, U_AX_FPS2], "ay_fps2": u[:, U_AY_FPS2],
                       "az_fps2": u[:, U_AZ_FPS2], "p_dps": u[:, U_P_DPS], "qbar_psf": u[:, U_QBAR_PSF]})


def table_outputs(tab: FrameTable) -> np.ndarray:
    return np.stack([tab[name] for name in OUTPUT_NAMES], axis=1)


# ---------------------------------------------------------------- the envelope

def input_bounds(cfg: CueingConfig):
    """(lo, hi, jump) per input channel, layout U_*, from the safety section."""
    sf = cfg.safety
    a, r, ang, v = sf.accel_max_fps2, sf.roll_rate_max_dps, sf.angle_max_deg, sf.accel_v_max
    lo = np.array([-a, -a, -a, -r, sf.qbar_min_psf, -ang, -ang, -ang, -v])
    hi = np.array([a, a, a, r, sf.qbar_max_psf, ang, ang, ang, v])
    jump = np.array([sf.accel_jump_fps2] * 3 + [sf.roll_rate_jump_dps, sf.qbar_jump_psf] + [sf.angle_jump_deg] * 3
                    + [sf.accel_v_jump_v])
    return lo, hi, jump


def held_samples(cfg: CueingConfig, u: np.ndarray) -> np.ndarray:
    """The envelope's rule, written out sample by sample: (T, 9) True where an
    input is held. A sample is good when it lies in [lo, hi] and within
    jump * (frames held in a row + 1) of its channel's last good value; the
    last good values start at the first frame's in-range inputs, else level
    flight (a_z = -g, the accelerometer at 1 g)."""
    lo, hi, jump = input_bounds(cfg)
    good = np.zeros(N_INPUTS)
    good[U_AZ_FPS2], good[U_ACCEL_MEAS_V] = -G, 1.0 / cfg.accel.g_per_v
    first = (u[0] >= lo) & (u[0] <= hi)
    good[first] = u[0, first]
    count = np.zeros(N_INPUTS)
    held = np.zeros(u.shape, dtype=bool)
    for k in range(u.shape[0]):
        with np.errstate(invalid="ignore", over="ignore"):
            ok = (u[k] >= lo) & (u[k] <= hi) & (np.abs(u[k] - good) <= jump * (count + 1.0))
        good[ok] = u[k, ok]
        count = np.where(ok, 0.0, count + 1.0)
        held[k] = ~ok
    return held


def assert_envelope(cfg: CueingConfig, u: np.ndarray, o: np.ndarray, aircraft_only: bool = False) -> None:
    """Finite outputs, clamps, volts = clamp(deg * V/deg), held flag, latched
    fault. ``aircraft_only``: ``u`` holds the aircraft inputs of a closed-loop
    run, whose held frames must include those the aircraft inputs imply."""
    bad_rows, bad_cols = np.nonzero(~np.isfinite(o))
    assert bad_rows.size == 0, (f"non-finite {OUTPUT_NAMES[bad_cols[0]]} = {o[bad_rows[0], bad_cols[0]]}"
                                f" at frame {bad_rows[0]}")
    lim = cfg.limits
    th, ph, ps = o[:, O_THETA_CMD_DEG], o[:, O_PHI_CMD_DEG], o[:, O_PSI_CMD_DEG]
    assert th.min() >= lim.pitch_min_deg and th.max() <= lim.pitch_max_deg
    assert np.abs(ph).max() <= lim.roll_max_deg
    assert np.abs(ps).max() <= lim.yaw_max_deg
    vl = lim.volt_limit_v
    for volts, deg, k in ((O_PITCH_CMD_V, th, lim.pitch_v_per_deg), (O_ROLL_CMD_V, ph, lim.roll_v_per_deg), (O_YAW_CMD_V, ps, lim.yaw_v_per_deg)):
        assert np.abs(o[:, volts]).max() <= vl
        assert np.array_equal(o[:, volts], np.clip(deg * k, -vl, vl))
    if aircraft_only:
        full = np.hstack([u[:, :5], np.zeros((u.shape[0], 4))])
        full[:, U_ACCEL_MEAS_V] = 1.0 / cfg.accel.g_per_v
        held = held_samples(cfg, full)[:, :5].any(axis=1)
        assert np.all(o[held, O_INPUT_HELD] == 1.0)
    else:
        assert np.array_equal(o[:, O_INPUT_HELD], held_samples(cfg, u).any(axis=1).astype(float))
    fault = o[:, O_FAULT]
    assert set(np.unique(fault)) <= {0.0, 1.0} and np.all(np.diff(fault) >= 0.0), "fault must latch"


@FAST
@given(cfg=configs(), u=inputs_with_bad())
def test_open_loop_envelope_with_extreme_and_non_finite_inputs(cfg, u):
    assert_envelope(cfg, u, run(cfg, u))


@FAST
@given(cfg=configs(), u=finite_inputs())
def test_closed_loop_envelope_rigid_beam(cfg, u):
    (tab,), _ = replay(input_table(u), [cfg], plant="rigid-beam", seed=1)
    o = table_outputs(tab)
    fb = np.stack([tab[n] for n in ("theta_meas_deg", "phi_meas_deg", "psi_meas_deg", "accel_meas_v")], axis=1)
    assert np.isfinite(fb).all()
    assert_envelope(cfg, u, o, aircraft_only=True)


@settings(max_examples=60, deadline=None)
@given(cfg=configs(absurd=True), u=finite_inputs())
def test_absurd_gains_closed_loop_never_non_finite(cfg, u):
    """Gains up to 1e9 against the plant, diverging filter settings and extreme
    inputs blow the loop up internally; the outputs stay finite and clamped."""
    (tab,), _ = replay(input_table(u), [cfg], plant="rigid-beam", seed=2)
    assert_envelope(cfg, u, table_outputs(tab), aircraft_only=True)


@FAST
@given(cfg=configs(absurd=True), u=inputs_with_bad())
def test_absurd_gains_open_loop_never_non_finite(cfg, u):
    assert_envelope(cfg, u, run(cfg, u))


# Configurations the validators accept whose explicit discretisations diverge
# at 60 Hz (forward Euler needs tau > dt/2, AB2 needs w dt < 1). CW's
# accelerometer filters do not feed pitch, so their divergence shows in the
# internals only; in AF the QDOTLIM clamp turns an infinite a_zHF into a finite
# pitch acceleration: both once gave non-finite outputs without a fault.
UNSTABLE = {
    "CW, accelerometer low-pass 1000 rad/s": {"heave": {"algorithm": "CW", "accel_lp_rad_s": 1000.0}},
    "AF2, tau_ol_s 0.002 s": {"heave": {"algorithm": "AF2", "tau_ol_s": 0.002, "ki_per_s": 1.0, "washout_order": 2}},
    "AF1, no tau floor, tau_il_s 0.002 s": {"heave": {"algorithm": "AF1", "tau_il_s": 0.002},
                                              "limits": {"tau_floor_s": 0.0}},
}


@pytest.mark.parametrize("case", list(UNSTABLE))
def test_diverging_filters_never_give_non_finite_outputs(case):
    cfg = from_mapping(CueingConfig, UNSTABLE[case])
    u = flight_inputs(np.random.default_rng(7), 600)
    o = run(cfg, u)
    assert_envelope(cfg, u, o)
    if cfg.heave.feedback:  # a diverged pitch path must fault, not run on a clamped infinity
        assert o[-1, O_FAULT] == 1.0


# ---------------------------------------------------------------- hold semantics

@st.composite
def held_case(draw):
    """A configuration whose timeout outlasts one frame, finite inputs, and a
    frame k >= 1, a column and a bad value for it."""
    cfg = draw(configs())
    hold = draw(pos(2.0 * DT, 0.5))
    cfg = dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, hold_timeout_s=hold))
    u = draw(finite_inputs(extreme=False))
    return cfg, u, draw(st.integers(1, N_FRAMES - 1)), draw(st.integers(0, N_INPUTS - 1)), draw(st.sampled_from(BAD))


ALL_BUT_HELD = [c for c in range(N_OUTPUTS) if c != O_INPUT_HELD]
JUMPS = ("accel_jump_fps2", "roll_rate_jump_dps", "qbar_jump_psf", "angle_jump_deg", "accel_v_jump_v")


def without_jump_bounds(cfg: CueingConfig) -> CueingConfig:
    """The configuration with the rate-of-change bounds out of reach: the
    reference for a forward fill, whose return to live input is a step that
    the envelope accepts only because its allowance grew while holding."""
    return dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, **{n: 1e300 for n in JUMPS}))


@FAST
@given(case=held_case())
def test_single_bad_frame_is_an_exact_hold(case):
    cfg, u, k, c, bad = case
    ua, ub = u.copy(), u.copy()
    ua[k, c] = bad
    ub[k, c] = u[k - 1, c]
    oa, ob = run(cfg, ua), run(without_jump_bounds(cfg), ub)
    assert oa[:, ALL_BUT_HELD].tobytes() == ob[:, ALL_BUT_HELD].tobytes()
    assert np.flatnonzero(oa[:, O_INPUT_HELD]).tolist() == [k] and not ob[:, O_INPUT_HELD].any()


@FAST
@given(case=held_case(), data=st.data())
def test_dropouts_shorter_than_the_timeout_are_a_forward_fill(case, data):
    """Several runs of bad samples, each shorter than the timeout, in several
    columns: the same outputs as the inputs with each bad sample replaced by
    its column's last good value."""
    cfg, u, _, _, _ = case
    hold_frames = int(cfg.safety.hold_timeout_s / DT - 1e-9)  # runs of this many frames never latch
    ua = u.copy()
    injected = np.zeros(u.shape, dtype=bool)
    for _ in range(data.draw(st.integers(1, 6))):
        k = data.draw(st.integers(1, N_FRAMES - 1))
        length = data.draw(st.integers(1, max(1, hold_frames)))
        c = data.draw(st.integers(0, N_INPUTS - 1))
        ua[k:k + length, c] = data.draw(st.sampled_from(BAD))
        injected[k:k + length, c] = True
    bad_rows = injected.any(axis=1)
    # the longest run of consecutive frames with any bad input must stay within the timeout
    longest, cur = 0, 0
    for b in bad_rows:
        cur = cur + 1 if b else 0
        longest = max(longest, cur)
    assume(longest <= hold_frames)
    ub = ua.copy()
    for k in range(1, N_FRAMES):
        ub[k, injected[k]] = ub[k - 1, injected[k]]
    oa, ob = run(cfg, ua), run(without_jump_bounds(cfg), ub)
    assert oa[:, ALL_BUT_HELD].tobytes() == ob[:, ALL_BUT_HELD].tobytes()
    assert np.array_equal(oa[:, O_INPUT_HELD], bad_rows.astype(float))
    assert not oa[:, O_FAULT].any()


# ---------------------------------------------------------------- implausible input

SPIKES = st.one_of(st.floats(), st.sampled_from([1e308, -1e308, math.inf, -math.inf, math.nan, -1.0]))


@FAST
@given(case=held_case(), v=SPIKES)
def test_spike_of_any_size_is_a_one_frame_hold(case, v):
    """One sample of any value (any float, +-1e308, non-finite, a negative
    q-bar) at any frame of any channel: if it is implausible (out of range, or
    more than one jump bound from the previous sample) the run is exactly the
    run with that sample zero-order held, held is flagged on that frame only,
    nothing faults; a plausible one is live input. Either way the envelope holds."""
    cfg, u, k, c, _ = case
    lo, hi, jump = input_bounds(cfg)
    assert not held_samples(cfg, u).any()  # the flight-like inputs are plausible throughout
    ua = u.copy()
    ua[k, c] = v
    oa = run(cfg, ua)
    assert_envelope(cfg, ua, oa)
    assert not oa[:, O_FAULT].any()
    if not (lo[c] <= v <= hi[c] and abs(v - u[k - 1, c]) <= jump[c]):
        ub = u.copy()
        ub[k, c] = u[k - 1, c]
        assert oa[:, ALL_BUT_HELD].tobytes() == run(without_jump_bounds(cfg), ub)[:, ALL_BUT_HELD].tobytes()
        assert np.flatnonzero(oa[:, O_INPUT_HELD]).tolist() == [k]


@st.composite
def cw_heave_case(draw):
    """Classical washout (fixed Sc2, first-order washout) with flight-like
    inputs, and a spike of any value in a_z at frame k >= 1. The listing's chain
    (1/s^2 integrators, hard clamps, the -g reference), for which the distance
    below is exact: the envelope in front of it is the same in every mode."""
    cfg = from_mapping(CueingConfig, {"heave": {"algorithm": "CW", "sc2": draw(pos(0.0, 1.0)),
                                                "tau_il_s": draw(pos(0.02, 5.0))},
                                      "schedule": {"enabled": False}, "tilt": {"enabled": draw(st.booleans())},
                                      "options": {"reference": "listing", "neutral_return_rad_s": 0.0},
                                      "limits": {"envelope": "listing"}})
    u = draw(finite_inputs(extreme=False))
    return cfg, u, draw(st.integers(1, N_FRAMES - 1)), draw(SPIKES)


@FAST
@given(case=cw_heave_case())
def test_spike_moves_pitch_at_most_by_the_one_frame_pulse_bound(case):
    """The stated distance. The envelope turns a spike in a_z at frame k into a
    one-frame change e of the input (e = u[k-1] - u[k] when held, the spike's
    own excess when plausible, so |e| <= jump bound + |u[k] - u[k-1]| and
    never more than 2 x 20 g). Through CW's Sc2, the first-order washout
    (forward Euler, tau) and the two integrators of QDOTMOT = -R2D a_zHF /
    (XMP cos roll), a one-frame pulse of area e dt leaves pitch off by at most
    (R2D / XMP) Sc2 |e| dt (tau - dt) / cos(roll_max) at any later frame (the
    washed-out pulse's integral decays geometrically; its double integral is
    the tau e dt of a first-order high-pass); clamps only shrink differences.
    So |delta theta_cmd| <= (R2D / XMP) Sc2 |e| dt tau / cos(roll_max)."""
    cfg, u, k, v = case
    lo, hi, jump = input_bounds(cfg)
    ua = u.copy()
    ua[k, U_AZ_FPS2] = v
    live = lo[U_AZ_FPS2] <= v <= hi[U_AZ_FPS2] and abs(v - u[k - 1, U_AZ_FPS2]) <= jump[U_AZ_FPS2]
    e = abs((v if live else u[k - 1, U_AZ_FPS2]) - u[k, U_AZ_FPS2])
    oa, o = run(cfg, ua), run(cfg, u)
    assert_envelope(cfg, ua, oa)
    lim = cfg.limits
    bound = (57.2957795 / lim.xmp_ft) * cfg.heave.sc2 * e * DT * max(cfg.heave.tau_il_s, lim.tau_floor_s) \
        / math.cos(math.radians(lim.roll_max_deg))
    assert np.abs(oa[:, O_THETA_CMD_DEG] - o[:, O_THETA_CMD_DEG]).max() <= bound * (1.0 + 1e-9) + 1e-12
    assert not oa[:, O_FAULT].any()


@pytest.mark.parametrize("col, value", [(U_AZ_FPS2, 1e308), (U_QBAR_PSF, -1.0), (U_QBAR_PSF, 1e308), (U_P_DPS, -1e308),
                                        (U_ACCEL_MEAS_V, 20.0), (U_THETA_MEAS_DEG, 1e308)])
def test_absurd_sample_from_the_issue_does_not_pin_the_base(col, value):
    """Issue 6 item 3: one cell of a_z = 1e308 pinned theta_cmd at +40 deg with
    fault 0. Every preset, one absurd cell at 30 s: held for that frame, the
    rest of the run is the run with the previous sample in its place."""
    u = flight_inputs(np.random.default_rng(3), 3600)
    k = 1800
    ua = u.copy()
    ua[k, col] = value
    ub = u.copy()
    ub[k, col] = u[k - 1, col]
    for name in preset_names():
        cfg = load_config(name)
        oa = run(cfg, ua)
        assert np.flatnonzero(oa[:, O_INPUT_HELD]).tolist() == [k] and not oa[:, O_FAULT].any(), name
        assert oa[:, ALL_BUT_HELD].tobytes() == run(without_jump_bounds(cfg), ub)[:, ALL_BUT_HELD].tobytes(), name


@pytest.mark.parametrize("key, value", [("accel_max_fps2", 0.0), ("qbar_jump_psf", -5.0), ("angle_max_deg", math.inf),
                                        ("accel_v_jump_v", math.nan), ("qbar_min_psf", -math.inf),
                                        ("qbar_min_psf", 3000.0)])
def test_invalid_input_bounds_are_rejected_by_name(key, value):
    """A bound that is not positive and finite (or a q-bar range that is
    empty) would let implausible input through: a clear error naming it."""
    with pytest.raises(ConfigError) as exc:
        from_mapping(CueingConfig, {"safety": {key: value}}, source="cfg.toml")
    assert exc.value.field == f"safety.{key}" and "cfg.toml" in str(exc.value)


# ---------------------------------------------------------------- fault and fade

def bang_bang_time(x0: float, v0: float, vmax: float, amax: float) -> float:
    """Upper bound on the time to bring (x0, v0) to rest at 0 with |v| <= vmax,
    |a| <= amax: stop first (t = |v0|/a, adding v0^2/2a of travel in the worst
    case), then the rest-to-rest profile over the distance D: trapezoid
    D/vmax + vmax/amax when D >= vmax^2/amax, else triangle 2 sqrt(D/amax)."""
    t_stop = abs(v0) / amax
    d = abs(x0) + v0 * v0 / (2.0 * amax)
    rest = d / vmax + vmax / amax if d >= vmax * vmax / amax else 2.0 * math.sqrt(d / amax)
    return t_stop + rest


def build_fault_case(cfg: CueingConfig, seed: int, k0: int, col: int, bad: float, recover: bool):
    """Flight-like inputs (from ``seed``) long enough for the slowest possible
    fade, and a dropout in column ``col`` from frame k0: to the end, or
    (``recover``) just long enough to latch and then good inputs again (the
    fault must stay)."""
    s, lim = cfg.safety, cfg.limits
    worst = max(lim.pitch_max_deg, -lim.pitch_min_deg, lim.roll_max_deg, lim.yaw_max_deg)
    t_fade = bang_bang_time(worst, s.fade_rate_dps, s.fade_rate_dps, s.fade_accel_dps2)
    n = k0 + int((s.hold_timeout_s + t_fade) / DT) + 120
    u = flight_inputs(np.random.default_rng(seed), n)
    end = k0 + int(math.ceil(s.hold_timeout_s / DT)) + 2 if recover else n
    u[k0:end, col] = bad
    return cfg, u, k0


@st.composite
def fault_case(draw):
    """A random configuration and a dropout long enough to latch (build_fault_case)."""
    return build_fault_case(draw(configs()), draw(st.integers(0, 2**32 - 1)), draw(st.integers(60, 400)),
                            draw(st.integers(0, N_INPUTS - 1)), draw(st.sampled_from(BAD)), draw(st.booleans()))


def check_fade(cfg: CueingConfig, u: np.ndarray, k0: int) -> None:
    """The fault contract for a dropout from frame k0 that outlasts the timeout:
    latch time, rate and rate-step limits from the second fault frame on, no
    crossing of neutral, arrival on exactly 0 within the bang-bang bound, and
    staying there."""
    s = cfg.safety
    vmax, amax = s.fade_rate_dps, s.fade_accel_dps2
    o = run(cfg, u)
    assert_envelope(cfg, u, o)
    fault = o[:, O_FAULT]
    assert not fault[:k0].any()
    kf = int(np.flatnonzero(fault)[0])
    # latched on the first frame at which the dropout has lasted longer than the timeout
    assert (kf - k0 + 1) * DT > s.hold_timeout_s - 1e-9 and (kf - k0) * DT <= s.hold_timeout_s + 1e-9
    assert fault[kf:].all()
    assert not o[kf:, [O_AZHF_FPS2, O_AMOTZ_FPS2, O_ERR_FPS2, O_AZOL_G, O_ACCEL_FILT_G]].any()
    for ax in AXES:
        name = OUTPUT_NAMES[ax]
        x = o[kf - 1:, ax]  # the last normal command, then the fade
        r = np.diff(x) / DT
        assert np.abs(r).max() <= vmax * (1 + 1e-9), f"{name}: fade faster than fade_rate_dps"
        steps = np.abs(np.diff(r))  # rate steps from the second fault frame on
        assert steps.size == 0 or steps.max() <= amax * DT * (1 + 1e-9) + 1e-12, \
            f"{name}: rate step {steps.max() / DT:.4g} deg/s^2 > fade_accel_dps2 {amax}"
        assert np.all(x * np.sign(x[np.flatnonzero(x)[:1]].sum()) >= 0.0), f"{name}: fade crosses neutral"
        zero = np.flatnonzero(x == 0.0)
        assert zero.size, f"{name}: never reaches neutral"
        land = int(zero[0])
        assert not x[land:].any(), f"{name}: leaves neutral after reaching it (by {np.abs(x[land:]).max():.3g} deg)"
        v0 = float(np.clip((o[kf - 1, ax] - o[kf - 2, ax]) / DT, -vmax, vmax))
        # within the continuous-time bound plus a frame of discretisation
        assert land * DT <= bang_bang_time(x[0], v0, vmax, amax) + DT, f"{name}: fade slower than the profile"
        # |x| rises (if the last command moved outward) then only falls
        mag = np.abs(x[:land + 1])
        peak = int(np.argmax(mag))
        assert np.all(np.diff(mag[:peak + 1]) >= 0.0) and np.all(np.diff(mag[peak:]) <= 0.0), name


def _fade_case(kind: str, **safety):
    """(config, inputs, first bad frame) whose fault latches with the roll axis
    in a chosen state. ``rest``: at rest 0.86 deg off neutral after a roll-rate
    pulse; ``toward``: sweeping toward neutral at 28 deg/s 0.31 deg away (the
    old fade stopped it dead at neutral); ``clamp``: rising at 5 deg/s 0.48 deg
    below the 20 deg roll clamp (the old fade ran into the clamp); ``parked``:
    at rest on the roll clamp (``roll_max_deg``, default 20). The dropout is in
    a_x, which does not feed roll, so roll up to the latch is the clean run's."""
    roll_max = safety.pop("roll_max_deg", 20.0)
    n = 900 if kind != "parked" else 2400
    t = np.arange(n) * DT
    u = np.zeros((n, N_INPUTS))
    u[:, U_AZ_FPS2], u[:, U_QBAR_PSF], u[:, U_ACCEL_MEAS_V] = -G, 134.0, 0.5
    # the listing's hard roll clamp (no braking), which these cases place the fade against
    cfg = from_mapping(CueingConfig, {"heave": {"algorithm": "CW"},
                                      "limits": {"roll_max_deg": roll_max, "envelope": "listing"},
                                      "safety": {"hold_timeout_s": 0.0 if kind in ("toward", "clamp") else 0.25,
                                                 **safety}})
    if kind == "rest":
        u[:, U_P_DPS] = np.where((t > 0.5) & (t < 1.0), 200.0, 0.0)
        k0 = 200
    elif kind == "parked":
        u[:, U_P_DPS] = np.where(t > 0.5, 200.0, 0.0)
        k0 = 300
    elif kind == "toward":
        u[:, U_P_DPS] = 200.0 * np.sin(2 * np.pi * 0.5 * t)
        ph = run(cfg, u)[:, O_PHI_CMD_DEG]
        k0 = next(k for k in range(120, n - 1) if ph[k] > 0.0 >= ph[k + 1]) + 1  # neutral next frame
    else:
        u[:, U_P_DPS] = np.where(t > 0.5, 200.0, 0.0)
        ph = run(cfg, u)[:, O_PHI_CMD_DEG]
        k0 = next(k for k in range(n) if ph[k] > 19.5) + 1
    u[k0:, U_AX_FPS2] = np.nan  # with hold_timeout_s = 0 latched on the first bad frame
    return cfg, u, k0


def _roll_sine_case():
    """The draw that left neutral: a 0.135 Hz roll-rate sine, a_x lost from
    frame 364 with no hold, fade 5 deg/s, 100 deg/s^2. The roll fade landed on
    0.0 with v = -x/dt a round-off above the park test's |v| <= delta, so the
    next frame moved it 5.8e-15 deg off neutral and back."""
    n = 900
    t = np.arange(n) * DT
    u = np.zeros((n, N_INPUTS))
    u[:, U_AZ_FPS2], u[:, U_QBAR_PSF], u[:, U_ACCEL_MEAS_V] = -G, 134.0, 0.5
    u[:, U_P_DPS] = 264.21473104681377 * np.sin(2 * np.pi * 0.13518271357340042 * t)
    u[364:, U_AX_FPS2] = np.nan
    cfg = from_mapping(CueingConfig, {"heave": {"algorithm": "CW"}, "limits": {"envelope": "listing"},
                                      "safety": {"hold_timeout_s": 0.0, "fade_rate_dps": 5.0,
                                                 "fade_accel_dps2": 100.0}})
    return cfg, u, 364


@settings(max_examples=150, deadline=None)
@example(case=_roll_sine_case())
@example(case=_fade_case("rest"))
@example(case=_fade_case("toward"))
@example(case=_fade_case("clamp"))
@given(case=fault_case())
def test_long_dropout_latches_fault_and_fades_to_neutral(case):
    check_fade(*case)


@pytest.mark.parametrize("roll_max_deg, rate, accel", [(10.0, 2.0, 4.0), (2.0, 1.0, 2.0), (4.0, 1.0, 2.0)])
def test_fade_stays_exactly_on_neutral(roll_max_deg, rate, accel):
    """From rest on a clamp: the landing leaves no round-off speed behind (the
    first fade stepped a few 1e-15 deg through neutral and back here)."""
    check_fade(*_fade_case("parked", roll_max_deg=roll_max_deg, fade_rate_dps=rate, fade_accel_dps2=accel))


def test_fade_from_rest_has_no_outward_motion_and_honours_the_rate_limit():
    cfg, u, _ = _fade_case("rest")
    o = run(cfg, u)
    kf = int(np.flatnonzero(o[:, O_FAULT])[0])
    x = o[kf - 1:, O_PHI_CMD_DEG]
    assert 0.5 < x[0] < 1.5 and np.all(np.diff(x) <= 0.0) and np.all(x >= 0.0) and x[-1] == 0.0


# ---------------------------------------------------------------- inert on finite inputs

@FAST
@given(cfg=configs(safety=False), u=finite_inputs(extreme=False), safety=st.tuples(pos(0.0, 0.5), pos(1.0, 30.0),
                                                                                   pos(2.0, 100.0)))
def test_safety_settings_change_nothing_on_finite_inputs(cfg, u, safety):
    """Finite flight-like inputs: never held, never faulted, and the safety
    settings do not alter a single bit of any output."""
    o = run(cfg, u)
    assert not o[:, O_INPUT_HELD].any() and not o[:, O_FAULT].any()
    other = dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, hold_timeout_s=safety[0],
                                                                fade_rate_dps=safety[1], fade_accel_dps2=safety[2]))
    assert run(other, u).tobytes() == o.tobytes()


@pytest.mark.parametrize("history", ["fc1", "fc2"])
def test_thesis_presets_on_shipped_histories_never_hold_or_fault(history):
    """Every thesis preset, closed loop with its plant, over the shipped task
    history: the envelope never engages (and open loop on the recorded
    feedback of that run it does not either)."""
    h = histories.load(history)
    cfgs = [load_config(name) for name in preset_names()]
    tables, summaries = replay(h, cfgs)
    for cfg, tab, summ in zip(cfgs, tables, summaries):
        assert not tab["input_held"].any() and not tab["fault"].any() and summ.frames_fault == 0, cfg.name
        assert_envelope(cfg, np.zeros((h.n_frames, N_INPUTS)), table_outputs(tab))
    open_tables, _ = replay(tables[0], cfgs[:1], plant="none")
    assert not open_tables[0]["input_held"].any() and not open_tables[0]["fault"].any()
