"""Layout of the plant kernel's parameter vector ``pp`` and state vector ``ps``.

Numba-free, so that building a plant (``cueing.plant.build``) loads no JIT;
``cueing.plant.kernel`` indexes with these names. (The numba cache folder is
keyed by every ``cueing`` source, so a layout edit here recompiles the kernels.)

The layout is the same for every model kind, so plants of any mix of models
stack as rows of one 2-D array. Angles in deg, rates in deg/s.
"""

# largest order of the "lti" / "identified" accelerometer-path state space (declared
# with the configuration it bounds)
from cueing.layout import CORE_BLOCK_LEN, LANES
from cueing.plant.config import LTI_MAX_ORDER  # noqa: F401

# Output vector written by plant_step / plant_output.
OUT_THETA_MEAS_DEG = 0
OUT_PHI_MEAS_DEG = 1
OUT_PSI_MEAS_DEG = 2
OUT_ACCEL_MEAS_V = 3
OUT_AZ_CAB_FPS2 = 4
N_OUT = 5

MODEL_RIGID_BEAM = 0
MODEL_IDENTIFIED = 1
MODEL_LTI = 2

_n = 0


def _take(k: int) -> int:
    global _n
    start = _n
    _n += k
    return start


P_MODEL = _take(1)
P_DT_S = _take(1)
P_PITCH_DEG_PER_V = _take(1)
P_ROLL_DEG_PER_V = _take(1)
P_YAW_DEG_PER_V = _take(1)
P_PITCH_A = _take(16)   # 4x4 row-major, ZOH
P_PITCH_B = _take(4)
P_PITCH_C_ALPHA = _take(4)  # pitch angular acceleration (deg/s^2) = C x
P_ROLL_A = _take(4)
P_ROLL_B = _take(2)
P_YAW_A = _take(4)
P_YAW_B = _take(2)
P_PITCH_MAX_DEG = _take(1)
P_PITCH_MIN_DEG = _take(1)
P_PITCH_RATE_DPS = _take(1)
P_ROLL_MAX_DEG = _take(1)
P_ROLL_MIN_DEG = _take(1)
P_ROLL_RATE_DPS = _take(1)
P_YAW_MAX_DEG = _take(1)
P_YAW_MIN_DEG = _take(1)
P_YAW_RATE_DPS = _take(1)
P_ARM_FT = _take(1)
P_SENSOR_HEIGHT_FT = _take(1)
P_PILOT_HEIGHT_FT = _take(1)
P_SENS_V_PER_FPS2 = _take(1)  # S / g
P_OFFSET_V = _take(1)   # offset + constant bias
P_NOISE_V = _take(1)
P_DRIFT_STEP_V = _take(1)  # drift_v_per_sqrt_s * sqrt(dt)
P_SEED = _take(1)
P_ADC_LSB_V = _take(1)  # A/D converter step (0: no converter modelled)
P_ADC_MAX_V = _take(1)  # A/D input range +-max
P_ACC_N = _take(1)      # order of the accelerometer-path state space (0 for rigid-beam)
P_ACC_A = _take(LTI_MAX_ORDER * LTI_MAX_ORDER)  # row stride LTI_MAX_ORDER
P_ACC_B = _take(LTI_MAX_ORDER)
P_ACC_C = _take(LTI_MAX_ORDER)
P_ACC_D = _take(1)
N_PARAMS = _n

_n = 0
S_PITCH = _take(4)      # [prefilter y1, y1 rate, theta, theta rate] of the servo cascade
S_THETA_DEG = S_PITCH + 2
S_THETA_DOT_DPS = S_PITCH + 3
S_PHI_DEG = _take(1)
S_PHI_DOT_DPS = _take(1)
S_PSI_DEG = _take(1)
S_PSI_DOT_DPS = _take(1)
S_ACC = _take(LTI_MAX_ORDER)
S_DRIFT_V = _take(1)
S_PITCH_CMD_V = _take(1)  # command held over the last frame (feed-through of "lti")
S_ACC_NEXT = _take(LTI_MAX_ORDER)  # scratch for the in-place state-space update
N_STATE = _n
del _n, _take

# ---- block workspace: the plant's slots follow the core's in a block workspace
# (cueing.layout), LANES values per slot, so a closed-loop frame runs core and
# plant across configurations on one array.
PLANT_SLOTS = N_PARAMS + N_STATE + N_OUT + 1
WP = CORE_BLOCK_LEN                   # parameter k of lane i at WP + k LANES + i
WS = WP + N_PARAMS * LANES            # state
WY = WS + N_STATE * LANES             # outputs (the sensors the next core frame reads)
WT_DYN_V = WY + N_OUT * LANES         # scratch: accelerometer-path output of "lti"/"identified"

# How a block draws its sensor noise (plant_block_load decides, plant_block_step draws)
NOISE_OFF = 0      # no lane has noise or drift: nothing drawn
NOISE_LANES = 1    # each lane draws normal_pair(its seed, n)
NOISE_SHARED = 2   # every lane has the same seed: one normal_pair(seed, n) per frame serves them all
PLANT_BLOCK_LEN = PLANT_SLOTS * LANES
BLOCK_LEN = CORE_BLOCK_LEN + PLANT_BLOCK_LEN  # float64 values of one closed-loop block workspace
