"""A second process on loopback attacking a signed motion base during a flight.

``python platform_attacker.py BASE_PORT MIRROR_PORT SECONDS`` sends to the base, round robin
every millisecond, unsigned and wrongly signed ``SET_ATTITUDE_TARGET`` (30 deg pitch, the
current frame's time) and ``PARAM_SET`` of ``SESSION`` and ``FRAME_HZ``, all with the owner's
system and component ids; the wrongly signed ones on the owner's signing link id with a
far-future timestamp (to move the owner's stream clock). Every datagram the proxy mirrors to
MIRROR_PORT (the owner's signed packets) is replayed 20 ms later. It stops SECONDS after its
start, or once the mirror has been quiet for 1 s after its first packet, and prints what it
sent as JSON: {"unsigned": N, "bad_signature": N, "replayed": N}.
"""

from __future__ import annotations

import json
import math
import os
import socket
import sys
import time
from collections import deque

from pymavlink.dialects.v20 import common as mavlink

from flightsim.mavlink.platform import BASE_COMPONENT, CLIENT_COMPONENT, CLIENT_LINK_ID, SYSTEM_ID

PITCH_Q = [math.cos(math.radians(15.0)), 0.0, math.sin(math.radians(15.0)), 0.0]   # 30 deg nose up


class _Sink:
    def write(self, buf):
        pass


def main() -> None:
    base_port, mirror_port, seconds = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.connect(("127.0.0.1", base_port))
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", mirror_port))
    rx.setblocking(False)
    plain = mavlink.MAVLink(_Sink(), srcSystem=SYSTEM_ID, srcComponent=CLIENT_COMPONENT)
    forged = mavlink.MAVLink(_Sink(), srcSystem=SYSTEM_ID, srcComponent=CLIENT_COMPONENT)
    forged.signing.secret_key = os.urandom(32)
    forged.signing.link_id = CLIENT_LINK_ID
    forged.signing.timestamp = 1 << 46
    forged.signing.sign_outgoing = True
    sent = {"unsigned": 0, "bad_signature": 0, "replayed": 0}
    captured: deque = deque()
    t0 = time.monotonic()
    last_capture = None
    i = 0
    print("ready", file=sys.stderr, flush=True)
    while True:
        now = time.monotonic()
        if now - t0 > seconds or (last_capture is not None and now - last_capture > 1.0 and not captured):
            break
        while True:
            try:
                captured.append((now + 0.02, rx.recv(65536)))
                last_capture = now
            except BlockingIOError:
                break
        while captured and captured[0][0] <= now:
            tx.send(captured.popleft()[1])
            sent["replayed"] += 1
        ms = int((now - t0) * 1000.0)
        for mav, kind in ((plain, "unsigned"), (forged, "bad_signature")):
            which = i % 3
            if which == 0:
                msg = mavlink.MAVLink_set_attitude_target_message(ms, SYSTEM_ID, BASE_COMPONENT, 1 | 2 | 4 | 64,
                                                                  PITCH_Q, 0.0, 0.0, 0.0, 0.0)
            elif which == 1:
                msg = mavlink.MAVLink_param_set_message(SYSTEM_ID, BASE_COMPONENT, b"SESSION", float(i + 7), 9)
            else:
                msg = mavlink.MAVLink_param_set_message(SYSTEM_ID, BASE_COMPONENT, b"FRAME_HZ", 30.0, 9)
            tx.send(msg.pack(mav))
            sent[kind] += 1
        i += 1
        time.sleep(0.001)
    print(json.dumps(sent), flush=True)


if __name__ == "__main__":
    main()
