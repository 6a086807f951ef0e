"""Long histories stream (issue 6, item 6): chunked reading, running, writing and plotting
give the whole run's results bit for bit; the reader's errors are the same in any chunk."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cueing.batch import N_METRICS, run_closed_loop
from cueing.core import compile_params
from cueing.layout import N_OUTPUTS, OUTPUT_NAMES
from cueing.plant import build_plant
from cueing.presets import load_config
from flightsim.cli.replay import run_replay
from flightsim.fidelity.plots import PlotTraces
from flightsim.replay import FEEDBACK_OUT, replay
from maneuvers.errors import HistoryError
from maneuvers.frames import FrameTable, level_flight
from maneuvers.io import FrameWriter, open_history, read_history, write_frames

G = 32.174


def _history(n: int, feedback: bool = False) -> FrameTable:
    t = np.arange(n) / 60.0
    cols = {"t_s": t, "ax_fps2": 1.5 * np.sin(0.4 * t), "ay_fps2": 0.7 * np.sin(1.1 * t),
            "az_fps2": -G + 4.0 * np.sin(0.9 * t) * (t > 1.0), "p_dps": 6.0 * np.sin(0.5 * t),
            "qbar_psf": 134.0 + 100.0 * (t > 5.0), "altitude_ft": 2000.0 + t}
    if feedback:
        cols.update({"theta_meas_deg": 0.4 * np.sin(t), "phi_meas_deg": 0.1 * t, "psi_meas_deg": 0 * t,
                     "accel_meas_v": 0.05 * np.cos(t)})
    return FrameTable(cols)


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
@pytest.mark.parametrize("plant", [None, "none"])
def test_streamed_replay_writes_the_whole_runs_files_bit_for_bit(tmp_path, suffix, plant):
    hist = tmp_path / "h.csv"
    write_frames(hist, _history(1000, feedback=plant == "none"))
    cfgs = ["final", "fc2/af2-1", "fc1/cw-3"]
    whole, chunked = tmp_path / "whole", tmp_path / "chunked"
    mangen = ["az_fps2+=doublet:amplitude=3:width_s=0.5:start_s=4"]
    fmt = suffix[1:]
    run_replay(str(hist), cfgs, plant, [], whole, fmt, None, 3, mangen)
    run_replay(str(hist), cfgs, plant, [], chunked, fmt, None, 3, mangen, chunk_frames=97)  # 11 chunks, a ragged last
    for name in ("final", "fc2_af2-1", "fc1_cw-3"):
        a, b = (d / f"{name}{suffix}" for d in (whole, chunked))
        if suffix == ".csv":
            assert a.read_bytes() == b.read_bytes(), name
        else:
            assert read_history(a).equals(read_history(b)), name
    assert read_history(whole / f"final{suffix}")["altitude_ft"].tobytes() == _history(1000)["altitude_ft"].tobytes()


def test_chunked_replay_equals_an_independent_whole_history_kernel_run():
    """The in-memory replay cut into 7 chunks against ``run_closed_loop`` over the whole history at once."""
    hist = _history(900)
    cfg = load_config("final")
    (table,), (summary,) = replay(hist, [cfg], chunk_frames=128)
    dt = hist.dt_s
    P = compile_params(cfg, dt)[None, :]
    plant = build_plant(cfg.plant, dt)
    u = np.column_stack([hist[c] for c in ("ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")])
    out = np.zeros((1, hist.n_frames, N_OUTPUTS))
    fb = np.zeros((1, hist.n_frames, len(FEEDBACK_OUT)))
    m = np.zeros((1, N_METRICS))
    run_closed_loop(P, plant.params[None, :], plant.initial_state(), u, out, fb, m)
    for c, name in enumerate(OUTPUT_NAMES):
        assert table[name].tobytes() == out[0, :, c].tobytes(), name
    for c, name in enumerate(FEEDBACK_OUT):
        assert table[name].tobytes() == fb[0, :, c].tobytes(), name
    assert summary.frames_held == int(out[0, :, OUTPUT_NAMES.index("input_held")].sum())
    assert summary.max_abs_theta_cmd_deg == m[0, 6]


def _csv_text(table: FrameTable, blank_every: int = 0, crlf: bool = False) -> str:
    lines = [",".join(table.names)]
    for k in range(table.n_frames):
        lines.append(",".join(repr(float(table[n][k])) for n in table.names))
        if blank_every and k % blank_every == 0:
            lines.append("")
    return ("\r\n" if crlf else "\n").join(lines) + "\n"


@pytest.mark.parametrize("blank_every, crlf", [(0, False), (37, True)])
def test_chunked_reading_gives_the_whole_table(tmp_path, blank_every, crlf):
    table = _history(500)
    path = tmp_path / "h.csv"
    path.write_bytes(_csv_text(table, blank_every, crlf).encode())
    whole = read_history(path)
    assert whole.equals(table)
    with open_history(path, chunk_frames=64) as stream:
        assert stream.n_frames == 500 and stream.dt_s == table.dt_s and stream.names == table.names
        parts = list(stream.chunks())
        assert len(parts) > 7
        again = list(stream.chunks())  # iterable more than once
    for name in table.names:
        joined = np.concatenate([p[name] for p in parts])
        assert joined.tobytes() == whole[name].tobytes() == np.concatenate([p[name] for p in again]).tobytes()


def _err(path, **kw) -> HistoryError:
    with pytest.raises(HistoryError) as info:
        with open_history(path, **kw) as stream:
            for _ in stream.chunks():
                pass
    return info.value


@pytest.mark.parametrize("defect", ["not a number", "non-finite", "ragged", "t_s goes back", "uneven"])
def test_an_error_in_a_late_chunk_names_the_same_row_as_a_whole_read(tmp_path, defect):
    table = _history(600)
    lines = _csv_text(table).splitlines()
    k = 457  # data row k is line k + 2
    cells = lines[k + 1].split(",")
    if defect == "not a number":
        cells[3] = "x1"
    elif defect == "non-finite":
        cells[3] = "inf"
    elif defect == "ragged":
        cells = cells[:-1]
    elif defect == "t_s goes back":
        cells[0] = repr(float(table["t_s"][k - 2]))
    else:
        cells[0] = repr(float(table["t_s"][k]) + 0.004)
    lines[k + 1] = ",".join(cells)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    whole = _err(path)
    chunked = _err(path, chunk_frames=50)
    assert str(chunked) == str(whole)
    assert chunked.row == k + 2


def test_chunked_writing_equals_whole_writing(tmp_path):
    table = _history(700).with_columns({"theta_cmd_deg": np.geomspace(1e-300, 1e300, 700)})
    for suffix in (".csv", ".mcap"):
        whole, chunked = tmp_path / f"w{suffix}", tmp_path / f"c{suffix}"
        write_frames(whole, table)
        with FrameWriter(chunked, table.names, table.metadata) as w:
            for k0 in range(0, 700, 123):
                w.write({n: a[k0:k0 + 123] for n, a in table.items()})
        if suffix == ".csv":
            assert whole.read_bytes() == chunked.read_bytes()
        assert read_history(chunked).equals(table)


def test_plot_traces_keep_every_frame_of_a_short_run_and_every_peak_of_a_long_one(monkeypatch):
    rng = np.random.default_rng(3)
    n = 50_000
    t = np.arange(n) / 60.0
    y = rng.normal(size=n)
    y[12_345] = 40.0
    y[33_333] = -35.0

    def feed(traces, step):
        for k0 in range(0, n, step):
            sl = slice(k0, k0 + step)
            traces.add([{"t_s": t[sl], "az_fps2": y[sl] - G, "accel_filt_g": y[sl], "azhf_fps2": -y[sl]}])
        return traces

    full = feed(PlotTraces(n, 1), 4096)
    assert np.array_equal(full.sensed[0].series()[1], y)
    monkeypatch.setattr("flightsim.fidelity.plots.PLOT_FULL_FRAMES", 1000)
    monkeypatch.setattr("flightsim.fidelity.plots.PLOT_BUCKETS", 700)
    a, b = feed(PlotTraces(n, 1), 4096), feed(PlotTraces(n, 1), 999)
    ta, ya = a.sensed[0].series()
    tb, yb = b.sensed[0].series()
    assert np.array_equal(ta, tb) and np.array_equal(ya, yb)  # independent of the chunking
    assert len(ya) <= 2 * 700 + 2 and ya.max() == 40.0 and ya.min() == -35.0
    assert np.all(np.diff(ta) > 0)  # in time order
    assert set(ya) <= set(y) and np.all(np.isin(ta, t))  # points of the run, not interpolated


def _flightsim() -> list[str]:
    script = Path(sys.executable).with_name("flightsim")
    return [str(script)] if script.exists() else [sys.executable, "-m", "flightsim.cli"]


def _stderr_on_a_terminal(args: list[str]) -> tuple[int, bytes]:
    master, slave = pty.openpty()
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=slave, env={**os.environ, "COLUMNS": "100"})
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=300), b"".join(chunks)


def test_progress_bar_on_a_terminal_only_and_not_with_quiet(tmp_path):
    hist = tmp_path / "long.csv"
    write_frames(hist, level_flight(40_000 / 60.0))  # more than one 16,384-frame chunk
    base = [*_flightsim(), "replay", str(hist), "--out", str(tmp_path / "o.csv")]
    code, shown = _stderr_on_a_terminal(base)
    assert code == 0 and b"replay" in shown and b"%" in shown
    code, quiet = _stderr_on_a_terminal([*base, "--quiet"])
    assert code == 0 and quiet == b""
    piped = subprocess.run(base, capture_output=True, timeout=300)
    assert piped.returncode == 0 and piped.stderr == b""
