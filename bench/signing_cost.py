"""What MAVLink 2 signing costs a frame of the networked base: pack and parse, signed against unsigned.

    python bench/signing_cost.py [--frames 20000]

A frame's traffic is one SET_ATTITUDE_TARGET (client -> base) and ATTITUDE plus HIGHRES_IMU
(base -> client). Each is packed by one side's ``Link`` parser and parsed by the other's, as the
base and the client do (pymavlink's signing, with this project's check wrapped around it), without
sockets. The last line is the signed frame's extra time, in microseconds.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from flightsim.mavlink import link as L  # noqa: E402
from flightsim.mavlink.platform import (BASE_COMPONENT, BASE_LINK_ID, CLIENT_COMPONENT, CLIENT_LINK_ID,  # noqa: E402
                                        IMU_FIELDS, SYSTEM_ID, TYPE_MASK)


class Loop(L.Link):
    """A Link without a socket: what it writes is kept for the other side to parse."""

    def __init__(self, component, key, link_id):
        self.sock, self.server, self.peer, self.out = None, False, None, []
        self._parser(SYSTEM_ID, component, key, link_id)

    def write(self, buf):
        self._clock()                        # as on a socket
        self.out.append(buf)


def frames_per_s(key, n: int) -> float:
    client, base = Loop(CLIENT_COMPONENT, key, CLIENT_LINK_ID), Loop(BASE_COMPONENT, key, BASE_LINK_ID)
    q = [1.0, 0.0, 0.0, 0.0]
    t0 = time.perf_counter()
    for k in range(n):
        client.mav.set_attitude_target_send(k * 16, SYSTEM_ID, BASE_COMPONENT, TYPE_MASK, q, 0.0, 0.0, 0.0, 0.0)
        got = base.mav.parse_buffer(client.out.pop())
        base.mav.attitude_send(k * 16, 0.01, 0.02, 0.0, 0.0, 0.0, 0.0)
        base.mav.highres_imu_send(k * 16000, 0.0, 0.0, -9.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                  IMU_FIELDS)
        back = [m for buf in base.out for m in client.mav.parse_buffer(buf)]
        base.out.clear()
        assert len(got) == 1 and got[0].get_type() == "SET_ATTITUDE_TARGET" and len(back) == 2
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    key = os.urandom(L.KEY_BYTES)
    plain = min(frames_per_s(None, a.frames) for _ in range(a.repeat))
    signed = min(frames_per_s(key, a.frames) for _ in range(a.repeat))
    print(f"unsigned frame: {1e6 * plain:.1f} us (3 messages packed and parsed)")
    print(f"signed frame:   {1e6 * signed:.1f} us")
    print(f"signing_us_per_frame={1e6 * (signed - plain):.1f}")


if __name__ == "__main__":
    main()
