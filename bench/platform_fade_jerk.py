"""The cab's jerk when the networked base fades to neutral before a reset, against its jerk in motion.

    python bench/platform_fade_jerk.py [--amplitude-deg 5] [--freq-hz 0.5]

A signed ``PlatformServer`` on a thread (tracing its cab) is driven for 3 s by set-points of a
sine in pitch and roll (the amplitude and frequency given: 5 deg at 0.5 Hz is 16 deg/s, past the
fade's 5 deg/s; the first second, the sine's start, is left out of the driven part's figures),
then one event: a new session, a frame-rate change, the owner's end of session,
the owner's silence (a lost link). For the driven part and for each event's fade and reset the
bench prints the largest cab jerk: d^3 theta/dt^3 and d^3 phi/dt^3 of the measured angles
(deg/s^3) and d a_z/dt of the cab's a_z (ft/s^3), third and first differences of the frames.
A burst of refused messages moves the cab not at all (tests/test_mavlink_platform_security.py:
the attacked flight equals the clean one bit for bit), so its jerk is 0. The last line is the
largest jerk of any event, in deg/s^3.
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from cueing.presets import load_config  # noqa: E402
from flightsim.mavlink.link import KEY_BYTES, Link  # noqa: E402
from flightsim.mavlink.platform import (BASE_COMPONENT, CLIENT_COMPONENT, CLIENT_LINK_ID, SYSTEM_ID,  # noqa: E402
                                        TYPE_MASK, PlatformServer, _euler_to_quat)

RATE_HZ = 60.0
DT = 1.0 / RATE_HZ


def jerks(T: np.ndarray) -> tuple[float, float, float]:
    th, ph, az = T[:, 0], T[:, 1], T[:, 4]
    return (float(np.abs(np.diff(th, 3)).max() / DT ** 3), float(np.abs(np.diff(ph, 3)).max() / DT ** 3),
            float(np.abs(np.diff(az)).max() / DT))


def one(event: str, amp_deg: float, f_hz: float, key: bytes) -> tuple[tuple, tuple]:
    port = _free_port()
    srv = PlatformServer(f"udpin:127.0.0.1:{port}", load_config("final", []), key=key, trace=True, link_timeout_s=0.3)
    done = []
    th = threading.Thread(target=srv.serve, kwargs={"until": lambda: bool(done)}, daemon=True)
    th.start()
    link = Link(f"udpout:127.0.0.1:{port}", SYSTEM_ID, CLIENT_COMPONENT, key, CLIENT_LINK_ID)
    mav = link.mav
    try:
        def until(cond, send=None, timeout_s=20.0):
            end = time.monotonic() + timeout_s
            while not cond() and time.monotonic() < end:
                if send:
                    send()
                time.sleep(0.05)
                link.recv()
            assert cond(), event
        until(lambda: srv.rate_hz == RATE_HZ, lambda: mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"FRAME_HZ",
                                                                          RATE_HZ, 9))
        until(lambda: srv.session == 77.0, lambda: mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"SESSION", 77.0, 9))
        n = int(3.0 * RATE_HZ)
        for k in range(n):
            a = math.radians(amp_deg * math.sin(2 * math.pi * f_hz * k * DT))
            mav.set_attitude_target_send(int(round(k * 1000 * DT)), SYSTEM_ID, BASE_COMPONENT, TYPE_MASK,
                                         _euler_to_quat(a, a, 0.0), 0.0, 0.0, 0.0, 0.0)
            until(lambda: srv.next_k == k + 1)
            while link.recv()[0] is not None:
                pass
        t0 = len(srv.trace)
        if event == "new session":
            until(lambda: srv.session == 78.0 and not srv.fading,
                  lambda: mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"SESSION", 78.0, 9))
        elif event == "rate change":
            until(lambda: srv.rate_hz == 50.0 and not srv.fading,
                  lambda: mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"FRAME_HZ", 50.0, 9))
        elif event == "end of session":
            mav.param_set_send(SYSTEM_ID, BASE_COMPONENT, b"SESSION", 0.0, 9)
            until(lambda: srv.owner is None)
        else:
            until(lambda: srv.owner is None)          # silence: the link is lost after 0.3 s
        T = np.array(srv.trace)
        return jerks(T[int(RATE_HZ):t0]), jerks(T[t0 - 3:])
    finally:
        done.append(1)
        th.join(5)
        srv.close()
        link.close()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--amplitude-deg", type=float, default=5.0)
    ap.add_argument("--freq-hz", type=float, default=0.5)
    a = ap.parse_args()
    key = os.urandom(KEY_BYTES)
    worst = 0.0
    for event in ("new session", "rate change", "end of session", "lost owner"):
        moving, fade = one(event, a.amplitude_deg, a.freq_hz, key)
        worst = max(worst, fade[0], fade[1])
        print(f"{event:15s}: fade and reset: jerk theta {fade[0]:8.1f} phi {fade[1]:8.1f} deg/s^3, "
              f"d a_z/dt {fade[2]:7.2f} ft/s^3 | driven before it: theta {moving[0]:8.1f} phi {moving[1]:8.1f} "
              f"deg/s^3, d a_z/dt {moving[2]:7.2f} ft/s^3", flush=True)
    print("refused burst  : 0 (the cab does not move: the attacked flight equals the clean one bit for bit)")
    print(f"max_event_jerk_dps3={worst:.1f}")


if __name__ == "__main__":
    main()
