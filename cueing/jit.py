"""numba's code-generation setting for the frame kernels, applied before numba compiles anything.

LLVM tunes for AVX-512 CPUs with ``prefer-256-bit``: vector code stays 256 bits
wide. The frame loops, vectorised across configurations, run about 1.35x more
config-frames per CPU second 512 bits wide (``bench/replay_batch.py``: 6.0-6.8e6
against 8.6-9.0e6 on this project's 2-core AVX-512 machine), so on a CPU with
AVX-512 this module passes numba the host's own features plus
``-prefer-256-bit`` (``NUMBA_CPU_FEATURES``). It applies to every numba
function the process compiles. Nothing changes where the user has chosen
``NUMBA_CPU_NAME`` or ``NUMBA_CPU_FEATURES``, or set
``FLIGHTSIM_VECTOR_BITS=256`` (which ``flightsim.fly`` sets by default: a flight
runs a few configurations among scalar code, where 512-bit instructions cost
clock speed and gain nothing). A frame computes the same bits at either width
(lane-wise IEEE arithmetic, no fast-math); the tests compare the JIT's frames
with those of the drivers compiled at install for generic x86-64.

Imported by every ``cueing`` module that imports numba, before it does (the
host query loads llvmlite, about 0.1 s, which a replay on the compiled drivers
never pays).

It also says, once a process and on stderr, when numba starts compiling a
kernel its cache does not hold (numba's ``numba:compile`` event fires on a
compile, not on a load from the cache): what the wait is and where the cache
is. A warm run compiles nothing and says nothing.
"""

from __future__ import annotations

import os
import sys

NO_PREFERENCE = "-prefer-256-bit"


def prefer_wide_vectors() -> str | None:
    """Set ``NUMBA_CPU_FEATURES`` for 512-bit vectors when the host has AVX-512 and
    the user chose nothing; returns the feature string set, or None."""
    if any(os.environ.get(k) for k in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")):
        return None
    if os.environ.get("FLIGHTSIM_VECTOR_BITS", "") == "256":
        return None
    import llvmlite.binding as ll

    features = ll.get_host_cpu_features()
    if not features.get("avx512f"):
        return None
    os.environ["NUMBA_CPU_FEATURES"] = f"{features.flatten()},{NO_PREFERENCE}"
    if "numba" in sys.modules:  # imported before us: make it read the setting (nothing compiled yet)
        from numba.core import config

        config.reload_config()
    return os.environ["NUMBA_CPU_FEATURES"]


CPU_FEATURES = prefer_wide_vectors()

from numba.core import config as _numba_config  # noqa: E402  (after the setting above: numba reads it on import)
from numba.core import event as _numba_event  # noqa: E402

COMPILE_S = ("about 10-30 s for a flight or a small sweep, some minutes for a large sweep's parallel frame "
             "driver")
"""The wait the notice announces with the drivers compiled at install: ``bench/cold_start.py``'s
first fly and thesis sweep on a 2-core machine (16 and 19 s) and the parallel driver (274 s, issue 19)."""
COMPILE_S_JIT = "about 2-3 min: the frame drivers compiled at install are {route}"
"""The same without them (``cueing.aot.status()``): 124 and 195 s by ``bench/cold_start.py``."""


NOTICE_ENV = "FLIGHTSIM_COMPILE_NOTICE"  # "0": no notice (the test suite, whose commands' stderr it checks)


class CompileNotice(_numba_event.Listener):
    """numba listener of ``numba:compile``: one line on stderr at the process's first compile
    (what the wait is and where numba caches the result)."""

    def __init__(self):
        self.said = False

    def on_start(self, event) -> None:
        if self.said or os.environ.get(NOTICE_ENV) == "0":
            return
        self.said = True
        from cueing import aot

        route = aot.status()
        wait = COMPILE_S if route == "compiled" else COMPILE_S_JIT.format(route=route)
        where = _numba_config.CACHE_DIR or "__pycache__ beside the sources"
        print(f"flightsim: compiling numba kernels, first run of these sources only ({wait}); cache: {where}",
              file=sys.stderr, flush=True)

    def on_end(self, event) -> None:
        pass


NOTICE = CompileNotice()
_numba_event.register("numba:compile", NOTICE)
