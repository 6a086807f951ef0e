"""The frame's row table (``flightsim.fly.rows``): the generated slots are the table's, and on a
recorded flight each field the kernel writes by slot is the recording's field of that name,
checked against an independent computation of a few fields from others."""

from __future__ import annotations

import inspect
import json
import re

import numpy as np
import pytest
from mcap.reader import make_reader

import flightsim.fly._rows as slots
from cueing.presets import load_config
from flightsim.fly.frame import frame_step
from flightsim.fly.loop import Flight
from flightsim.fly.record import EXTRA_TOPICS, fly_recorded
from flightsim.fly.rows import ROW_SLICES, ROW_TOPICS, TOPIC_DOCS, TOPIC_FIELDS, render, slot_name
from flightsim.fly.scenario import load_scenario


def test_the_generated_slots_are_the_tables():
    with open(slots.__file__) as f:
        assert f.read() == render(), "flightsim/fly/_rows.py is stale: run python -m flightsim.fly.rows"
    # a second construction: every field's column, counted along the declared topics
    col = 0
    for t in ROW_TOPICS:
        for i, (name, _, _) in enumerate(t.fields):
            assert getattr(slots, slot_name(t, name)) == col == ROW_SLICES[t.name].start + i
            assert TOPIC_FIELDS[t.name][i] == name and TOPIC_DOCS[t.name][1][name].startswith("unit: ")
            col += 1
    assert slots.N_ROW == col
    assert EXTRA_TOPICS == tuple(t.name for t in ROW_TOPICS)


def test_the_kernel_writes_every_slot_once_and_nothing_else():
    # a slot left out would record the block buffer's stale value under its field's name
    written = re.findall(r"rows\[j, (\w+)\]", inspect.getsource(frame_step.py_func))
    want = [slot_name(t, f) for t in ROW_TOPICS for f, _, _ in t.fields]
    assert sorted(written) == sorted(want)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    sc = load_scenario("fc1", {"duration_s": 4.0})
    flight = Flight(sc, [load_config(sc.cueing.config, sc.cueing.set)])
    rec, (path,) = fly_recorded(flight, [tmp_path_factory.mktemp("rows") / "f.mcap"])
    topics: dict[str, dict[str, list[float]]] = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            cols = topics.setdefault(channel.topic, {})
            for k, v in json.loads(message.data).items():
                cols.setdefault(k, []).append(v)
    return sc, rec, {t: {k: np.array(v) for k, v in c.items()} for t, c in topics.items()}


def test_each_recorded_field_is_the_kernels_slot_of_that_name(recorded):
    sc, rec, mcap = recorded
    n = rec.n
    assert n == round(4.0 * sc.rates.cueing_hz)
    ac, fe, pc = mcap["/aircraft/state"], mcap["/formation/error"], mcap["/pilot/controls"]
    # t_s: frame k at k dt
    assert np.array_equal(ac["t_s"], np.arange(n) * (1.0 / sc.rates.cueing_hz))
    # every per-frame field as recorded is what the kernel left in its slot
    for t in ROW_TOPICS:
        for name, _, _ in t.fields:
            if t.name != "/tanker/state":
                assert np.array_equal(mcap[t.name][name], rec.topic(t.name)[name]), (t.name, name)
    # vz: the tanker's climb rate minus the receiver's (the frame's tanker state, held at its own rate)
    tk_hdot = rec.topic("/tanker/state")["hdot_fps"]
    assert set(np.unique(tk_hdot)) <= set(mcap["/tanker/state"]["hdot_fps"])
    assert np.array_equal(fe["vz_fps"], tk_hdot - ac["hdot_fps"])
    # dz: the tanker's altitude less the receiver's and the formation's depth, but for the tanker's
    # climb over the time it is carried forward (under a tanker step)
    tk_alt = rec.topic("/tanker/state")["alt_ft"]
    lag_s = 1.0 / sc.rates.tanker_hz
    np.testing.assert_array_less(np.abs(fe["dz_ft"] - (tk_alt - ac["alt_ft"] - sc.formation.below_ft)),
                                 np.abs(tk_hdot) * lag_s + 1e-6)
    # in formation: every error within capture_ft
    err = np.maximum(np.abs(fe["dx_ft"]), np.maximum(np.abs(fe["dy_ft"]), np.abs(fe["dz_ft"])))
    assert np.array_equal(fe["in_formation"], (err <= sc.formation.capture_ft).astype(float))
    # the pilot holds trim while the motion system settles: the stick centred
    settle = round(sc.settle_s * sc.rates.cueing_hz)
    assert settle > 0 and not pc["pitch_stick"][:settle].any() and not pc["roll_stick"][:settle].any()
    assert pc["pitch_stick"][settle:].any()
