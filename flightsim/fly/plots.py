"""The flight's figures (matplotlib, PNG, written atomically):

- ``az.png``: the pilot-station a_z the task produced (thesis Figs. 5.2/5.3),
  with the pitch stick beneath it;
- ``cueing.png``: aircraft against simulator and commanded against measured
  (Figs. 5.4 and 5.6), through ``flightsim.fidelity.plots.comparison_plot``;
- ``formation.png``: the rendezvous seen from the side (height against
  along-track distance, both from the formation point) and the three formation
  errors over time;
- ``cab.png``: the cab's pitch and roll, commanded (θ_cmd, φ_cmd) and measured
  (the potentiometers), per configuration, against the plant's travel stops:
  where a configuration rests on a stop, its cue is gone.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from flightsim.fly.loop import FlightRecord  # noqa: E402
from flightsim.fidelity.plots import PlotTraces, comparison_plot  # noqa: E402
from maneuvers.atomic import AtomicFile  # noqa: E402


def _save(fig, path: Path) -> Path:
    try:
        with AtomicFile(path) as f:
            fig.savefig(f.file, dpi=110, format="png")
    finally:
        plt.close(fig)
    return path


def az_plot(rec: FlightRecord, path: Path, title: str) -> Path:
    ps, pc = rec.topic("/aircraft/pilot_station"), rec.topic("/pilot/controls")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    a1.plot(ps["t_s"], ps["az_fps2"], color="k", lw=0.9)
    a1.set_ylabel("pilot-station $a_z$ (ft/s$^2$, z down)")
    a1.set_title("Aircraft $a_z$ during the task (thesis Figs. 5.2/5.3)")
    a2.plot(pc["t_s"], pc["pitch_stick"], color="C0", lw=0.8, label="pitch stick (aft -)")
    a2.plot(pc["t_s"], pc["throttle"], color="C2", lw=0.8, label="throttle")
    a2.set_xlabel("time (s)")
    a2.set_ylabel("controls (stick -1..1,\nthrottle 0..1)")
    a2.legend(fontsize=8, loc="upper right")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def _symlog_ticks(ax, linthresh: float, largest: float) -> None:
    """Ticks of a symlog axis labelled plainly: 0, +-linthresh, then +-10^k from 4 linthresh to ``largest``
    (matplotlib's own put 0 and +-10 within a few points of each other inside the linear band)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter

    k0 = math.ceil(math.log10(4.0 * linthresh))
    decades = [10.0 ** k for k in range(k0, max(k0, math.ceil(math.log10(max(largest, 1.0)))) + 1)]
    ticks = [0.0, linthresh, *decades]
    ax.yaxis.set_major_locator(FixedLocator(sorted({-v for v in ticks if v} | set(ticks))))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
    minor = [m * 10.0 ** k for k in range(k0 - 1, k0 + len(decades)) for m in range(2, 10)
             if linthresh < m * 10.0 ** k < 10.0 ** (k0 + len(decades) - 1)]
    ax.yaxis.set_minor_locator(FixedLocator(sorted([-v for v in minor] + minor)))


def formation_plot(rec: FlightRecord, path: Path, title: str, capture_ft: float) -> Path:
    fe = rec.topic("/formation/error")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 8), constrained_layout=True)
    a1.plot(fe["dx_ft"], -fe["dz_ft"], color="C0", lw=1.0, label="receiver")
    a1.plot([0.0], [0.0], "k+", ms=14, mew=2, label="formation point")
    a1.plot([fe["dx_ft"][0]], [-fe["dz_ft"][0]], "o", color="C0", label="start")
    a1.set_xlabel("along track from the formation point (ft, ahead +)")
    a1.set_ylabel("height above the formation point (ft)")
    a1.set_title("Rendezvous, side view")
    a1.legend(fontsize=8)
    for c, lab in (("dx_ft", "dx (ahead +)"), ("dy_ft", "dy (right +)"), ("dz_ft", "dz (below +)")):
        a2.plot(fe["t_s"], fe[c], lw=0.9, label=lab)
    a2.axhspan(-capture_ft, capture_ft, color="0.9", zorder=0, label=f"within {capture_ft:g} ft")
    linthresh = max(capture_ft, 1.0)
    a2.set_yscale("symlog", linthresh=linthresh)
    _symlog_ticks(a2, linthresh, max(float(np.max(np.abs(fe[c]))) for c in ("dx_ft", "dy_ft", "dz_ft")))
    a2.set_xlabel("time (s)")
    a2.set_ylabel("formation error (ft)")
    a2.set_title("Formation error")
    a2.legend(fontsize=8, loc="upper right", ncol=4)
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def cueing_plot(rec: FlightRecord, path: Path, title: str) -> Path:
    ps = rec.topic("/aircraft/pilot_station")
    traces = PlotTraces(len(ps["t_s"]), len(rec.configs))
    traces.add([{**ps, **rec.topic("/cueing/internal", i)} for i in range(len(rec.configs))])
    with AtomicFile(path) as f:
        comparison_plot(traces, [c.heave.sc1 for c in rec.configs], [c.name for c in rec.configs], f.file, title=title)
    return path


def cab_plot(rec: FlightRecord, path: Path, title: str) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True, constrained_layout=True)
    plant = rec.configs[0].plant         # configurations flown together share one plant model
    for a, (cmd, meas, lo, hi, name) in zip(axes, (
            ("theta_cmd_deg", "theta_meas_deg", plant.pitch_min_deg, plant.pitch_max_deg, "pitch θ"),
            ("phi_cmd_deg", "phi_meas_deg", plant.roll_min_deg, plant.roll_max_deg, "roll φ"))):
        for i, cfg in enumerate(rec.configs):
            c, f = rec.topic("/cueing/command", i), rec.topic("/plant/feedback", i)
            a.plot(c["t_s"], c[cmd], color=f"C{i}", lw=0.8, ls="--", label=f"commanded ({cfg.name})")
            a.plot(f["t_s"], f[meas], color=f"C{i}", lw=1.1, label=f"measured ({cfg.name})")
        for stop in (lo, hi):
            a.axhline(stop, color="k", lw=1.2)
        a.axhspan(hi, max(hi, a.get_ylim()[1]), color="0.85", zorder=0)
        a.axhspan(min(lo, a.get_ylim()[0]), lo, color="0.85", zorder=0, label=f"beyond the stops ({lo:g}, +{hi:g} deg)")
        a.set_ylabel(f"cab {name} (deg)")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="upper right", ncol=3)
    axes[0].set_title("Cab attitude: commanded and measured, against the travel stops")
    axes[1].set_xlabel("time (s)")
    fig.suptitle(title)
    return _save(fig, path)


def flight_plots(rec: FlightRecord, folder: Path, title: str, capture_ft: float) -> list[Path]:
    """All four figures into ``folder`` (which must exist); returns their paths."""
    return [az_plot(rec, folder / "az.png", title), cueing_plot(rec, folder / "cueing.png", title),
            formation_plot(rec, folder / "formation.png", title, capture_ft), cab_plot(rec, folder / "cab.png", title)]
