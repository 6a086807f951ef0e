"""Whether a flight runs its helpers in processes of their own: the tanker flown ahead
(:class:`flightsim.fly.tanker.TankerAhead`) and the recorder's writer
(:class:`flightsim.fly.record.Recorder`).

They need ``os.fork`` (Linux, macOS); ``fcntl`` only widens their pipes where the
system allows it. Without fork, or with ``FLIGHTSIM_SINGLE_PROCESS=1``, the flight runs
in one process: the tanker stepped inline, the recorder writing each block as it comes,
the same bits (JSBSim's random numbers are each aircraft's own; the writer gets the
same blocks either way).
"""

from __future__ import annotations

import contextlib
import os

try:
    import fcntl
except ImportError:  # not POSIX
    fcntl = None

SINGLE_PROCESS_ENV = "FLIGHTSIM_SINGLE_PROCESS"


def separate() -> bool:
    """True when the helpers run in processes of their own (read at each flight's start)."""
    return hasattr(os, "fork") and os.environ.get(SINGLE_PROCESS_ENV, "") != "1"


def widen_pipe(fd: int, nbytes: int) -> None:
    """Ask for a pipe of ``nbytes`` (Linux); elsewhere, or above the system's limit, the default size works too."""
    if fcntl is not None and hasattr(fcntl, "F_SETPIPE_SZ"):
        with contextlib.suppress(OSError):
            fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, nbytes)
