"""A bad UDP link on loopback, for tests and benches: client <-> proxy port <-> server.

Each direction drops a seeded fraction of datagrams (``loss_up`` client to
server, ``loss_down`` back), each from its own ``random.Random`` stream so
that one direction's traffic does not move the other's draws. Optionally it
delays with jitter (independent per datagram: jitter above the frame time
reorders them), duplicates, drops one MAVLink message id toward the client,
cuts the link (``cut = True``), and copies every datagram it forwards to the
server to ``mirror`` (an eavesdropper's address: what an attacker on the path
would capture). It runs on a thread; :meth:`close` stops it.
"""

from __future__ import annotations

import heapq
import random
import select
import socket
import threading
import time

MAVLINK2_MAGIC = 0xFD
MSGID_BYTE = 7               # MAVLink 2: the message id's low byte


class LossyProxy:
    """Forwards between the first client that sends to :attr:`port` and ``server_port`` on 127.0.0.1."""

    def __init__(self, server_port: int, seed: int = 0, loss_up: float = 0.0, loss_down: float = 0.0,
                 dup: float = 0.0, delay_s: float = 0.0, jitter_s: float = 0.0, drop_msgid: int | None = None,
                 mirror: tuple[str, int] | None = None, host: str = "127.0.0.1"):
        self.rng_up, self.rng_down = random.Random(2 * seed), random.Random(2 * seed + 1)
        self.rng_delay = random.Random(-1 - seed)
        self.loss = {True: loss_up, False: loss_down}
        self.dup, self.delay_s, self.jitter_s, self.drop_msgid = dup, delay_s, jitter_s, drop_msgid
        self.mirror = mirror
        self.cut = False
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind((host, 0))
        self.port = self.front.getsockname()[1]
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.connect((host, server_port))
        self.client = None
        self.counts = {"up": 0, "down": 0, "dropped_up": 0, "dropped_down": 0}
        self._queue: list = []
        self._n = 0
        self._done = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _schedule(self, data: bytes, to_server: bool) -> None:
        way = "up" if to_server else "down"
        self.counts[way] += 1
        rng = self.rng_up if to_server else self.rng_down
        lost = rng.random() < self.loss[to_server]      # drawn for every datagram: a fixed stream per seed
        if (self.cut or lost or (self.drop_msgid is not None and not to_server and data[0] == MAVLINK2_MAGIC
                                 and data[MSGID_BYTE] == self.drop_msgid)):
            self.counts["dropped_" + way] += 1
            return
        if to_server and self.mirror is not None:
            try:
                self.front.sendto(data, self.mirror)
            except OSError:
                pass
        copies = 2 if self.dup and self.rng_delay.random() < self.dup else 1
        for _ in range(copies):
            due = time.monotonic() + self.delay_s + (self.rng_delay.random() * self.jitter_s if self.jitter_s else 0.0)
            self._n += 1
            heapq.heappush(self._queue, (due, self._n, data, to_server))

    def _run(self) -> None:
        q = self._queue
        while not self._done:
            wait = 0.005 if not q else max(0.0, min(0.005, q[0][0] - time.monotonic()))
            ready, _, _ = select.select([self.front, self.back], [], [], wait)
            for s in ready:
                try:
                    data, addr = s.recvfrom(65536)
                except OSError:
                    continue
                if s is self.front:
                    if self.client is None:
                        self.client = addr
                    elif addr != self.client:
                        continue                # one client: no one else rides this proxy
                self._schedule(data, s is self.front)
            now = time.monotonic()
            while q and q[0][0] <= now:
                _, _, data, to_server = heapq.heappop(q)
                try:
                    if to_server:
                        self.back.send(data)
                    elif self.client is not None:
                        self.front.sendto(data, self.client)
                except OSError:
                    pass

    def close(self) -> None:
        self._done = True
        self._thread.join(5)
        self.front.close()
        self.back.close()
