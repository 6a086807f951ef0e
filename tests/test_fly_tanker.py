"""The tanker flown ahead in a process of its own: the rows it sends are those of the
tanker stepped in the flight's process (through a pipe smaller than a flight's rows),
its JSBSim stopping mid-chunk, and the process's life (ended, reaped, never started)."""

from __future__ import annotations

import gc
import os
import time

import pytest

from cueing.presets import load_config
from flightsim.errors import FlightsimError
from flightsim.fly.loop import Flight
from flightsim.fly.rows import TANKER_READS
from flightsim.fly.scenario import load_scenario
from flightsim.fly.tanker import TankerAhead


def _flight() -> Flight:
    sc = load_scenario("fc2", {"duration_s": 30.0})      # turbulence on: the rows depend on its random numbers
    return Flight(sc, [load_config("final")])


def _state(pid: int) -> str:
    """The process's state letter ("Z" once it has exited), "" once it is reaped."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[-1][0]
    except FileNotFoundError:
        return ""


def _wait_exited(pid: int) -> None:
    deadline = time.monotonic() + 10.0
    while _state(pid) not in ("Z", "") and time.monotonic() < deadline:
        time.sleep(0.01)
    assert _state(pid) in ("Z", "")


def test_rows_sent_through_a_small_pipe_are_the_tanker_stepped_here(monkeypatch):
    here = _flight().tk
    gets = [here.fdm.node(p).get_double_value for p in TANKER_READS]
    expect = []
    for _ in range(300):
        here.step()
        expect.append([get() for get in gets])
    # 5-row chunks through a one-page pipe: the tanker's process waits for the flight many times over
    monkeypatch.setattr(TankerAhead, "CHUNK", 5)
    monkeypatch.setattr(TankerAhead, "PIPE_BYTES", 4096)
    flight = _flight()
    rows = flight.tk_ahead.rows(300)
    time.sleep(0.2)                                         # the pipe fills
    got = [list(row) for row in rows]
    assert got == expect                                    # bit for bit, turbulence included
    assert expect[-1][TANKER_READS.index("simulation/sim-time-sec")] == pytest.approx(300 / 15.0)
    flight.tk_ahead.close()


def test_a_tanker_that_stops_mid_chunk_ends_its_rows_with_the_error():
    flight = _flight()
    step, calls = flight.tk.step, []

    def stops_at_the_70th():                               # the second chunk of 64
        calls.append(1)
        if len(calls) == 70:
            raise FlightsimError("tanker: JSBSim stopped at t=4.667 s" + " " * 9000)   # longer than a chunk
        step()

    flight.tk.step = stops_at_the_70th
    ahead = TankerAhead(flight.tk, TANKER_READS)
    rows = ahead.rows(1000)
    n = 0
    with pytest.raises(FlightsimError, match=r"^tanker: JSBSim stopped at t=4\.667 s {9000}$"):
        for _ in rows:
            n += 1
    assert n == 69 and calls == []                          # stepped in its own process, not in this one
    ahead.close()
    # in a flight: it stops there, keeping what it flew (the tanker steps at 15 Hz, the frames at 60)
    flight.tk_ahead.close()
    flight.tk_ahead = TankerAhead(flight.tk, TANKER_READS)
    rec = flight.run()
    assert rec.stopped.rstrip() == "tanker: JSBSim stopped at t=4.667 s"
    assert rec.n == 69 * 4 + 3 and rec.topic("/tanker/state")["t_s"][-1] == pytest.approx(rec.n / 60.0 - 1 / 60.0)


def test_the_process_is_ended_reaped_and_a_flight_flies_once():
    flight = _flight()
    pid = flight.tk_ahead.pid
    assert _state(pid) not in ("Z", "")                     # waiting for the flight's start
    rec = flight.run()
    assert rec.n == flight.n and not rec.stopped
    _wait_exited(pid)
    other = _flight()                                       # the next one reaps it
    assert _state(pid) == ""
    with pytest.raises(FlightsimError, match="has flown"):
        flight.run()
    # a flight built and never flown ends its tanker's process when it is collected
    pid = other.tk_ahead.pid
    del other
    gc.collect()
    _wait_exited(pid)


def test_the_tanker_process_ignores_what_a_terminal_sends_to_both():
    flight = _flight()
    pid = flight.tk_ahead.pid
    os.kill(pid, 2)                                         # SIGINT, as Ctrl-C sends to the process group
    os.kill(pid, 15)
    rec = flight.run()
    assert rec.n == flight.n and not rec.stopped


def test_no_process_to_be_had_is_one_line_and_leaves_no_file(monkeypatch):
    flight = _flight()
    before = sorted(os.listdir("/proc/self/fd"))

    def no_fork():
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(os, "fork", no_fork)
    with pytest.raises(FlightsimError, match=r"^tanker: cannot start its process \(Resource temporarily unavailable\)$"):
        TankerAhead(flight.tk, TANKER_READS)
    assert sorted(os.listdir("/proc/self/fd")) == before
    flight.tk_ahead.close()
