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


def _recording_args(n: int, t: int):
    """Arguments of the recording drivers for ``n`` rows (gains and plants differ) over ``t`` frames of fc1,
    with bounds on outputs not recorded."""
    import dataclasses

    dt = 1.0 / 60.0
    base = load_config("final")
    cfgs = [dataclasses.replace(base, heave=dataclasses.replace(base.heave, kp=float(k))) for k in
            np.linspace(0.2, 4.0, n)]
    plants = [build_plant(dataclasses.replace(base.plant, pitch_zeta=0.5 + 0.003 * i), dt) for i in range(n)]
    P, PP = np.stack([compile_params(c, dt) for c in cfgs]), np.stack([p.params for p in plants])
    h = histories.load("fc1")
    u = np.column_stack([h[c][:t] for c in ("ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")])
    out_at, fb_at = batch.record_offsets(("accel_filt_g", "theta_cmd_deg", "azhf_fps2"), (0, 1))
    lim_out_at, lim_fb_at = batch.record_offsets(("pitch_cmd_v",), (2,))
    lo = np.stack([np.linspace(-4.0, -0.5, n), np.linspace(-2.0, -0.1, n)])
    hi = np.stack([np.linspace(0.5, 4.0, n), np.linspace(0.1, 2.0, n)])

    def fresh():
        S, PS, Y = batch.closed_loop_state(n, plants[0].initial_state())
        return (P, PP, S, PS, Y, u, out_at, np.full((3, n, t), np.nan), fb_at, np.full((2, n, t), np.nan),
                lim_out_at, lim_fb_at, lo, hi, np.zeros(n))  # the drivers add to the counts

    return fresh


def test_the_compiled_recording_driver_gives_the_jits_bits(compiled):
    fresh = _recording_args(70, FRAMES)  # a full block of LANES rows and a partial one
    a, b = fresh(), fresh()
    compiled.closed_loop_record(*a)
    batch._closed_loop_record_ser(*b)
    for x, y in zip(a, b):
        assert x.tobytes() == y.tobytes()
    assert 0.0 < a[-1].max() < FRAMES  # some frames at a bound, not all
    assert not np.array_equal(a[7][0, 0], a[7][0, -1])  # the rows differ: equality is not trivial


def test_a_serial_sweep_block_runs_compiled_on_the_main_thread_only(compiled, monkeypatch):
    """The compiled export holds the GIL: a worker thread (a Dask worker's) keeps the JIT's driver."""
    import threading

    calls = []
    monkeypatch.setattr(aot, "_compiled", type("Spy", (), {"closed_loop_record": staticmethod(
        lambda *a: (calls.append(threading.current_thread().name), compiled.closed_loop_record(*a))[1])})())
    fresh = _recording_args(3, 120)
    runs = []

    def record():
        P, PP, S, PS, Y, u, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi, frames = fresh()
        batch.run_closed_loop_recording(P, PP, PS[0].copy(), u, out_at, out, fb_at, fb, parallel=False,
                                        bounds=(lim_out_at, lim_fb_at, lo, hi, frames))
        runs.append((out, fb, frames))

    record()
    worker = threading.Thread(target=record, name="worker")
    worker.start()
    worker.join()
    assert calls == [threading.main_thread().name]
    for x, y in zip(*runs):
        assert x.tobytes() == y.tobytes()


