"""What a flight did, in numbers: formation keeping, the a_z the task produced,
and how faithfully each cueing configuration reproduced it.

- Formation: RMS and largest |error| per axis over the last minute (or the
  last half of a shorter flight), the time the receiver first came within
  ``formation.capture_ft`` of the point, the share of the window spent there.
- a_z: mean, standard deviation and range of the pilot-station specific force
  over the flight and over the formation window (ft/s^2, z down), and the a_z
  the pilot's corrections produce: the least-squares slope of a_z against
  pitch stick over the window (ft/s^2 per unit stick), the thesis's "higher
  dynamic pressure gives larger accelerations for the same corrections".
- Cueing, per configuration: correlation and regression gain of the cab's a_z
  (the plant's truth) against the aircraft's, both as increments from 1 g;
  the share of frames any axis sat at a command clamp or the cab at a travel
  stop (``flightsim.fidelity.metrics.limit_time_frac``, as sweeps count it); frames
  faulted and held.
"""

from __future__ import annotations

import math

import numpy as np

from cueing.batch import METRIC_NAMES
from flightsim.fly.loop import FlightRecord

WINDOW_S = 60.0


def _stats(x: np.ndarray) -> dict[str, float]:
    if len(x) == 0:
        return {"mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    return {"mean": float(x.mean()), "std": float(x.std()), "min": float(x.min()), "max": float(x.max())}


def summarize(rec: FlightRecord, capture_ft: float) -> dict:
    n, dt = rec.n, rec.dt_s
    w = rec.window()
    t = w["t_s"]
    t_end = t[-1] if n else 0.0
    window = min(WINDOW_S, t_end / 2.0)
    last = t >= t_end - window
    inside = w["in_formation"][last] > 0.5
    form = {"window_s": float(window), "capture_time_s": rec.capture_s,
            "time_in_formation_frac": float(inside.mean()) if last.any() else 0.0}
    for c in ("dx_ft", "dy_ft", "dz_ft"):
        e = w[c][last]
        form[c] = {"rms": float(np.sqrt((e * e).mean())) if len(e) else math.nan,
                   "max_abs": float(np.abs(e).max()) if len(e) else math.nan}
    az = w["az_fps2"][last]
    stick = w["pitch_stick"][last]
    daz = az - az.mean() if len(az) else az
    ds = stick - stick.mean() if len(stick) else stick
    slope = float((ds * daz).sum() / (ds * ds).sum()) if len(ds) and (ds * ds).sum() > 0 else math.nan
    k, s1, s2 = rec.az_sums
    flight = ({"mean": float(rec.az_ref + s1 / k), "std": math.sqrt(max(s2 / k - (s1 / k) ** 2, 0.0)),
               "min": rec.az_min, "max": rec.az_max} if k else _stats(az))
    a = {"flight": flight, "formation_window": _stats(az), "az_per_stick_fps2": slope,
         "qbar_psf_mean_window": float(w["qbar_psf"][last].mean()) if last.any() else math.nan}
    cues = []
    for i, cfg in enumerate(rec.configs):
        d = dict(zip(METRIC_NAMES, rec.metrics[i].tolist()))
        kk = max(d["n"], 1.0)
        mx, my = d["sum_x"] / kk, d["sum_y"] / kk
        sxx = d["sum_xx"] / kk - mx * mx
        syy = d["sum_yy"] / kk - my * my
        sxy = d["sum_xy"] / kk - mx * my
        corr = float(sxy / math.sqrt(sxx * syy)) if sxx > 0 and syy > 0 else math.nan
        cues.append({
            "config": cfg.name,
            "corr_az": corr,
            "az_correlation": corr,  # the earlier release's key for corr_az, kept for scripts that read it
            "gain_az_scaled": float(cfg.heave.sc1 * sxy / sxx) if sxx > 0 else math.nan,  # flightsim.fidelity.metrics
            "limit_time_frac": float(rec.limit_frames[i] / max(n, 1)),
            "max_abs_theta_cmd_deg": float(d["max_abs_theta_cmd_deg"]),
            "fault_frames": int(d["frames_fault"]),
            "held_frames": int(rec.held_frames[i]),
        })
    return {"frames": n, "duration_s": float(n * dt), "stopped": rec.stopped,
            "formation": form, "az_fps2": a, "cueing": cues}
