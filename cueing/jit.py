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
