"""The README's main job: `flightsim fly fc1` on its defaults, in a fresh folder."""

from __future__ import annotations

import json

import numpy as np
from mcap.reader import make_reader

from flightsim.cli import main
from maneuvers.io import read_history


def test_fly_fc1_writes_the_recording_and_the_plots(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["fly", "fc1"]) == 0
    out = capsys.readouterr().out
    assert "formation error" in out and "cueing fidelity" in out and "final" in out
    hist = read_history(tmp_path / "fc1.mcap")
    assert hist.n_frames == 7200 and hist.dt_s == 1.0 / 60.0
    # the final configuration flew: KP from its schedule at about 134 psf (2.5 at 134 psf, 0.6 at 411)
    assert 2.3 < np.median(hist["kp"]) < 2.6
    # closed loop: the cab moved and stayed inside the physical travel, no fault
    assert 0.5 < np.abs(hist["theta_meas_deg"]).max() <= 20.0 and not hist["fault"].any()
    with open(tmp_path / "fc1.mcap", "rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    assert 'name = "fc1"' in meta["scenario"]["toml"]
    for png in ("az.png", "cueing.png", "formation.png", "cab.png"):
        assert (tmp_path / "fc1-plots" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fc1-plots", "fc1.mcap"]


def test_fly_json_summary_is_json(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["fly", "fc2", "--duration", "10", "--no-plot", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["frames"] == 600 and s["cueing"][0]["config"] == "final" and s["files"] == ["fc2.mcap"]


def test_fly_to_a_plot_folder_that_cannot_be_made_is_one_line_before_the_flight(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    # /proc takes no new folder: the check fails before anything flies or is written
    assert main(["fly", "fc1", "--duration", "5", "--plot", "/proc/flightsim-plots", "--out", "x.mcap"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["flightsim: error: --plot /proc/flightsim-plots: folder /proc is not writable "
                   "(No such file or directory)"]  # the message of every output (flightsim.cli.check_output)
    assert list(tmp_path.iterdir()) == []
