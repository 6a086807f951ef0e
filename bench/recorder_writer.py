"""The flight recorder's writer process with mcap's own ``mcap.writer.Writer`` against the bulk writer.

Issue 20: use mcap's writer unless it is measured to be the bottleneck of a
flight. The recorder writes in its own (forked) process while the flight flies
on, so the figure that decides is that process's CPU time for a whole flight
against the flight's own time: above 1, the flight waits for its recorder.

Both writers get the same message bytes (``maneuvers.io.mcap._Messages``
formats every message of a chunk in bulk); the bulk writer lays out the
records, indexes and chunks with numpy (``maneuvers.io.mcap._McapFile``), the
other hands each message to ``Writer.add_message``. Each round flies fc1
(120 s at 60 Hz, nine topics) three ways: without a recording, recorded with
each writer; the writer process's CPU time is measured inside it, and the
recorded flights' wall time beside it. Both
recordings are read back and checked to hold the same table (bits).
Best of --repeat rounds after an untimed one.

    python bench/recorder_writer.py [--repeat 3]

Last line: mcap_writer_cpu_over_flight=<ratio>
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import flightsim.fly.record as record
import maneuvers.io.mcap as mio_mcap
from cueing.presets import load_config
from flightsim.fly.loop import Flight
from flightsim.fly.scenario import load_scenario
from maneuvers.io import read_history


class WriterFile:
    """``_McapFile``'s interface on ``mcap.writer.Writer``: one ``add_message`` per message."""

    def __init__(self, stream, library: str):
        from mcap.writer import CompressionType, Writer

        self.w = Writer(stream, compression=CompressionType.ZSTD)
        self.w.start(profile=mio_mcap.PROFILE, library=library)

    def add_metadata(self, name, data):
        self.w.add_metadata(name, data)

    def register_schema(self, name, encoding, data):
        return self.w.register_schema(name, encoding, data)

    def register_channel(self, topic, message_encoding, schema_id):
        return self.w.register_channel(topic, message_encoding, schema_id)

    def add_chunk(self, groups):
        w = mio_mcap._MESSAGE_HEADER.itemsize
        add = self.w.add_message
        for log_ns, first_seq, values, messages in groups:
            n_f, n_c = len(log_ns), messages.n
            if n_f == 0:
                continue
            records, size = messages.records(log_ns, first_seq, values)
            ids = messages.ids.tolist()
            times = log_ns.tolist()
            at = 0
            for i in range(n_f):
                t = times[i]
                for j in range(n_c):
                    s = int(size[i * n_c + j])
                    add(ids[j], t, records[at + w:at + w + s], t, first_seq + i)
                    at += w + s

    def finish(self):
        self.w.finish()


def _timed_writer(out: Path):
    writer = record._writer

    def timed(*args, **kw):
        t0 = time.process_time()
        try:
            return writer(*args, **kw)
        finally:
            out.write_text(repr(time.process_time() - t0))   # before the process exits (joined)
    return timed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    sc = load_scenario("fc1")
    cfg = load_config(sc.cueing.config)
    bulk_file = mio_mcap._McapFile
    flight_s, cpu, wall = [], {"bulk": [], "mcap.writer": []}, {"bulk": [], "mcap.writer": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        original = record._writer
        record._writer = _timed_writer(tmp / "cpu")
        try:
            for i in range(a.repeat + 1):           # round 0 untimed
                flight = Flight(sc, [cfg])
                t0 = time.perf_counter()
                flight.run()
                flight_s.append(time.perf_counter() - t0)
                for name, cls in (("bulk", bulk_file), ("mcap.writer", WriterFile)):
                    mio_mcap._McapFile = cls
                    flight = Flight(sc, [cfg])
                    t0 = time.perf_counter()
                    try:
                        record.fly_recorded(flight, [tmp / f"{name}.mcap"])
                        wall[name].append(time.perf_counter() - t0)
                    finally:
                        mio_mcap._McapFile = bulk_file
                    for p in multiprocessing.active_children():   # the writer exits after its reply
                        p.join()
                    cpu[name].append(float((tmp / "cpu").read_text()))
                if i == 0:
                    flight_s, cpu, wall = [], {k: [] for k in cpu}, {k: [] for k in cpu}
        finally:
            record._writer = original
        a_tab, b_tab = read_history(tmp / "bulk.mcap"), read_history(tmp / "mcap.writer.mcap")
        same = a_tab.names == b_tab.names and all(np.array_equal(a_tab[n], b_tab[n]) for n in a_tab.names)
        sizes = {n: os.path.getsize(tmp / f"{n}.mcap") for n in cpu}
    fly = min(flight_s)
    best = {k: min(v) for k, v in cpu.items()}
    print(f"fc1 recorded: flight with the bulk writer {min(wall['bulk']) * 1e3:.0f} ms, "
          f"with mcap.writer {min(wall['mcap.writer']) * 1e3:.0f} ms")
    print(f"fc1 {sc.duration_s:g} s flown in {fly * 1e3:.0f} ms (no recording); writer process CPU: "
          f"bulk {best['bulk'] * 1e3:.0f} ms, mcap.writer {best['mcap.writer'] * 1e3:.0f} ms; "
          f"files {sizes['bulk'] / 1e6:.2f} / {sizes['mcap.writer'] / 1e6:.2f} MB; same table read back: {same}; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"bulk_writer_cpu_over_flight={best['bulk'] / fly:.2f}")
    print(f"mcap_writer_cpu_over_flight={best['mcap.writer'] / fly:.2f}")


if __name__ == "__main__":
    main()
