"""Thesis Sec. 5.4.2, "the measured accelerations were typically two to four times less than
that of the commanded" (docs/fidelity.md, row 3): on the CW presets, whose heave has no
feedback, the measurement is below the command at both sensor readings, and the loss at
the true reading is the core's 3 rad/s accelerometer filter (an independent construction:
scipy's Tustin filter of the command, not the core's Adams-Bashforth one)."""

import numpy as np
import pytest
from scipy import signal

from cueing.presets import load_config, preset_names
from flightsim.replay import replay
from maneuvers import histories

G_FPS2 = 32.174
LPF_RAD_S = 3.0  # Sec. 4.2.2: the accelerometer's first-order low-pass


def _filtered(a: np.ndarray, dt_s: float) -> np.ndarray:
    b, den = signal.bilinear([LPF_RAD_S], [1.0, LPF_RAD_S], fs=1.0 / dt_s)
    return signal.lfilter(b, den, a, zi=signal.lfilter_zi(b, den) * a[0])[0]


@pytest.mark.parametrize("fc", ["fc1", "fc2"])
def test_cw_measured_is_below_commanded_by_the_accelerometer_filter(fc):
    hist = histories.load(fc)
    dt_s = float(hist["t_s"][1] - hist["t_s"][0])
    names = [n for n in preset_names() if n.startswith(f"{fc}/cw-")]
    cfgs = [load_config(n) for n in names]
    tables, _ = replay(hist, cfgs)
    for name, cfg, t in zip(names, cfgs, tables):
        cmd = t["azhf_fps2"]
        code = G_FPS2 * t["accel_filt_g"]  # the core's reading, volts at the listing's 0.5 V/g
        true = code / (cfg.plant.sensor.sensitivity_v_per_g * cfg.accel.g_per_v)
        assert cmd.std() > true.std() > code.std() > 0.0, name
        # a cab that follows its command, read through 3/(s+3): the same ratio within 3 %
        # (a 6 rad/s servo in place of 45 rad/s already misses it by 4 % on fc1/cw-1)
        assert cmd.std() / true.std() == pytest.approx(cmd.std() / _filtered(cmd, dt_s).std(), rel=0.03), name
