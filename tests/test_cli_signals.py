"""The installed command under SIGINT, SIGTERM and SIGKILL: one line, 128 + N, no litter.

Each run is a real subprocess of the ``flightsim`` script replaying a history
long enough (432,000 frames, many chunks) that every moment below falls
inside it: just after ``main`` has installed its handlers (the heavy imports
follow), a little later, and while the outputs are being written (their
temporary exists). A SIGKILLed run leaves its temporary; the next run to the
same output removes it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from maneuvers.atomic import TMP_MARK
from maneuvers.frames import FrameTable
from maneuvers.io import FrameWriter, read_history

N_FRAMES = 432_000  # 2 h: the compiled drivers replay 72,000 frames within 0.3 s of start-up


def _flightsim() -> list[str]:
    script = Path(sys.executable).with_name("flightsim")
    return [str(script)] if script.exists() else [sys.executable, "-m", "flightsim.cli"]


@pytest.fixture(scope="module")
def long_history(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("hist") / "long.csv"
    t = np.arange(N_FRAMES) / 60.0
    with FrameWriter(path, ("t_s", "ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")) as w:
        w.write(FrameTable({"t_s": t, "ax_fps2": np.zeros(N_FRAMES), "ay_fps2": np.zeros(N_FRAMES),
                            "az_fps2": -32.174 + 3.0 * np.sin(0.7 * t), "p_dps": 5.0 * np.sin(0.3 * t),
                            "qbar_psf": np.full(N_FRAMES, 134.0)}))
    return path


def _handlers_installed(pid: int) -> bool:
    """True once SIGTERM is caught: Python does not catch it by default, ``flightsim.cli.main`` does."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), 16)
    return bool(caught & (1 << (signal.SIGTERM - 1)))


def _wait_for(predicate, proc, timeout_s=120.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.005)
    return False


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if TMP_MARK in p.name)


def _written_temporaries(folder: Path) -> list[str]:
    out = []
    for name in _temporaries(folder):
        try:
            if (folder / name).stat().st_size > 0:
                out.append(name)
        except FileNotFoundError:  # the probe, gone between the listing and the look
            pass
    return out


def _start(history: Path, out: Path, plot: Path | None = None) -> subprocess.Popen:
    args = [*_flightsim(), "replay", str(history), "--out", str(out), "--quiet"]
    if plot is not None:
        args += ["--plot", str(plot)]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "COLUMNS": "100"})


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("moment", ["at start-up", "0.3 s later", "while writing"])
def test_signal_is_one_line_exit_128_plus_n_and_leaves_nothing(tmp_path, long_history, signum, moment):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out, plot = out_dir / "run.csv", out_dir / "run.png"
    proc = _start(long_history, out, plot)
    assert _wait_for(lambda: _handlers_installed(proc.pid), proc), "flightsim never started"
    if moment == "0.3 s later":
        time.sleep(0.3)
    elif moment == "while writing":
        assert _wait_for(lambda: _written_temporaries(out_dir), proc), "no temporary appeared"
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, (proc.returncode, stderr)
    assert "Traceback" not in stdout + stderr
    word = "interrupted" if signum == signal.SIGINT else "terminated"
    assert stderr.splitlines() == [f"flightsim: {word}"]
    assert list(out_dir.iterdir()) == [], "an interrupted run left a file"


