"""The formation flight (``flightsim fly``): scenario, pilot, tanker, frame loop, recording.

Vector width: a flight interleaves numba kernels of a few configurations with
JSBSim's scalar code on one core. 512-bit instructions lower that core's clock
(the AVX-512 frequency licence) and slowed whole flights: ``bench/fly_speed.py
--repeat 5``, alternating runs on this project's machine, 850-875 ms without
the recording at 512 bits against 653-688 ms at 256; a few configurations gain
nothing from wider vectors. So a process that imports this package before
numba's width is decided asks ``cueing.jit`` for 256 bits, unless the user set
``FLIGHTSIM_VECTOR_BITS`` (or numba's own variables) themselves.
"""

import os

os.environ.setdefault("FLIGHTSIM_VECTOR_BITS", "256")
