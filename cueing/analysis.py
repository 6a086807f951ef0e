"""Closed-loop stability of a configuration with its plant, from the kernels themselves.

The discrete closed loop (core frame + plant frame, feedback held one frame) is
a map z[k+1] = F(z[k]) of the stacked state z = (core state, plant state,
plant outputs) for trimmed level-flight input. ``closed_loop_poles``
linearises F by central differences about the settled trim (after the
accelerometer calibration) and returns the eigenvalues of the Jacobian: the
frame-rate poles of exactly the code that runs, including its Euler and
Adams-Bashforth discretisations. Noise, drift and the A/D converter's
quantisation (not differentiable) are switched off for the linearisation. Kinematic integrators outside the loop (cab position, the frame
counter) sit at 1; the loop is stable when no pole lies outside the unit circle
by more than ``STABILITY_MARGIN``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cueing.batch import THESIS_LOOP
from cueing.config import CueingConfig
from cueing.constants import G_FPS2
from cueing.core import new_block
from cueing.layout import N_AIRCRAFT_INPUTS, N_STATE, S_FRAME_J, U_AZ_FPS2, U_QBAR_PSF
from cueing.plant import N_OUT, build_plant
from cueing.systems import drivers

STABILITY_MARGIN = 1e-3  # |pole| above 1 + this is unstable (growth faster than ~0.06/s at 60 Hz)
SETTLE_FRAMES = 300  # past the 85-frame accelerometer calibration


def _quiet(cfg: CueingConfig) -> CueingConfig:
    sensor = dataclasses.replace(cfg.plant.sensor, noise_v_rms=0.0, drift_v_per_sqrt_s=0.0, adc_bits=0)
    return dataclasses.replace(cfg, plant=dataclasses.replace(cfg.plant, sensor=sensor))


class _Loop:
    """One frame of the thesis loop (``cueing.batch.THESIS_LOOP``'s ``closed_loop_frame``, one
    lane) as a function of the stacked state z = (core state, plant state, plant outputs)."""

    def __init__(self, cfg: CueingConfig, dt_s: float, qbar_psf: float):
        self.core, self.base = THESIS_LOOP.algorithm, THESIS_LOOP.plant
        self.closed_loop_frame = drivers(THESIS_LOOP).closed_loop_frame
        self.p = self.core.compile_params(cfg, dt_s)[None, :]
        self.plant = build_plant(cfg.plant, dt_s)
        self.pp = self.plant.params[None, :]
        self.a_in = np.zeros(N_AIRCRAFT_INPUTS)
        self.a_in[U_AZ_FPS2] = -G_FPS2
        self.a_in[U_QBAR_PSF] = qbar_psf
        self.w = new_block()
        self.n_ps = self.plant.initial_state().shape[0]

    def frame(self, z: np.ndarray, k: int) -> np.ndarray:
        s = z[None, :N_STATE].copy()
        ps = z[None, N_STATE:N_STATE + self.n_ps].copy()
        y = z[None, N_STATE + self.n_ps:].copy()
        self.core.load(self.w, self.p, s, 0, 1)
        self.closed_loop_frame(self.w, 1, self.pp, ps, y, 0, self.a_in, k)
        self.core.store(self.w, s, 0, 1)
        return np.concatenate([s[0], ps[0], y[0]])

    def step(self, z: np.ndarray) -> np.ndarray:
        return self.frame(z, 1)

    def settled(self) -> np.ndarray:
        ps = self.plant.initial_state()
        y = np.zeros(N_OUT)
        self.base.output(self.plant.params, ps, 0, y)
        z = self.frame(np.concatenate([np.zeros(N_STATE), ps, y]), 0)
        for _ in range(SETTLE_FRAMES - 1):
            z = self.step(z)
        return z


def closed_loop_poles(cfg: CueingConfig, dt_s: float = 1.0 / 60.0, qbar_psf: float | None = None) -> np.ndarray:
    """Frame-rate eigenvalues of the linearised closed loop about trim.

    ``qbar_psf`` sets the schedule's operating point (default: the lower
    schedule breakpoint, 134 psf, where the scheduled gain is highest).
    """
    loop = _Loop(_quiet(cfg), dt_s, cfg.schedule.qbar_lo_psf if qbar_psf is None else qbar_psf)
    z0 = loop.settled()
    keep = np.ones(z0.shape[0], dtype=bool)
    keep[S_FRAME_J] = False  # the frame counter only counts
    idx = np.flatnonzero(keep)
    jac = np.zeros((idx.size, idx.size))
    for col, i in enumerate(idx):
        h = 1e-6 * max(1.0, abs(z0[i]))
        zp, zm = z0.copy(), z0.copy()
        zp[i] += h
        zm[i] -= h
        jac[:, col] = (loop.step(zp)[idx] - loop.step(zm)[idx]) / (2.0 * h)
    return np.linalg.eigvals(jac)


def is_stable(cfg: CueingConfig, dt_s: float = 1.0 / 60.0, qbar_psf: float | None = None) -> bool:
    """True when no closed-loop pole lies outside the unit circle (beyond the margin)."""
    return bool(np.max(np.abs(closed_loop_poles(cfg, dt_s, qbar_psf))) <= 1.0 + STABILITY_MARGIN)
