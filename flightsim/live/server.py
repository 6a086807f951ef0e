"""The live view: a Foxglove WebSocket server fed block by block from the fly loop.

``LiveView(flight, start_ns, host, port)`` starts the server (``foxglove.start_server``, its own
context) and advertises one channel per topic of the recording, each with the recording's JSON
Schema (``flightsim.fly.record.recording_channels``), messages JSON with the recording's
``log_time`` (start + t_s) and its bytes (orjson's shortest round-trip numbers, the recorder's too),
and ``/scene`` (``flightsim.live.scene``, every ``SCENE_EVERY``-th frame). It shows the first
configuration of the flight (the summary's).

As an observer (``flight.run(observers=[view])``) it copies the block's arrays and queues them; a
thread of its own encodes and publishes them, handing the GIL back every ``YIELD_EVERY`` messages,
so the frame loop neither formats a message nor waits on a client. A channel without a subscriber
costs nothing (``has_sinks``). Should the queue hold ``MAX_QUEUED`` blocks (the thread behind, as
when a flight runs far faster than real time) a further block is dropped and counted (``dropped``).
A block is the loop's unit (2 s at 60 Hz), so the view runs up to one block behind the flight.
"""

from __future__ import annotations

import queue
import threading
import time

import numpy as np
import orjson

from flightsim.errors import FlightsimError

SCENE_TOPIC = "/scene"
SCENE_EVERY = 2
"""Frames per scene update (30 Hz at 60 Hz frames)."""
YIELD_EVERY = 8
"""Messages the thread publishes between hand-overs of the GIL (``time.sleep(0)``): a frame due while it
encodes waits for at most that many, not for Python's switch interval (5 ms)."""
MAX_QUEUED = 64
"""Blocks the publishing thread may fall behind before it drops them."""
DEFAULT_PORT = 8765   # Foxglove's own default


class LiveView:
    """A block observer serving the flight to Foxglove; :meth:`close` stops the thread and the server."""

    def __init__(self, flight, start_ns: int, host: str = "127.0.0.1", port: int = DEFAULT_PORT) -> None:
        import foxglove
        from foxglove.channels import SceneUpdateChannel

        from flightsim.fidelity.metrics import LimitCounter, Limits
        from flightsim.fly.loop import OUTPUT_NAMES, PLANT_FEEDBACK, PLANT_TRUTH
        from flightsim.fly.record import recording_channels
        from flightsim.fly.rows import OWN_RATE_TOPICS
        from maneuvers.io.mcap import schema_name

        self.start_ns = start_ns
        self.dropped = 0
        self.published = 0              # blocks published
        rates = flight.sc.rates
        self._tanker = (flight.n_sub, flight.tk_every, rates.tanker_hz)
        self.radii_ft = (flight.frame.r_m_ft, flight.frame.r_n_cos_ft)
        self._own_rate = OWN_RATE_TOPICS
        self._limits = LimitCounter(Limits.from_configs(flight.configs[:1]), 1, OUTPUT_NAMES,
                                    PLANT_FEEDBACK + PLANT_TRUTH)
        self._ctx = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="flightsim", host=host, port=port, context=self._ctx)
        except Exception as exc:           # the port taken, the host not this machine's, ...
            raise FlightsimError(f"--live: cannot serve on {host}:{port} ({exc})") from None
        self.port = self.server.port
        self.channels = []
        for topic, fields, schema in recording_channels():
            ch = foxglove.Channel(topic, schema=foxglove.Schema(name=schema_name(topic), encoding="jsonschema",
                                                                 data=schema),
                                  message_encoding="json", context=self._ctx)
            self.channels.append((topic, fields, ch))
        self.scene = SceneUpdateChannel(SCENE_TOPIC, context=self._ctx)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="flightsim-live", daemon=True)
        self._thread.start()

    def __call__(self, block) -> None:
        """Queue a copy of the block (the flight reuses its arrays); drop it if the thread is far behind."""
        if self._queue.qsize() >= MAX_QUEUED:
            self.dropped += 1
            return
        self._queue.put((block.k0, block.t_s.copy(), block.station.copy(), block.rows.copy(), block.cueing[:1].copy(),
                         block.plant[:1].copy()))

    def _run(self) -> None:
        from flightsim.fly.loop import Block

        while (item := self._queue.get()) is not None:
            try:
                self._publish(Block(*item))
            except BaseException as exc:    # kept for close(); the flight flies on
                self._error = exc
                return
            self.published += 1

    def _publish(self, b) -> None:
        from foxglove.messages import Timestamp

        from flightsim.fly.record import tanker_samples

        log_ns = np.rint(b.t_s * 1e9).astype(np.int64) + self.start_ns
        for topic, fields, ch in self.channels:
            if not ch.has_sinks():
                continue
            cols = b.topic(topic)
            at = slice(None)
            times = log_ns
            if topic in self._own_rate:      # a message per tanker state, at its own time
                at, t_own = tanker_samples(b.k0, len(b.t_s), *self._tanker)
                cols = {**cols, "t_s": t_own}
                times = np.rint(t_own * 1e9).astype(np.int64) + self.start_ns
            values = np.column_stack([cols[f][at] if f != "t_s" else cols["t_s"] for f in fields]).tolist()
            log = ch.log
            for j, (row, ns) in enumerate(zip(values, times.tolist()), start=1):
                log(orjson.dumps(dict(zip(fields, row))), log_time=ns)
                if j % YIELD_EVERY == 0:
                    time.sleep(0)
        if self.scene.has_sinks():
            from flightsim.live.scene import scene

            ac, tk = b.topic("/aircraft/state"), b.topic("/tanker/state")
            pose = ("lat_deg", "lon_deg", "alt_ft", "phi_deg", "theta_deg", "psi_deg")
            rx = np.column_stack([ac[f] for f in pose]).tolist()
            tx = np.column_stack([tk[f] for f in pose]).tolist()
            fb = b.topic("/plant/feedback")
            cab = np.column_stack([fb["theta_meas_deg"], fb["phi_meas_deg"]]).tolist()
            hit = self._limits.hits(b.cueing, b.plant)[0].tolist()
            for i in range(0, len(b.t_s), SCENE_EVERY):
                ns = int(log_ns[i])
                t = Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)
                self.scene.log(scene(t, rx[i], tx[i], tuple(cab[i]), hit[i], self.radii_ft), log_time=ns)
                time.sleep(0)

    def drain(self, timeout_s: float = 5.0) -> None:
        """Publish what is queued (waiting at most ``timeout_s``) and end the thread; the server stays up."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(timeout_s)

    def close(self, timeout_s: float = 5.0) -> None:
        """:meth:`drain`, then stop the server (a client may miss what it had not yet been sent)."""
        self.drain(timeout_s)
        self.server.stop()
        if self._error is not None:
            raise FlightsimError(f"--live: publishing failed ({self._error})")
