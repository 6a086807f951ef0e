"""The plant's layout: the tables of ``cueing.tables`` (PLANT_PARAMS, PLANT_STATE, PLANT_OUTPUTS,
PLANT_SCRATCH) and the constants ``cueing.gen_slots`` generates from them (``cueing.plant._slots``).

Numba-free, so that building a plant (``cueing.plant.build``) loads no JIT; the kernels of
``cueing.plant.kernel`` index parameter ``k`` of a plant at ``pp[po + P_<NAME> st]`` (``st`` 1 on
a row, ``LANES`` on a block workspace, whose plant regions start at ``WP``, ``WS``, ``WY``, ``WT``).
"""

from cueing._slots import BLOCK_LEN, CORE_BLOCK_LEN  # noqa: F401
from cueing.plant._slots import *  # noqa: F401,F403  (the generated constants)
from cueing.tables import (LANES, LTI_MAX_ORDER, PLANT_FEEDBACK, PLANT_INPUTS, PLANT_MODEL, PLANT_OUTPUTS,  # noqa: F401
                           PLANT_PARAMS, PLANT_SCRATCH, PLANT_STATE, PLANT_TRUTH)

# How a block draws its sensor noise (plant_block_load decides, plant_block_step draws)
NOISE_OFF = 0      # no lane has noise or drift: nothing drawn
NOISE_LANES = 1    # each lane draws normal_pair(its seed, n)
NOISE_SHARED = 2   # every lane has the same seed: one normal_pair(seed, n) per frame serves them all
