"""Test-wide settings: under CI, hypothesis draws a fixed sequence of examples,
so a red run is reproducible from the commit alone."""

import os

from hypothesis import settings

# the first compile's notice (cueing.jit) would be a second stderr line of whichever command compiles first
os.environ.setdefault("FLIGHTSIM_COMPILE_NOTICE", "0")
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
