"""A small client of the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``), standard
library only: what the tests and ``bench/live_overruns.py`` use to watch a live flight as Foxglove
would (no ``websockets`` package in the environment; RFC 6455 framing in a few lines).

``client = WatchClient(port)``; ``client.advertised()`` waits for the channels (id: advertise entry);
``client.subscribe_all()``; ``client.messages`` fills with (topic, log_time_ns, payload bytes) as
``client.run()`` (or a thread of it) reads them, until the server closes.
``python -m flightsim.live.client PORT`` watches every channel of a server on this machine (a
process of its own, as Foxglove would be) and prints the messages it got per topic when it closes.
"""

from __future__ import annotations

import base64
import json
import os
import socket
import struct

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01          # server binary opcode: subscription id u32, log time u64, payload


class WatchClient:
    def __init__(self, port: int, host: str = "127.0.0.1", timeout_s: float = 10.0) -> None:
        self.sock = socket.create_connection((host, port), timeout=timeout_s)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                           f"Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            part = self.sock.recv(4096)
            if not part:
                raise ConnectionError("the server closed during the handshake")
            head += part
        head, self._buf = head.split(b"\r\n\r\n", 1)
        self._at = 0
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise ConnectionError(f"handshake refused: {head.splitlines()[0]!r}")
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}       # advertised, by channel id
        self.subscriptions: dict[int, int] = {}   # subscription id: channel id
        self.messages: list[tuple[str, int, bytes]] = []
        self.closed = False

    def _recv(self, n: int) -> bytes:
        while len(self._buf) - self._at < n:
            part = self.sock.recv(65536)
            if not part:
                raise ConnectionError("closed")
            self._buf = self._buf[self._at:] + part
            self._at = 0
        out = self._buf[self._at:self._at + n]
        self._at += n
        return out

    def _frame(self) -> tuple[int, bytes]:
        """One whole message: (opcode, payload); fragments joined."""
        data, first = b"", None
        while True:
            b0, b1 = self._recv(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._recv(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._recv(8))[0]
            mask = self._recv(4) if b1 & 0x80 else None
            part = self._recv(n)
            if mask:
                part = bytes(c ^ mask[i % 4] for i, c in enumerate(part))
            op = b0 & 0x0F
            if op >= 0x8:                  # control frames may come between fragments
                if op == 0x9:
                    self._send(0xA, part)
                elif op == 0x8:
                    return op, part
                continue
            first = op if first is None else first
            data += part
            if b0 & 0x80:
                return first, data

    def _send(self, op: int, payload: bytes) -> None:
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x80 | op]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
                                     if n < 65536 else bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.sock.sendall(head + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(payload)))

    def read_one(self) -> None:
        """Read one server message and file it (server info, advertisements, message data)."""
        op, data = self._frame()
        if op == 0x8:
            self.closed = True
            raise ConnectionError("closed")
        if op == 0x1:
            msg = json.loads(data)
            if msg.get("op") == "serverInfo":
                self.server_info = msg
            elif msg.get("op") == "advertise":
                self.channels.update({c["id"]: c for c in msg["channels"]})
        elif op == 0x2 and data[0] == MESSAGE_DATA:
            sub, log_ns = struct.unpack_from("<IQ", data, 1)
            self.messages.append((self.channels[self.subscriptions[sub]]["topic"], log_ns, bytes(data[13:])))

    def advertised(self, n: int) -> dict[int, dict]:
        """Read until ``n`` channels are advertised."""
        while len(self.channels) < n:
            self.read_one()
        return self.channels

    def subscribe_all(self) -> None:
        subs = [{"id": i + 1, "channelId": cid} for i, cid in enumerate(sorted(self.channels))]
        self.subscriptions.update({s["id"]: s["channelId"] for s in subs})
        self._send(0x1, json.dumps({"op": "subscribe", "subscriptions": subs}).encode())

    def run(self) -> None:
        """Read until the server closes the connection."""
        try:
            while True:
                self.read_one()
        except (ConnectionError, OSError):
            self.closed = True

    def close(self) -> None:
        self.sock.close()


def main(argv: list[str]) -> None:
    from collections import Counter

    client = WatchClient(int(argv[0]), timeout_s=60.0)
    client.advertised(int(argv[1]) if len(argv) > 1 else 1)
    client.subscribe_all()
    print("subscribed", flush=True)
    client.run()
    print(json.dumps(Counter(t for t, _, _ in client.messages)), flush=True)


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
