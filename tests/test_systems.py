"""A new algorithm is one module: its tables, its kernels, ``register`` -- and it flies through
``ClosedLoop`` on the drivers of the one factory, untouched.

The test algorithm is a pure gain on the heave cue, theta_cmd = k (a_z - a_z,ref), clamped to the
pitch limits and sent as k_v theta_cmd volts; it also echoes the measured cab pitch it is wired
to. Flown on the fc1 history with the rigid-beam motion base, its commands, the wired feedback
and the fidelity sums are checked against what they must be, computed apart.
"""

from __future__ import annotations

from pathlib import Path

import numba as nb
import numpy as np
import pytest

from cueing.constants import G_FPS2
from cueing.layout import BLOCK_LEN, LANES, METRIC_NAMES, N_METRICS
from cueing.plant import PlantConfig, build_plant
from cueing.plant.layout import PLANT_OUTPUTS
from cueing.systems import Algorithm, ClosedLoop, Wiring, algorithm, drivers, offsets, plant, register
from cueing.tables import AIRCRAFT_INPUTS, Region

FC1 = Path(__file__).resolve().parents[1] / "maneuvers" / "histories" / "fc1.csv"

# ---- the algorithm's module: tables, kernels, registration ---------------------------------------
GAIN_PARAMS = Region("P", (
    ("k_deg_per_fps2", 1, "pitch command per ft/s^2 of heave cue"),
    ("az_ref_fps2", 1, "heave reference (level flight: -g)"),
    ("pitch_min_deg", 1, "command clamp"),
    ("pitch_max_deg", 1, "command clamp"),
    ("pitch_v_per_deg", 1, "command volts per degree"),
), "GainParamOffsets")
GAIN_STATE = Region("S", (("frames", 1, "frames since reset"),), "GainStateOffsets")
GAIN_INPUTS = Region("U", (("az_fps2", 1, "aircraft a_z, z down"), ("theta_meas_deg", 1, "measured cab pitch")),
                     "GainInputOffsets")
GAIN_OUTPUTS = Region("O", (
    ("theta_raw_deg", 1, "k (a_z - a_z,ref), before the clamp"),
    ("theta_cmd_deg", 1, "the clamped command"),
    ("pitch_cmd_v", 1, ""),
    ("roll_cmd_v", 1, "0"),
    ("yaw_cmd_v", 1, "0"),
    ("theta_echo_deg", 1, "the measured cab pitch this frame read"),
    ("fault", 1, "0: no safety envelope"),
), "GainOutputOffsets")
N_GAIN_PARAMS = GAIN_PARAMS.size
BASES = dict(params=0, state=GAIN_PARAMS.size, inputs=GAIN_PARAMS.size + GAIN_STATE.size,
             outputs=GAIN_PARAMS.size + GAIN_STATE.size + GAIN_INPUTS.size)
P = offsets(GAIN_PARAMS, BASES["params"])
S = offsets(GAIN_STATE, BASES["state"])
U = offsets(GAIN_INPUTS, BASES["inputs"])
O = offsets(GAIN_OUTPUTS, BASES["outputs"])


@nb.njit
def gain_load(w, P_rows, S_rows, i0, n):
    for i in range(n):
        for r in range(N_GAIN_PARAMS):
            w[P[0] + r * LANES + i] = P_rows[i0 + i, r]
        w[S.frames + i] = S_rows[i0 + i, 0]


@nb.njit
def gain_store(w, S_rows, i0, n):
    for i in range(n):
        S_rows[i0 + i, 0] = w[S.frames + i]


@nb.njit
def gain_reset(w, n):
    for i in range(n):
        w[S.frames + i] = 0.0


@nb.njit
def gain_frame(w, n):
    for i in range(n):
        raw = w[P.k_deg_per_fps2 + i] * (w[U.az_fps2 + i] - w[P.az_ref_fps2 + i])
        cmd = min(max(raw, w[P.pitch_min_deg + i]), w[P.pitch_max_deg + i])
        w[O.theta_raw_deg + i] = raw
        w[O.theta_cmd_deg + i] = cmd
        w[O.pitch_cmd_v + i] = cmd * w[P.pitch_v_per_deg + i]
        w[O.roll_cmd_v + i] = 0.0
        w[O.yaw_cmd_v + i] = 0.0
        w[O.theta_echo_deg + i] = w[U.theta_meas_deg + i]
        w[O.fault + i] = 0.0
        w[S.frames + i] += 1.0


