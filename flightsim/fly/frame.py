"""The arithmetic of one flight frame, as a numba kernel: formation geometry,
divergence checks, the scripted pilot, the frame's recorded row (each value into its named slot of
``flightsim.fly.rows``, the table the recording's topic fields come from).

The frame loop (``flightsim.fly.loop``) packs the JSBSim values of both
aircraft into ``x`` (layout ``flightsim.fly.rows.X_NAMES``; one ``struct.pack_into`` of the
receiver's every frame, of the tanker's when it has stepped), calls
:func:`frame` and hands the controls it leaves in ``fs`` back to JSBSim: the
per-frame Python is property reads and writes around one compiled call. Every
array the frame works on is a view of one flat buffer (:func:`work_buffer`),
so that call unboxes one array, not twelve (numba's per-argument dispatch
cost was most of the frame's). Its hand slots (``flightsim.fly.rows.HAND``) let a person's
device (``flightsim.pilot``) replace the scripted pilot's stick and throttle.

Geometry (``flightsim.fly.geometry``): both aircraft in the local flat-earth
frame, the tanker carried forward at its velocity to the receiver's time
(it steps at its own rate), the formation errors

    dx, dy, dz = receiver - (tanker + (-aft, right, below))       (north, east, down feet)
    vx, vy     = receiver - tanker velocity (north, east)

Checks, in this order (the first that holds is the frame's status): state not
finite, ground within ``GROUND_CLEARANCE_FT``, departure (alpha outside
``ALPHA_MIN_DEG..ALPHA_MAX_DEG``, |bank| beyond ``BANK_MAX_DEG``, below
``KTAS_MIN``), fuel below ``FUEL_RESERVE_LBS``, formation lost (once captured,
max |error| beyond ``lost_ft``), rendezvous failed (before, distance beyond
``rendezvous_max_ft``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from cueing.constants import RAD2DEG
from cueing.core import KERNEL
from flightsim.aero.fdm import KTS_TO_FPS
from flightsim.fly._rows import (AC_ALPHA_DEG, AC_ALT_FT, AC_BETA_DEG, AC_FUEL_LBS, AC_HDOT_FPS, AC_KCAS, AC_KTAS,
                                 AC_LAT_DEG, AC_LON_DEG, AC_MACH, AC_NZ_G, AC_PHI_DEG, AC_PSI_DEG, AC_Q_DPS, AC_R_DPS,
                                 AC_THETA_DEG, FE_DX_FT, FE_DY_FT, FE_DZ_FT, FE_IN_FORMATION, FE_VX_FPS, FE_VY_FPS,
                                 FE_VZ_FPS, PC_PHI_CMD_DEG, PC_PITCH_STICK, PC_ROLL_STICK, PC_THETA_CMD_DEG,
                                 PC_THROTTLE, PC_VX_CMD_FPS, TK_ALT_FT, TK_HDOT_FPS, TK_KTAS, TK_LAT_DEG, TK_LON_DEG,
                                 TK_PHI_DEG, TK_PSI_DEG, TK_THETA_DEG)
from flightsim.fly._rows import (ALPHA, AX, AY, AZ, BETA, CAPTURE, CAPTURED, DEPARTED, DT, ERR, FLYING, FUEL, GROUND,
                                 HAGL, HAND_LOST, HAND_ON, HAND_PITCH, HAND_ROLL, HAND_THR, HDOT, INSIDE, LAT, LAT0,
                                 LON, LON0, LOST, LOST_FORMATION, MACH, NO_FUEL, NO_RENDEZVOUS, NOT_FINITE, NZ, OFF_X,
                                 OFF_Y, OFF_Z, PHI, PSI, QBAR, R_M, R_N_COS, RENDEZVOUS_MAX, SETTLE, STICK_P,
                                 STICK_R, T_H, T_HDOT, T_LAT, T_LON, T_PHI, T_PSI, T_THETA, T_VE, T_VN, T_VT, THETA,
                                 THR, THR_TRIM, VC, VE, VN, VT, W_BUF, W_FS, W_G, W_GEO, W_HAND, W_NOISE, W_OPP, W_OPS,
                                 W_ROWS, W_T, W_U, W_X, H, P, Q, R, T, H0, T_T)
from flightsim.fly.guidance import PHI_CMD, THETA_CMD, VX_CMD, pilot_step

ALPHA_MAX_DEG, ALPHA_MIN_DEG, BANK_MAX_DEG, KTAS_MIN = 25.0, -10.0, 90.0, 100.0
GROUND_CLEARANCE_FT = 50.0
FUEL_RESERVE_LBS = 100.0           # below this the receiver is out of fuel: the flight stops

QBAR_NO_PILOT_PSF = -1.0
"""Below any dynamic pressure (the envelope's q-bar range starts at 0): with a person's device lost
(``HAND_LOST``) the core holds its last good input, latches its fault after ``safety.hold_timeout_s`` and
fades every axis to neutral; being finite, it is recorded and a replay fades the same."""


def work_buffer(parts: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """``parts`` (W_X .. W_ROWS; 1-D or 2-D float arrays) copied into one flat buffer:
    (buffer, layout: per part its offset, rows, columns; the parts' views of the buffer)."""
    lay = np.zeros((len(parts), 3), dtype=np.int64)
    at = 0
    for i, a in enumerate(parts):
        r, c = a.shape if a.ndim == 2 else (1, a.shape[0])
        lay[i] = at, r, c
        at += r * c
    w = np.empty(at)
    views = []
    for (o, r, c), a in zip(lay.tolist(), parts):
        v = w[o:o + r * c].reshape(a.shape)
        v[...] = a
        views.append(v)
    return w, lay, views


@nb.njit(**KERNEL)
def _vec(w, lay, i):
    return w[lay[i, 0]:lay[i, 0] + lay[i, 2]]


@nb.njit(**KERNEL)
def _mat(w, lay, i):
    return w[lay[i, 0]:lay[i, 0] + lay[i, 1] * lay[i, 2]].reshape((lay[i, 1], lay[i, 2]))


@nb.njit(**KERNEL)
def frame_step(x, geo, g, opp, ops, buf, noise, fs, k, u, rows, j, hand):
    """Frame ``k``: checks, pilot, the cueing inputs ``u[j]`` (5) and the recorded ``rows[j]``
    (its slots ``flightsim.fly._rows``, from the table ``flightsim.fly.rows``); returns the status
    (``FLYING`` = 0 to go on)."""
    rn = (x[LAT] - geo[LAT0]) * geo[R_M]
    re = (x[LON] - geo[LON0]) * geo[R_N_COS]
    rd = geo[H0] - x[H]
    lag = x[T] - x[T_T]
    tn = (x[T_LAT] - geo[LAT0]) * geo[R_M] + x[T_VN] * lag
    te = (x[T_LON] - geo[LON0]) * geo[R_N_COS] + x[T_VE] * lag
    td = geo[H0] - x[T_H] - x[T_HDOT] * lag
    dx, dy, dz = rn - tn - geo[OFF_X], re - te - geo[OFF_Y], rd - td - geo[OFF_Z]
    vx, vy = x[VN] - x[T_VN], x[VE] - x[T_VE]
    vt, alpha = x[VT], x[ALPHA]
    th_deg, ph_deg = x[THETA] * RAD2DEG, x[PHI] * RAD2DEG
    err = max(abs(dx), abs(dy), abs(dz))
    fs[ERR] = err
    if not (math.isfinite(vt) and math.isfinite(dz) and math.isfinite(alpha)):
        return NOT_FINITE
    if x[HAGL] < GROUND_CLEARANCE_FT:
        return GROUND
    if not (ALPHA_MIN_DEG < alpha < ALPHA_MAX_DEG and abs(ph_deg) < BANK_MAX_DEG and vt > KTAS_MIN * KTS_TO_FPS):
        return DEPARTED
    if x[FUEL] < FUEL_RESERVE_LBS:
        return NO_FUEL
    if fs[CAPTURED] > 0.5 and err > geo[LOST]:
        return LOST_FORMATION
    if fs[CAPTURED] < 0.5 and math.sqrt(dx * dx + dy * dy + dz * dz) > geo[RENDEZVOUS_MAX]:
        return NO_RENDEZVOUS
    inside = 1.0 if err <= geo[CAPTURE] else 0.0
    fs[INSIDE] = inside
    if inside > 0.5:
        fs[CAPTURED] = 1.0
    # the pilot: hands on trim while the motion system calibrates
    if k < geo[SETTLE]:
        sp, sr, thr = 0.0, 0.0, geo[THR_TRIM]
    else:
        sp, sr, thr = pilot_step(g, opp, ops, buf, noise, dx, dy, dz, vx, vy, x[T_HDOT], vt, alpha, th_deg, ph_deg)
        if hand[HAND_ON] > 0.5:         # a person flies; the scripted pilot's guidance stays recorded
            sp, sr, thr = hand[HAND_PITCH], hand[HAND_ROLL], hand[HAND_THR]
    fs[STICK_P], fs[STICK_R], fs[THR] = sp, sr, thr
    u[j, 0], u[j, 1], u[j, 2], u[j, 3] = x[AX], x[AY], x[AZ], x[P] * RAD2DEG
    u[j, 4] = QBAR_NO_PILOT_PSF if hand[HAND_LOST] > 0.5 else x[QBAR]
    # the recorded row, each value into its slot (flightsim.fly.rows)
    rows[j, AC_LAT_DEG], rows[j, AC_LON_DEG], rows[j, AC_ALT_FT] = x[LAT] * RAD2DEG, x[LON] * RAD2DEG, x[H]
    rows[j, AC_PHI_DEG], rows[j, AC_THETA_DEG], rows[j, AC_PSI_DEG] = ph_deg, th_deg, x[PSI] * RAD2DEG
    rows[j, AC_ALPHA_DEG], rows[j, AC_BETA_DEG] = alpha, x[BETA]
    rows[j, AC_KTAS], rows[j, AC_KCAS], rows[j, AC_MACH] = vt / KTS_TO_FPS, x[VC], x[MACH]
    rows[j, AC_NZ_G], rows[j, AC_HDOT_FPS] = -x[NZ], x[HDOT]
    rows[j, AC_Q_DPS], rows[j, AC_R_DPS], rows[j, AC_FUEL_LBS] = x[Q] * RAD2DEG, x[R] * RAD2DEG, x[FUEL]
    rows[j, TK_LAT_DEG], rows[j, TK_LON_DEG], rows[j, TK_ALT_FT] = x[T_LAT] * RAD2DEG, x[T_LON] * RAD2DEG, x[T_H]
    rows[j, TK_PHI_DEG], rows[j, TK_THETA_DEG] = x[T_PHI] * RAD2DEG, x[T_THETA] * RAD2DEG
    rows[j, TK_PSI_DEG], rows[j, TK_KTAS], rows[j, TK_HDOT_FPS] = x[T_PSI] * RAD2DEG, x[T_VT] / KTS_TO_FPS, x[T_HDOT]
    rows[j, FE_DX_FT], rows[j, FE_DY_FT], rows[j, FE_DZ_FT] = dx, dy, dz
    rows[j, FE_VX_FPS], rows[j, FE_VY_FPS], rows[j, FE_VZ_FPS] = vx, vy, x[T_HDOT] - x[HDOT]
    rows[j, FE_IN_FORMATION] = inside
    rows[j, PC_PITCH_STICK], rows[j, PC_ROLL_STICK], rows[j, PC_THROTTLE] = sp, sr, thr
    rows[j, PC_THETA_CMD_DEG], rows[j, PC_PHI_CMD_DEG], rows[j, PC_VX_CMD_FPS] = g[THETA_CMD], g[PHI_CMD], g[VX_CMD]
    return FLYING


@nb.njit(**KERNEL)
def frame(w, lay, k, j):
    """:func:`frame_step` of frame ``k`` (row ``j`` of the block) on the views of ``w``
    (layout ``lay`` of :func:`work_buffer`); also the frame's time into ``t[j]``."""
    geo = _vec(w, lay, W_GEO)
    _vec(w, lay, W_T)[j] = k * geo[DT]
    return frame_step(_vec(w, lay, W_X), geo, _vec(w, lay, W_G), _mat(w, lay, W_OPP), _mat(w, lay, W_OPS),
                      _mat(w, lay, W_BUF), _mat(w, lay, W_NOISE), _vec(w, lay, W_FS), k, _mat(w, lay, W_U),
                      _mat(w, lay, W_ROWS), j, _vec(w, lay, W_HAND))
