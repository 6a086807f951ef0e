"""Summaries that tell the truth (issue 18 item 5): what a figure is computed on, and under which name."""

from __future__ import annotations

import numpy as np
import pytest

from cueing.presets import MODIFIED_SUFFIX, load_config
from flightsim.cli import main
from flightsim.replay import replay
from maneuvers.frames import FrameTable
from maneuvers.io import write_frames

G = 32.174


def logged(n: int = 600, stop_frames: int = 0) -> FrameTable:
    """10 s of logged hardware data: inputs, feedback and the cab truth. The first ``stop_frames``
    frames have the cab resting on the plant's -10 deg pitch stop, read back as -9.9999997 deg."""
    t = np.arange(n) / 60.0
    theta = 0.5 * np.sin(t)
    theta[:stop_frames] = -9.9999997
    az_cab = -G + 0.3 * np.sin(3.0 * t)
    return FrameTable({"t_s": t, "ax_fps2": np.zeros(n), "ay_fps2": np.zeros(n),
                       "az_fps2": -G + 2.0 * np.sin(3.0 * t), "p_dps": np.zeros(n), "qbar_psf": np.full(n, 134.0),
                       "theta_meas_deg": theta, "phi_meas_deg": np.zeros(n), "psi_meas_deg": np.zeros(n),
                       "accel_meas_v": np.full(n, 0.1), "az_cab_fps2": az_cab})


def test_fly_refuses_a_setting_the_schedule_overwrites(capsys):
    assert main(["fly", "fc1", "--set", "heave.kp=3", "--duration", "20", "--no-plot", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "schedule.kp_lo" in err[0] and "heave.kp=3" in err[0]


def test_open_loop_replay_correlates_the_logged_cab_and_counts_its_stops(tmp_path):
    """--plant none on a log with the cab truth: the figures are the logged cab's, and a cab on its stop
    (read back a hair inside it) counts as at a limit."""
    table = logged(stop_frames=90)
    _, (s,) = replay(table, [load_config("final")], plant="none")
    x, y = table["az_fps2"] + G, table["az_cab_fps2"] + G
    assert s.corr_az == pytest.approx(np.corrcoef(x, y)[0, 1], abs=1e-9)
    assert s.frames_at_limit == 90


def test_open_loop_replay_says_what_it_correlates(tmp_path, capsys):
    path = tmp_path / "log.csv"
    table = logged()
    write_frames(path, FrameTable({k: table[k] for k in table.names if k != "az_cab_fps2"}))
    assert main(["replay", str(path), "--plant", "none", "-c", "final", "-q"]) == 0
    assert "commanded a_zHF (open loop: no cab)" in " ".join(capsys.readouterr().out.split())


def test_a_modified_configuration_is_labelled_as_such(tmp_path):
    assert load_config("final", ["heave.tau_il_s=0.5"]).name == "final" + MODIFIED_SUFFIX
    assert load_config("final", ["heave.tau_il_s=0.5", "name=mine"]).name == "mine"
    toml = tmp_path / "slower.toml"
    toml.write_text('base = "fc1/af1-1"\n[heave]\ntau_il_s = 0.5\n')
    assert load_config(str(toml)).name == "slower"