GAIN = register(Algorithm("pure-gain", GAIN_PARAMS, GAIN_STATE, GAIN_INPUTS, GAIN_OUTPUTS, BASES,
                          load=gain_load, store=gain_store, reset=gain_reset, frame=gain_frame))


# ---- the test ---------------------------------------------------------------------------------------


def _fc1_inputs() -> tuple[np.ndarray, float]:
    data = np.genfromtxt(FC1, delimiter=",", names=True)
    return np.column_stack([data[name] for name in AIRCRAFT_INPUTS]), float(data["t_s"][1] - data["t_s"][0])


def test_a_registered_gain_flies_fc1_through_the_closed_loop():
    inputs, dt = _fc1_inputs()
    t = inputs.shape[0]
    gains = np.array([0.0, 0.4, 1.5])  # none, mild, one that drives the command onto its clamps
    rows = np.zeros((gains.size, GAIN_PARAMS.size))
    rows[:, GAIN_PARAMS.row["k_deg_per_fps2"]] = gains
    rows[:, GAIN_PARAMS.row["az_ref_fps2"]] = -G_FPS2
    rows[:, GAIN_PARAMS.row["pitch_min_deg"]] = -10.0
    rows[:, GAIN_PARAMS.row["pitch_max_deg"]] = 20.0
    rows[:, GAIN_PARAMS.row["pitch_v_per_deg"]] = 0.5
    base = build_plant(PlantConfig(), dt)
    loop = ClosedLoop(algorithm("pure-gain"), plant("motion-base"),
                      Wiring(sensors=(("theta_meas_deg", "theta_meas_deg"),)))
    d = drivers(loop)
    n = gains.size
    S_rows, PS, Y = np.zeros((n, 1)), np.tile(base.initial_state(), (n, 1)), np.zeros((n, PLANT_OUTPUTS.size))
    out = np.zeros((n, t, GAIN_OUTPUTS.size))
    fb = np.zeros((n, t, PLANT_OUTPUTS.size))
    metrics = np.zeros((n, N_METRICS))
    d.closed_loop_ser(rows, base.params[None, :], S_rows, PS, Y, inputs, out, fb, metrics, 0, np.zeros(BLOCK_LEN))

    col = GAIN_OUTPUTS.row
    az = inputs[:, AIRCRAFT_INPUTS.index("az_fps2")]
    raw = gains[:, None] * (az[None, :] + G_FPS2)
    np.testing.assert_array_equal(out[:, :, col["theta_raw_deg"]], raw)  # the command is k times the input
    np.testing.assert_array_equal(out[:, :, col["theta_cmd_deg"]], np.clip(raw, -10.0, 20.0))
    np.testing.assert_array_equal(out[:, :, col["pitch_cmd_v"]], np.clip(raw, -10.0, 20.0) * 0.5)
    # the wired sensor: what the algorithm read each frame is the plant's output before that frame
    theta_meas = fb[:, :, PLANT_OUTPUTS.row["theta_meas_deg"]]
    np.testing.assert_array_equal(out[:, :, col["theta_echo_deg"]], theta_meas)
    assert np.all(theta_meas[0] == 0.0) and np.ptp(theta_meas[2]) > 5.0  # k = 0 rests; k = 1.5 moves the cab
    assert np.all(S_rows[:, 0] == t)
    # the fidelity observer, from the recorded signals
    m = dict(zip(METRIC_NAMES, metrics.T))
    x, y = az + G_FPS2, fb[:, :, PLANT_OUTPUTS.row["az_cab_fps2"]] + G_FPS2
    cmd = out[:, :, col["theta_cmd_deg"]]
    assert np.all(m["n"] == t)
    np.testing.assert_allclose(m["sum_xy"], (x[None, :] * y).sum(axis=1), rtol=1e-9)
    np.testing.assert_allclose(m["sum_yy"], (y * y).sum(axis=1), rtol=1e-9)
    np.testing.assert_array_equal(m["max_abs_theta_cmd_deg"], np.abs(cmd).max(axis=1))
    clamped = ((cmd <= -10.0) | (cmd >= 20.0)).sum(axis=1)
    np.testing.assert_array_equal(m["frames_pitch_clamped"], clamped)
    assert clamped[2] > 0 and clamped[0] == 0


