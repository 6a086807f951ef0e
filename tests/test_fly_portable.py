"""A flight where the system cannot fork (FLIGHTSIM_SINGLE_PROCESS=1 forces that path): the tanker
stepped inline and the recorder writing inline, in one process, give the same recording, byte for
byte, as the flight with its two helper processes."""

import multiprocessing

import pytest

from cueing.presets import load_config
from flightsim.fly import processes
from flightsim.fly.loop import Flight
from flightsim.fly.record import fly_recorded
from flightsim.fly.scenario import load_scenario
from flightsim.fly.tanker import TankerAhead, TankerInline
from maneuvers.io import read_history


def _fly(path):
    sc = load_scenario("fc1", {"duration_s": 12.0, "settle_s": 2.0})
    flight = Flight(sc, [load_config(sc.cueing.config)])
    rec, written = fly_recorded(flight, [path])
    return flight, rec, written


def test_one_process_flight_records_the_same_bytes(tmp_path, monkeypatch):
    monkeypatch.delenv(processes.SINGLE_PROCESS_ENV, raising=False)
    forked, rec_f, (path_f,) = _fly(tmp_path / "forked.mcap")
    assert isinstance(forked.tk_ahead, TankerAhead)

    monkeypatch.setenv(processes.SINGLE_PROCESS_ENV, "1")
    before = {p.pid for p in multiprocessing.active_children()}
    inline, rec_i, (path_i,) = _fly(tmp_path / "inline.mcap")
    assert isinstance(inline.tk_ahead, TankerInline) and inline.tk_ahead.pid is None
    assert {p.pid for p in multiprocessing.active_children()} <= before     # no writer process started

    assert rec_i.stopped == rec_f.stopped
    assert path_i.read_bytes() == path_f.read_bytes()
    t_s = read_history(path_i)["t_s"]
    assert t_s[-1] + (t_s[1] - t_s[0]) == pytest.approx(12.0)               # the whole flight is in it
