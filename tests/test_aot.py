"""The serial frame drivers compiled ahead of time (issue 6, item 7): one numba source, two
compilation routes that agree bit for bit; the JIT takes over when the compiled module is
missing or stale; a one-configuration replay then loads neither numba nor scipy."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cueing
import cueing.aot as aot
from cueing import batch
from cueing.aot_build import MODULE, build, digest_int
from cueing.layout import N_METRICS, N_OUTPUTS
from cueing.params import compile_params
from cueing.plant import N_OUT, build_plant
from cueing.plant.layout import BLOCK_LEN
from cueing.presets import load_config
from flightsim.replay import replay
from maneuvers import histories
from maneuvers.frames import FrameTable

FRAMES = 900  # 15 s of fc1: the start-up bias window, the schedule and the loop all act


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"cueing.{MODULE}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def compiled_path(tmp_path_factory) -> Path:
    """The compiled drivers of these sources: the installed module, or (a source edited since
    the install) a fresh build of it."""
    if aot.status() == "compiled":
        return Path(aot.compiled().__file__)
    return build(tmp_path_factory.mktemp("aot"))


@pytest.fixture
def compiled(compiled_path, monkeypatch):
    mod = _load(compiled_path)
    assert mod.source_digest() == digest_int(cueing.source_digest())
    monkeypatch.setattr(aot, "_compiled", mod)
    return mod


def _fc1(n: int) -> FrameTable:
    h = histories.load("fc1")
    return FrameTable({k: h[k][:n] for k in h.names}, h.metadata)


def _rows(names, dt):
    cfgs = [load_config(n) for n in names]
    plants = [build_plant(c.plant, dt) for c in cfgs]
    return np.stack([compile_params(c, dt) for c in cfgs]), np.stack([p.params for p in plants]), plants[0].initial_state()


def test_compiled_and_jit_drivers_agree_bit_for_bit(compiled):
    h = _fc1(FRAMES)
    dt = float(h["t_s"][1] - h["t_s"][0])
    P, PP, PS0 = _rows(["final", "fc1/af2-2", "fc2/cw-4"], dt)
    n, t = P.shape[0], h.n_frames
    u = np.column_stack([h[c] for c in ("ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")])
    runs = []
    # one route on a fresh workspace, the other on one left dirty (as a reused one is): same bits
    for (closed, opened), w in (((compiled.closed_loop, compiled.open_loop), np.zeros(BLOCK_LEN)),
                                ((batch._closed_loop_ser, batch._open_loop_ser), np.full(BLOCK_LEN, 1e300))):
        S, PS, Y = batch.closed_loop_state(n, PS0)
        out, fb, m = np.zeros((n, t, N_OUTPUTS)), np.zeros((n, t, N_OUT)), np.zeros((n, N_METRICS))
        half = t // 2  # two chunks: the state carried across a call boundary too
        closed(P, PP, S, PS, Y, np.ascontiguousarray(u[:half]), out[:, :half].copy(), fb[:, :half].copy(), m, 0, w)
        o2, f2 = np.zeros((n, t - half, N_OUTPUTS)), np.zeros((n, t - half, N_OUT))
        closed(P, PP, S, PS, Y, np.ascontiguousarray(u[half:]), o2, f2, m, half, w)
        # open loop on the closed loop's own feedback, as a logged run would be replayed
        u9 = np.column_stack([u[half:], f2[0, :, :4]])
        S9, o9 = np.zeros((n, S.shape[1])), np.zeros((n, t - half, N_OUTPUTS))
        opened(P, S9, u9, o9, 0, w)
        runs.append((S, PS, Y, o2, f2, m, S9, o9))
    for a, b in zip(*runs):
        assert a.tobytes() == b.tobytes()
    assert np.abs(runs[0][3][:, :, 0]).max() > 0.0  # the run did something


def test_replay_uses_the_compiled_route_and_gives_the_jits_results(compiled, monkeypatch):
    h = _fc1(FRAMES)
    calls = []
    monkeypatch.setattr(aot, "_compiled", type("Spy", (), {
        "closed_loop": staticmethod(lambda *a: (calls.append("closed"), compiled.closed_loop(*a))[1]),
        "open_loop": staticmethod(lambda *a: (calls.append("open"), compiled.open_loop(*a))[1])})())
    (fast,), _ = replay(h, [load_config("final")], chunk_frames=400)
    assert calls == ["closed"] * 3
    monkeypatch.setenv("FLIGHTSIM_JIT", "1")
    monkeypatch.setattr(aot, "_compiled", aot._UNSET)
    assert aot.status() == "disabled" and aot.compiled() is None
    (slow,), _ = replay(h, [load_config("final")], chunk_frames=400)
    assert fast.equals(slow)


@pytest.mark.parametrize("why", ["missing", "stale"])
def test_the_jit_takes_over_from_a_missing_or_stale_module(why, compiled, monkeypatch):
    h = _fc1(FRAMES)
    (reference,), _ = replay(h, [load_config("final")])
    if why == "missing":
        monkeypatch.setattr("cueing.aot_build.MODULE", "_no_such_module")
    else:  # the sources changed since the module was built
        monkeypatch.setattr(cueing, "source_digest", lambda: "f" * 64)
    monkeypatch.setattr(aot, "_compiled", aot._UNSET)
    assert aot.status() == why and aot.compiled() is None
    (table,), _ = replay(h, [load_config("final")])
    assert table.equals(reference)


CHILD = """
import sys, cueing.aot as aot, importlib.util
spec = importlib.util.spec_from_file_location("cueing._aot_drivers", sys.argv[1])
mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)
aot._compiled = mod
from flightsim.cli import main
code = main(["replay", "fc1", "--out", sys.argv[2], "--quiet"])
heavy = sorted({m.split(".")[0] for m in sys.modules} & {"numba", "llvmlite", "scipy", "matplotlib", "jsbsim"})
print(code, ",".join(heavy) or "-")
"""


def test_a_one_configuration_replay_loads_neither_numba_nor_scipy(compiled_path, tmp_path):
    out = tmp_path / "x.csv"
    runs = [subprocess.run([sys.executable, "-c", CHILD, str(compiled_path), str(out)], capture_output=True,
                           text=True, timeout=600, cwd=tmp_path) for _ in range(2)]  # the first may fill the expm cache
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    assert runs[1].stdout.split()[-2:] == ["0", "-"], runs[1].stdout
    assert out.is_file()