def test_a_name_is_registered_once_and_a_loop_needs_every_plant_input_driven():
    with pytest.raises(ValueError, match="registered already"):
        register(Algorithm("pure-gain", GAIN_PARAMS, GAIN_STATE, GAIN_INPUTS, GAIN_OUTPUTS, BASES,
                           load=gain_load, store=gain_store, reset=gain_reset, frame=gain_frame))
    half = ClosedLoop(GAIN, plant("motion-base"), Wiring(sensors=(), commands=(("pitch_cmd_v", "pitch_cmd_v"),)))
    with pytest.raises(ValueError, match="drive plant inputs"):
        half.bindings()
    with pytest.raises(ValueError, match="overlap"):
        Algorithm("clash", GAIN_PARAMS, GAIN_STATE, GAIN_INPUTS, GAIN_OUTPUTS, dict(BASES, state=1),
                  load=gain_load, store=gain_store, reset=gain_reset, frame=gain_frame)


def test_the_factory_gives_the_new_loop_its_recording_and_open_loop_drivers_too():
    # the recording driver writes only the columns asked for, each equal to the full closed loop's
    inputs, dt = _fc1_inputs()
    inputs = inputs[:600]
    t = inputs.shape[0]
    rows = np.zeros((2, N_GAIN_PARAMS))
    rows[:, GAIN_PARAMS.row["k_deg_per_fps2"]] = (0.7, 1.2)
    rows[:, GAIN_PARAMS.row["az_ref_fps2"]] = -G_FPS2
    rows[:, GAIN_PARAMS.row["pitch_min_deg"]] = -10.0
    rows[:, GAIN_PARAMS.row["pitch_max_deg"]] = 20.0
    rows[:, GAIN_PARAMS.row["pitch_v_per_deg"]] = 0.5
    base = build_plant(PlantConfig(model="identified"), dt)
    loop = ClosedLoop(GAIN, plant("motion-base"), Wiring(sensors=(("theta_meas_deg", "theta_meas_deg"),)))
    d = drivers(loop)

    def state():
        return np.zeros((2, 1)), np.tile(base.initial_state(), (2, 1)), np.zeros((2, PLANT_OUTPUTS.size))

    out = np.zeros((2, t, GAIN_OUTPUTS.size))
    fb = np.zeros((2, t, PLANT_OUTPUTS.size))
    d.closed_loop_ser(rows, base.params[None, :], *state(), inputs, out, fb, np.zeros((2, N_METRICS)), 0,
                      np.zeros(BLOCK_LEN))
    out_at = np.array([GAIN.at("outputs", "pitch_cmd_v")], dtype=np.int64)
    fb_at = np.array([plant("motion-base").at("accel_meas_v")], dtype=np.int64)
    rec_out, rec_fb = np.zeros((1, 2, t)), np.zeros((1, 2, t))
    none = np.zeros(0, dtype=np.int64)
    d.record_ser(rows, base.params[None, :], *state(), inputs, out_at, rec_out, fb_at, rec_fb, none, none,
                 np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(2))
    np.testing.assert_array_equal(rec_out[0], out[:, :, GAIN_OUTPUTS.row["pitch_cmd_v"]])
    np.testing.assert_array_equal(rec_fb[0], fb[:, :, PLANT_OUTPUTS.row["accel_meas_v"]])
    # open loop: the history's measured pitch in, echoed out; the command as closed loop (it reads a_z only)
    u = np.column_stack([inputs[:, AIRCRAFT_INPUTS.index("az_fps2")], np.linspace(-1.0, 1.0, t)])
    o = np.zeros((2, t, GAIN_OUTPUTS.size))
    d.open_loop_ser(rows, np.zeros((2, 1)), u, o, 0, np.zeros(BLOCK_LEN))
    np.testing.assert_array_equal(o[:, :, GAIN_OUTPUTS.row["theta_echo_deg"]], np.tile(u[:, 1], (2, 1)))
    np.testing.assert_array_equal(o[:, :, GAIN_OUTPUTS.row["theta_cmd_deg"]],
                                  out[:, :, GAIN_OUTPUTS.row["theta_cmd_deg"]])
