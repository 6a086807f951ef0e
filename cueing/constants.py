"""Physical constants and the plausibility envelope of the cueing inputs, declared once.

The one module of ours every package may import (maneuvers and aircraft too): it imports
only ``math``. The kernels fold these values in, so they live in ``cueing``, whose sources
key the numba cache.

The safety envelope treats an input outside these bounds like a non-finite one
(held, then faded): they are physical limits no piloted aircraft reaches, wide
enough that no real flight trips them. The maneuver generator's command-line
checks use the same numbers.
"""

import math

G_FPS2 = 32.174          # GMOT of the listing, ft/s^2
R2D = 57.2957795         # the listing's rad-to-deg constant (not math.degrees: bit-for-bit with VPI_MOTION)
D2R = math.pi / 180.0    # degree trigonometry (the listing's COSD, SIND, ASIND)
RAD2DEG = 180.0 / math.pi  # every other rad-to-deg of the project (distinct from the listing's R2D)
M_PER_FT = 0.3048        # international foot, exact

# |specific force| per axis: 20 g; |roll rate|: 720 deg/s; dynamic pressure 0..3000 psf
# (Mach 2 at sea level is about 5,900 psf; the F/A-18's structural limit near 1,900 psf).
ACCEL_MAX_FPS2 = 20.0 * G_FPS2
ROLL_RATE_MAX_DPS = 720.0
QBAR_MIN_PSF = 0.0
QBAR_MAX_PSF = 3000.0

# Measured feedback: no cab angle reaches +-90 deg (the base's travel is +20/-10 deg pitch);
# the accelerometer's data-acquisition range is +-10 V.
FEEDBACK_ANGLE_MAX_DEG = 90.0
ACCEL_V_MAX = 10.0

# Largest plausible change of each input in one frame (a spike beyond it is held). At
# 60 Hz: 2 g per frame is 120 g/s, some 20 times the F/A-18's onset rate (a few g/s)
# and above buffet or a carrier touchdown at the pilot station; 250 deg/s per frame
# of roll rate is 15,000 deg/s^2 (the aircraft's roll acceleration is a few hundred);
# 1,000 psf per frame of dynamic pressure is 60,000 psf/s (real q-bar moves tens of
# psf/s; a q-bar sample only moves a gain within its schedule, so the bound is wide
# and mainly the range guards it); 10 deg per frame of cab
# angle is 600 deg/s (the servos move tens of deg/s); 5 V per frame of accelerometer
# output is 10 g at the listing's 0.5 V/g (a stop impact of the base stays below it).
# A step beyond its bound (not a flight signal) is held until the allowance, which
# grows by one bound per held frame, reaches it.
ACCEL_JUMP_MAX_FPS2 = 2.0 * G_FPS2
ROLL_RATE_JUMP_MAX_DPS = 250.0
QBAR_JUMP_MAX_PSF = 1000.0
FEEDBACK_ANGLE_JUMP_MAX_DEG = 10.0
ACCEL_V_JUMP_MAX_V = 5.0
