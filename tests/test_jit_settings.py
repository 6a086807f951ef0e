"""cueing.jit: 512-bit vectors asked of numba on AVX-512 hosts, and only when the user chose nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

PROBE = ("import json, os, cueing.batch\n"
         "from numba.core import config\n"
         "print(json.dumps([os.environ.get('NUMBA_CPU_FEATURES'), config.CPU_FEATURES]))\n")


def _probe(**env) -> list:
    base = {k: v for k, v in os.environ.items()
            if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "FLIGHTSIM_VECTOR_BITS")}
    out = subprocess.run([sys.executable, "-c", PROBE], env={**base, **env}, capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.splitlines()[-1])


def _host_has_avx512() -> bool:
    import llvmlite.binding as ll

    return bool(ll.get_host_cpu_features().get("avx512f"))


def test_wide_vectors_on_an_avx512_host_and_numba_reads_them():
    env_value, numba_value = _probe()
    if not _host_has_avx512():
        assert env_value is None and numba_value is None
        return
    assert env_value.endswith(",-prefer-256-bit") and "+avx512f" in env_value.split(",")
    assert numba_value == env_value  # numba's own config carries it (set before numba read its environment)


@pytest.mark.parametrize("env", [{"NUMBA_CPU_NAME": "generic"}, {"NUMBA_CPU_FEATURES": "+sse2"},
                                 {"FLIGHTSIM_VECTOR_BITS": "256"}])
def test_a_users_choice_is_left_alone(env):
    env_value, _ = _probe(**env)
    assert env_value == env.get("NUMBA_CPU_FEATURES")


def test_numba_imported_first_still_takes_the_setting():
    probe = "import numba\n" + PROBE
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    out = subprocess.run([sys.executable, "-c", probe], env=base, capture_output=True, text=True, check=True).stdout
    env_value, numba_value = json.loads(out.splitlines()[-1])
    assert numba_value == env_value


def test_a_flight_keeps_numbas_default_width():
    probe = "import flightsim.fly.loop\n" + PROBE
    base = {k: v for k, v in os.environ.items()
            if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "FLIGHTSIM_VECTOR_BITS")}
    out = subprocess.run([sys.executable, "-c", probe], env=base, capture_output=True, text=True, check=True).stdout
    assert json.loads(out.splitlines()[-1]) == [None, None]