FIRST_RUNS = """
import sys, importlib.util, numpy as np, cueing.aot as aot
spec = importlib.util.spec_from_file_location("cueing._aot_drivers", sys.argv[1])
mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)
aot._compiled = mod
from numba.core import event
compiled = []
class Spy(event.Listener):
    def on_start(self, e): compiled.append(e.data["dispatcher"].py_func.__module__)
    def on_end(self, e): pass
event.register("numba:compile", Spy())
sys.path.insert(0, sys.argv[2])
from test_aot import _recording_args
from cueing import batch
P, PP, S, PS, Y, u, out_at, out, fb_at, fb, lim_out_at, lim_fb_at, lo, hi, frames = _recording_args(2, 60)()
batch.run_closed_loop_recording(P, PP, PS[0].copy(), u, out_at, out, fb_at, fb, parallel=False,
                                bounds=(lim_out_at, lim_fb_at, lo, hi, frames))
from cueing.layout import N_METRICS, N_OUTPUTS
from cueing.plant import N_OUT
from flightsim.fly.loop import run_closed_loop_chunk
n = P.shape[0]
run_closed_loop_chunk(P, PP, S, PS, Y, u, np.zeros((n, 0, N_OUTPUTS)), np.zeros((n, 0, N_OUT)),
                      np.zeros((n, N_METRICS)), 0)
print(sorted({m for m in compiled if m.startswith("cueing")}) or "-")
"""


def test_a_first_sweep_block_and_flight_step_compile_no_cueing_kernel(compiled_path, tmp_path):
    """From an empty numba cache, a sweep's serial block and the flight's core step (``flightsim.fly.loop``)
    run on the drivers compiled at install: numba compiles no kernel of ``cueing``."""
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-c", FIRST_RUNS, str(compiled_path), str(Path(__file__).parent)], env=env,
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[-1] == "-", r.stdout


KERNELS = """
import cueing.jit  # the notice's listener, as every cueing module that imports numba
import numba as nb

@nb.njit(cache=True)
def twice(x):
    return 2.0 * x

@nb.njit(cache=True)
def thrice(x):
    return 3.0 * twice(x) / 2.0
"""
NOTICE = "flightsim: compiling numba kernels"


def test_a_compile_is_announced_once_on_stderr_and_a_warm_run_says_nothing(tmp_path):
    (tmp_path / "kernels.py").write_text(KERNELS)
    cache = tmp_path / "cache"
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(cache), "FLIGHTSIM_COMPILE_NOTICE": "1"}
    child = "import sys; sys.path.insert(0, sys.argv[1]); import kernels; print(kernels.twice(1.0) + kernels.thrice(1.0))"
    runs = [subprocess.run([sys.executable, "-c", child, str(tmp_path)], env=env, capture_output=True, text=True,
                           timeout=300) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
        assert r.stdout.split() == ["5.0"]  # stdout stays the command's own
    cold = [line for line in runs[0].stderr.splitlines() if line.startswith(NOTICE)]
    # a NUMBA_CACHE_DIR of the user's holds one folder per cueing source version (cueing/__init__.py)
    from cueing import USER_CACHE_PREFIX, source_digest
    keyed = cache / f"{USER_CACHE_PREFIX}{source_digest()[:16]}"
    assert len(cold) == 1 and cold[0].endswith(f"cache: {keyed}"), runs[0].stderr
    assert NOTICE not in runs[1].stderr  # loaded from the cache: nothing compiled, nothing said


SETUP = """
import json, runpy, sys, setuptools
if sys.argv[1] == "without-pycc":
    sys.modules["numba.pycc"] = None  # as a numba release without it: the import fails
got = {}
setuptools.setup = lambda **kw: got.update(kw)
runpy.run_path("setup.py", run_name="__main__")
print(json.dumps(sorted(e.name for e in got.get("ext_modules", []))))
"""


@pytest.mark.parametrize("numba_has", ["pycc", "without-pycc"])
def test_setup_builds_the_drivers_with_pycc_and_installs_on_the_jit_without(numba_has):
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-c", SETUP, numba_has], cwd=root, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    said = [line for line in r.stderr.splitlines() if line.startswith("flightsim: the frame drivers are not compiled")]
    if numba_has == "pycc":
        assert r.stdout.split()[-1] == '["cueing._aot_drivers"]' and not said
    else:
        assert r.stdout.split()[-1] == "[]" and len(said) == 1 and "JIT" in said[0], r.stderr
