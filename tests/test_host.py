"""A host algorithm (``cueing.systems.HostAlgorithm``: one configuration at a time, on the host)
runs through the same loop as a kernel algorithm: the pure gain of tests/test_systems.py written
as a host algorithm gives, over the fc1 history with the motion base, bit for bit the commands,
sensors and fidelity sums of its kernel form, and a chunked run equals a whole one.

A configuration selects its algorithm by name (``algorithm = "..."``): the thesis core wrapped as a
host algorithm, and its kernels registered under a second name (drivers of their own loop), replay,
sweep and fly bit for bit as the thesis core does."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cueing.constants import G_FPS2
from cueing.host import HostGroup
from cueing.layout import BLOCK_LEN, N_METRICS
from cueing.plant import PlantConfig, build_plant
from cueing.plant.layout import PLANT_OUTPUTS
from cueing.systems import ClosedLoop, HostAlgorithm, Wiring, algorithm, drivers, plant, register
from test_systems import BASES, FC1, GAIN_INPUTS, GAIN_OUTPUTS, GAIN_PARAMS, _fc1_inputs

K = (0.0, 0.4, 1.5)
V_PER_DEG = 0.5


class _HostGain:
    """theta_cmd = clamp(k (a_z + g), -10, 20), as the kernel gain; plain Python per frame."""

    def __init__(self, k: float):
        self.k = k
        self.params_row = np.zeros(GAIN_PARAMS.size)
        for name, v in (("k_deg_per_fps2", k), ("az_ref_fps2", -G_FPS2), ("pitch_min_deg", -10.0),
                        ("pitch_max_deg", 20.0), ("pitch_v_per_deg", V_PER_DEG)):
            self.params_row[GAIN_PARAMS.row[name]] = v
        self.frames = 0

    def reset(self, u):
        self.frames = 0

    def frame(self, u, out, future):
        i, o = GAIN_INPUTS.row, GAIN_OUTPUTS.row
        raw = self.k * (u[i["az_fps2"]] - (-G_FPS2))
        cmd = min(max(raw, -10.0), 20.0)
        out[o["theta_raw_deg"]], out[o["theta_cmd_deg"]], out[o["pitch_cmd_v"]] = raw, cmd, cmd * V_PER_DEG
        out[o["roll_cmd_v"]] = out[o["yaw_cmd_v"]] = out[o["fault"]] = 0.0
        out[o["theta_echo_deg"]] = u[i["theta_meas_deg"]]
        self.frames += 1


HOST_GAIN = register(HostAlgorithm("host-gain", GAIN_PARAMS, GAIN_INPUTS, GAIN_OUTPUTS,
                                   {k: BASES[k] for k in ("params", "inputs", "outputs")},
                                   make=lambda k, dt_s: _HostGain(k)))
WIRING = Wiring(sensors=(("theta_meas_deg", "theta_meas_deg"),))


def _kernel_run(inputs, base):
    rows = np.zeros((len(K), GAIN_PARAMS.size))
    for i, k in enumerate(K):
        rows[i] = _HostGain(k).params_row
    n, t = len(K), inputs.shape[0]
    PS, Y = np.tile(base.initial_state(), (n, 1)), np.zeros((n, PLANT_OUTPUTS.size))
    out, fb, m = np.zeros((n, t, GAIN_OUTPUTS.size)), np.zeros((n, t, PLANT_OUTPUTS.size)), np.zeros((n, N_METRICS))
    d = drivers(ClosedLoop(algorithm("pure-gain"), plant("motion-base"), WIRING))
    d.closed_loop_ser(rows, base.params[None, :], np.zeros((n, 1)), PS, Y, inputs, out, fb, m, 0, np.zeros(BLOCK_LEN))
    return out, fb, m


def test_the_host_gain_equals_its_kernel_form_bit_for_bit_and_chunks_do_not_matter():
    inputs, dt = _fc1_inputs()
    base = build_plant(PlantConfig(), dt)
    out_k, fb_k, m_k = _kernel_run(inputs, base)
    loop = ClosedLoop(HOST_GAIN, plant("motion-base"), WIRING)
    n, t = len(K), inputs.shape[0]
    for cut in (t, 777):  # whole, then chunks of 777 frames
        g = HostGroup(loop, list(K), dt, np.tile(base.params, (n, 1)), base.initial_state())
        out, fb = np.zeros((n, t, GAIN_OUTPUTS.size)), np.zeros((n, t, PLANT_OUTPUTS.size))
        for a in range(0, t, cut):
            g.run(inputs[a:a + cut], out[:, a:a + cut], fb[:, a:a + cut])
        np.testing.assert_array_equal(out, out_k)
        np.testing.assert_array_equal(fb, fb_k)
        np.testing.assert_array_equal(g.metrics, m_k)
        assert all(inst.frames == t for inst in g.instances)
    assert np.ptp(fb[2, :, PLANT_OUTPUTS.row["theta_meas_deg"]]) > 5.0  # the large gain moves the cab


# ---- the thesis core as a host algorithm: the plumbing of replay, sweep and flight, bit for bit -------
from cueing.batch import reset_batch, step_batch  # noqa: E402
from cueing.core import THESIS  # noqa: E402
from cueing.layout import N_OUTPUTS, N_STATE  # noqa: E402
from cueing.params import compile_params  # noqa: E402


class _ThesisOnHost:
    """The thesis core one configuration and one frame at a time (``step_batch`` of one row)."""

    def __init__(self, cfg, dt_s):
        self.params_row = compile_params(cfg, dt_s)
        self._P, self._S = self.params_row[None, :], np.zeros((1, N_STATE))
        self._out = np.zeros((1, N_OUTPUTS))

    def reset(self, u):
        reset_batch(self._P, self._S, u[None, :])

    def frame(self, u, out, future):
        step_batch(self._P, self._S, u[None, :], self._out)
        out[:] = self._out[0]


THESIS_ON_HOST = register(HostAlgorithm("thesis-on-host", THESIS.params, THESIS.inputs, THESIS.outputs,
                                        {k: THESIS.bases[k] for k in ("params", "inputs", "outputs")},
                                        make=_ThesisOnHost))
# the thesis core's kernels registered under another name: a kernel algorithm other than the thesis core,
# selected by configuration, runs on drivers of its own loop (compiled apart)
THESIS_COPY = register(dataclasses.replace(THESIS, name="thesis-copy"))
SECOND = ("thesis-on-host", "thesis-copy")


def _as(cfg, algorithm):
    return dataclasses.replace(cfg, algorithm=algorithm, name=f"{cfg.name}@{algorithm}")


@pytest.mark.parametrize("algorithm", SECOND)
def test_replay_and_sweep_of_a_selected_algorithm_equal_the_thesis_core_bit_for_bit(tmp_path, algorithm):
    from cueing.presets import load_config
    from flightsim.configio import to_toml
    from flightsim.replay import replay
    from flightsim.sweep.task import Case, Task, run_task
    from maneuvers.io import read_history

    history = read_history(FC1)
    cfgs = [load_config("fc1/af1-1"), load_config("fc1/cw-1"), load_config("final")]
    tables, sums = replay(history, cfgs + [_as(c, algorithm) for c in cfgs], chunk_frames=1000)
    for i in range(len(cfgs)):
        a, b = tables[i], tables[i + len(cfgs)]
        for name in a.names:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
        assert sums[i].corr_az == sums[i + len(cfgs)].corr_az
        assert sums[i].frames_at_limit == sums[i + len(cfgs)].frames_at_limit
    inputs = {name: history[name] for name in ("t_s", "ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")}
    from flightsim.fidelity.metrics import METRIC_NAMES

    def run(configs):
        cases = [Case(i, c, []) for i, c in enumerate(configs)]
        return run_task(Task(0, "fc1", inputs, history.dt_s, cases, metrics=METRIC_NAMES)).results

    kernel = run(["fc1/af1-1", "fc1/cw-1"])
    files = []
    for n in ("fc1/af1-1", "fc1/cw-1"):
        files.append(tmp_path / f"{n.replace('/', '-')}.toml")
        files[-1].write_text(to_toml(_as(load_config(n), algorithm)))
    host = run([str(f) for f in files])
    for k, h in zip(kernel, host):
        assert not k.error and not h.error, (k.error, h.error)
        for m in METRIC_NAMES:
            assert k.values[m] == h.values[m] or (k.values[m] != k.values[m] and h.values[m] != h.values[m]), m



@pytest.mark.parametrize("algorithm", SECOND)
def test_a_flight_of_a_selected_algorithm_equals_the_thesis_core_bit_for_bit(algorithm):
    from cueing.presets import load_config
    from flightsim.fly.loop import Flight
    from flightsim.fly.scenario import load_scenario

    sc = load_scenario("fc1", {"duration_s": 6.0, "settle_s": 2.0})
    cfg = load_config(sc.cueing.config)
    runs = []
    for c in (cfg, _as(cfg, algorithm)):
        blocks = []
        rec = Flight(sc, [c]).run(observers=[lambda b: blocks.append((b.cueing.copy(), b.plant.copy()))])
        runs.append((np.concatenate([b[0] for b in blocks], axis=1), np.concatenate([b[1] for b in blocks], axis=1),
                     rec.metrics))
    (cue_k, plant_k, m_k), (cue_h, plant_h, m_h) = runs
    assert cue_k.shape[1] == round(6.0 * sc.rates.cueing_hz) and np.ptp(cue_k[0, :, 0]) > 0.1  # the cab moved
    np.testing.assert_array_equal(cue_h, cue_k)  # the core's outputs, every frame
    np.testing.assert_array_equal(plant_h, plant_k)  # the cab's sensors and truth
    np.testing.assert_array_equal(m_h, m_k)
