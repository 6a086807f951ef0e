"""Observers of a closed loop: systems that read signals of the loop and only accumulate.

The fidelity sums (``cueing.tables.METRICS``), one frame: with x = aircraft a_z + g and
y = cab a_z + g (ft/s^2, down positive)

    n += 1,  sum_x += x,  sum_y += y,  sum_xx += x^2,  sum_yy += y^2,  sum_xy += x y,
    max_abs_theta_cmd_deg = max(., |theta_cmd|),  sum_theta_cmd_sq += theta_cmd^2,
    frames_pitch_clamped += [theta_cmd <= pitch_min or theta_cmd >= pitch_max],
    frames_fault += fault,

from which ``flightsim.replay.RunSummary`` takes the correlation, gain and rms figures.
``fidelity_sums`` (the a_z pair's ``az_pair_sums`` and the command's ``command_sums``) runs on any
stride (1: a row of sums; ``LANES``: a block lane);
``fidelity_block`` is the observer of a block workspace's lanes.
"""

from __future__ import annotations

import cueing.jit  # noqa: F401  (first: numba's vector width, see there)
import numba as nb

from cueing.blocks import LANE
from cueing.constants import G_FPS2
from cueing.layout import (LANES, M_FRAMES_FAULT, M_FRAMES_PITCH_CLAMPED, M_MAX_ABS_THETA_CMD_DEG, M_N,
                           M_SUM_THETA_CMD_SQ, M_SUM_X, M_SUM_XX, M_SUM_XY, M_SUM_Y, M_SUM_YY, METRICS, M)
from cueing.systems import Observer, register


@nb.njit(**LANE)
def az_pair_sums(m, mo, st, az_fps2, az_cab_fps2):
    """The a_z pair's sums (n, sum_x ... sum_xy) of one frame at m[mo + M_<name> st]."""
    xa = az_fps2 + G_FPS2
    ya = az_cab_fps2 + G_FPS2
    m[mo + M_N * st] += 1.0
    m[mo + M_SUM_X * st] += xa
    m[mo + M_SUM_Y * st] += ya
    m[mo + M_SUM_XX * st] += xa * xa
    m[mo + M_SUM_YY * st] += ya * ya
    m[mo + M_SUM_XY * st] += xa * ya


@nb.njit(**LANE)
def command_sums(m, mo, st, theta_cmd_deg, pitch_min_deg, pitch_max_deg, fault):
    """The command's sums (max |theta_cmd|, sum theta_cmd^2, clamped and fault frames) of one frame."""
    th = theta_cmd_deg
    big = m[mo + M_MAX_ABS_THETA_CMD_DEG * st]
    m[mo + M_MAX_ABS_THETA_CMD_DEG * st] = abs(th) if abs(th) > big else big
    m[mo + M_SUM_THETA_CMD_SQ * st] += th * th
    clamped = (th <= pitch_min_deg) | (th >= pitch_max_deg)
    m[mo + M_FRAMES_PITCH_CLAMPED * st] += 1.0 if clamped else 0.0
    m[mo + M_FRAMES_FAULT * st] += fault


@nb.njit(**LANE)
def fidelity_sums(m, mo, st, az_fps2, az_cab_fps2, theta_cmd_deg, pitch_min_deg, pitch_max_deg, fault):
    """One frame into the sums at m[mo + M_<name> st] (equations in the module docstring)."""
    az_pair_sums(m, mo, st, az_fps2, az_cab_fps2)
    command_sums(m, mo, st, theta_cmd_deg, pitch_min_deg, pitch_max_deg, fault)


@nb.njit(**LANE)
def fidelity_block(w, n, at):
    """The fidelity sums of lanes 0 .. n-1 take the frame just run; ``at``: the workspace offsets
    of the sums and of the signals ``FIDELITY.reads``, in that order."""
    m0, az, cab, theta, pitch_min, pitch_max, fault = at
    for i in range(n):
        fidelity_sums(w, m0 + i, LANES, w[az + i], w[cab + i], w[theta + i], w[pitch_min + i], w[pitch_max + i],
                      w[fault + i])


@nb.njit(**LANE)
def fidelity_commands_block(w, n, at):
    """``fidelity_block`` of a frame whose cab sample was not measured (a networked base's lost
    sample): the command's sums alone, the a_z pair (and its count n) left as they are."""
    m0, _, _, theta, pitch_min, pitch_max, fault = at
    for i in range(n):
        command_sums(w, m0 + i, LANES, w[theta + i], w[pitch_min + i], w[pitch_max + i], w[fault + i])


FIDELITY = register(Observer(
    "fidelity",
    reads=(("algorithm", "inputs", "az_fps2"), ("plant", "outputs", "az_cab_fps2"),
           ("algorithm", "outputs", "theta_cmd_deg"), ("algorithm", "params", "pitch_min_deg"),
           ("algorithm", "params", "pitch_max_deg"), ("algorithm", "outputs", "fault")),
    sums=METRICS, base=M[0] // LANES, kernel=fidelity_block, unmeasured=fidelity_commands_block))