def test_after_sigkill_the_next_run_removes_the_stale_temporary(tmp_path, long_history):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "run.csv"
    proc = _start(long_history, out)
    # the writer's temporary, once it holds data (the output check's probe of the same name is empty)
    assert _wait_for(lambda: _written_temporaries(out_dir), proc), "no temporary appeared"
    proc.kill()
    proc.communicate(timeout=60)
    stale = _temporaries(out_dir)
    assert stale == [f".run.csv{TMP_MARK}{proc.pid}"]  # named after the target and the dead process

    short = tmp_path / "short.csv"
    t = np.arange(120) / 60.0
    with FrameWriter(short, ("t_s", "ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")) as w:
        w.write(FrameTable({"t_s": t, "ax_fps2": 0 * t, "ay_fps2": 0 * t, "az_fps2": -32.174 + 0 * t,
                            "p_dps": 0 * t, "qbar_psf": 134.0 + 0 * t}))
    done = subprocess.run([*_flightsim(), "replay", str(short), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert _temporaries(out_dir) == []
    assert read_history(out).n_frames == 120


def test_a_temporary_of_a_running_process_is_left_alone(tmp_path):
    from maneuvers.atomic import AtomicFile, temp_path

    target = tmp_path / "x.csv"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = temp_path(target, sleeper.pid)
        live.write_bytes(b"being written")
        dead = subprocess.Popen([sys.executable, "-c", "pass"])
        dead.wait()
        gone = temp_path(target, dead.pid)
        gone.write_bytes(b"left by a killed run")
        other = temp_path(tmp_path / "y.csv", dead.pid)
        other.write_bytes(b"another target's")
        with AtomicFile(target) as f:
            f.write(b"new")
        assert target.read_bytes() == b"new"
        assert live.exists() and other.exists() and not gone.exists()
    finally:
        sleeper.kill()
        sleeper.wait()


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_a_signal_between_a_temporary_and_its_writer_leaves_nothing(tmp_path, long_history, monkeypatch, suffix):
    """The signal's exception raised just after a temporary is created, before the writer that owns
    it has entered its try (a window no subprocess timing hits reliably): the run still ends with
    nothing written."""
    import maneuvers.io.files as io_mod
    from flightsim.cli import main
    from flightsim.interrupts import Stopped
    from maneuvers.atomic import AtomicFile

    class SignalledAfterCreating(AtomicFile):
        def __init__(self, path):
            super().__init__(path)
            assert self.tmp.exists()
            raise Stopped(signal.SIGINT)

    monkeypatch.setattr(io_mod, "AtomicFile", SignalledAfterCreating)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    assert main(["replay", str(long_history), "--out", str(out_dir / f"run{suffix}")]) == 128 + signal.SIGINT
    assert list(out_dir.iterdir()) == []


_INSTANT = """
import os, signal, sys
from flightsim import cli, interrupts
install = signal.signal
def install_then_interrupt(sig, handler):
    old = install(sig, handler)
    if sig == interrupts.INTERRUPTS[-1] and handler is interrupts._on_signal:
        os.kill(os.getpid(), signal.SIGINT)
    return old
signal.signal = install_then_interrupt
code = cli.main(["presets"])
signal.signal = install
print(code, signal.getsignal(signal.SIGINT) is signal.default_int_handler, signal.getsignal(signal.SIGTERM))
"""

_LOST = """
import gc, os, signal, sys, weakref
from flightsim import cli
from flightsim.cli import app
def run(argv):
    class Thing: pass
    thing = Thing()
    ref = weakref.ref(thing, lambda r: (os.kill(os.getpid(), signal.SIGINT), None))  # the handler runs in the callback
    del thing
    gc.collect()
    print("the run went on", ref() is None)
    return 0
app._run = run
print(cli.main(["presets"]), sys.unraisablehook is sys.__unraisablehook__)
"""


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})


def test_a_signal_the_instant_the_handlers_are_in_place_is_one_line_and_130():
    """The signal of the first test at its earliest, made certain: it lands on the bytecode right after
    the last handler is installed (under load the process can be descheduled there), before any
    command. A process of its own: the caller's handlers are Python's defaults, put back after."""
    r = _python(_INSTANT)
    assert r.stdout.split() == [str(128 + signal.SIGINT), "True", str(signal.Handlers.SIG_DFL)], r.stderr
    assert r.stderr.splitlines() == ["flightsim: interrupted"]


def test_an_interrupt_python_dropped_still_stops_the_run():
    """A handler's Stopped raised inside a weakref callback, which Python reports as "Exception ignored"
    and drops: the run is still interrupted (130, one line, no "Exception ignored" text), and the
    unraisable hook is Python's again after it."""
    r = _python(_LOST)
    assert r.stdout.splitlines() == ["the run went on True", f"{128 + signal.SIGINT} True"], r.stderr
    assert r.stderr.splitlines() == ["flightsim: interrupted"]
