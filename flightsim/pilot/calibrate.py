"""Calibration of a game controller from what it reported while a person moved it on cue.

Phases (each an array of samples x axes of raw SDL values):

  ``rest``            hands off: each axis's rest value c (the mean) and its noise n (max |a - c|);
                      the dead band is max(DEAD_BAND_MIN, DEAD_BAND_NOISE n), capped at 0.5
  ``pitch``, ``roll``  the stick moved fully both ways on that axis only: the axis is the one
                      (not yet taken) with the widest travel, lo/hi its extremes
  ``pitch_fwd``       the stick held forward: invert if that reads below the rest value (SDL's usual)
  ``roll_right``      held right: invert if below the rest value
  ``throttle``        the throttle through its travel (no axis moves beyond MOVE_MIN: none, the keys)
  ``throttle_full``   held at full: invert if below the rest value

The result is a :class:`flightsim.pilot.devices.StickConfig`, validated as any settings file is.
"""

from __future__ import annotations

import numpy as np

from flightsim.errors import FlightsimError
from flightsim.pilot.devices import KeysConfig, PitchAxis, RollAxis, StickConfig, ThrottleAxis

DEAD_BAND_MIN = 0.02
DEAD_BAND_NOISE = 3.0
MOVE_MIN = 0.5            # an axis that moved less than this (of its -1..1 range) was not the one moved
PHASES = ("rest", "pitch", "pitch_fwd", "roll", "roll_right", "throttle", "throttle_full")


def _axis(cls, samples: dict[str, np.ndarray], move: str, hold: str, taken: set[int], required: bool):
    rest = samples["rest"]
    c = rest.mean(axis=0)
    travel = samples[move].max(axis=0) - samples[move].min(axis=0)
    for i in taken:
        travel[i] = -1.0
    i = int(np.argmax(travel))
    if travel[i] < MOVE_MIN:
        if required:
            raise FlightsimError(f"calibrate: no axis moved during the {move} step (widest travel "
                                 f"{max(travel[i], 0.0):.2f}); move the control fully both ways")
        return cls(axis=-1)
    lo, hi = float(samples[move][:, i].min()), float(samples[move][:, i].max())
    center = float(min(max(c[i], lo + 1e-3), hi - 1e-3))
    noise = float(np.max(np.abs(rest[:, i] - c[i])))
    band = min(0.5, max(DEAD_BAND_MIN, DEAD_BAND_NOISE * noise))
    if cls is ThrottleAxis:
        band = 0.0            # a lever rests anywhere: no band
    invert = bool(np.median(samples[hold][:, i]) < c[i])
    taken.add(i)
    return cls(axis=i, invert=invert, center=round(center, 4), lo=round(lo, 4), hi=round(hi, 4),
               dead_band=round(band, 4))


def calibrate_from(samples: dict[str, np.ndarray], device: int = 0, keys: KeysConfig | None = None) -> StickConfig:
    """The settings the phases' samples give (see the module doc)."""
    missing = [p for p in PHASES if p not in samples or len(samples[p]) == 0]
    if missing:
        raise FlightsimError(f"calibrate: no samples in the {', '.join(missing)} step")
    taken: set[int] = set()
    pitch = _axis(PitchAxis, samples, "pitch", "pitch_fwd", taken, True)
    roll = _axis(RollAxis, samples, "roll", "roll_right", taken, True)
    throttle = _axis(ThrottleAxis, samples, "throttle", "throttle_full", taken, False)
    return StickConfig(device=device, pitch=pitch, roll=roll, throttle=throttle, keys=keys or KeysConfig())
