"""The thesis's two time-history comparisons, drawn with matplotlib.

Top (Fig. 5.4 style): aircraft a_z against the simulator's scaled-up measured
acceleration a_sensed = g Sc1 a_accelLF, both as increments from 1 g, ft/s^2,
down positive. Bottom (Fig. 5.6 style): the algorithm's commanded a_zHF
against twice the measured cab acceleration g a_accelLF (the thesis doubles it
because the measurement is two to four times smaller).

A replay streams, so :class:`PlotTraces` keeps only the plotted columns, and
past ``PLOT_FULL_FRAMES`` frames only each bucket's minimum and maximum (the
envelope a screen shows anyway: no peak is lost). matplotlib is imported by
:func:`comparison_plot` alone (0.3 s).
"""

from __future__ import annotations

import math

import numpy as np

from cueing.constants import G_FPS2

PLOT_FULL_FRAMES = 100_000
"""Runs up to this many frames are plotted point for point (about 28 minutes at 60 Hz)."""
PLOT_BUCKETS = 20_000
"""Longer runs: this many buckets, each drawn as its minimum and maximum."""


class _Envelope:
    """One series decimated on the fly: every frame, or (t, y) of each bucket's min and max in time order."""

    def __init__(self, bucket: int):
        self.bucket = bucket
        self.t: list[np.ndarray] = []
        self.y: list[np.ndarray] = []
        self._carry_t = np.zeros(0)
        self._carry_y = np.zeros(0)

    def add(self, t: np.ndarray, y: np.ndarray) -> None:
        if self.bucket == 1:
            self.t.append(np.array(t))
            self.y.append(np.array(y))
            return
        t = np.concatenate((self._carry_t, t))
        y = np.concatenate((self._carry_y, y))
        whole = (len(y) // self.bucket) * self.bucket
        self._carry_t, self._carry_y = t[whole:], y[whole:]
        self._reduce(t[:whole], y[:whole])

    def _reduce(self, t: np.ndarray, y: np.ndarray) -> None:
        if not len(y):
            return
        b = min(self.bucket, len(y))
        yy = y[: len(y) // b * b].reshape(-1, b)
        base = np.arange(yy.shape[0]) * b
        lo, hi = base + yy.argmin(axis=1), base + yy.argmax(axis=1)
        idx = np.stack((np.minimum(lo, hi), np.maximum(lo, hi)), axis=1).ravel()
        self.t.append(t[idx])
        self.y.append(y[idx])

    def series(self) -> tuple[np.ndarray, np.ndarray]:
        if self.bucket > 1 and len(self._carry_y):
            self._reduce(self._carry_t, self._carry_y)
            self._carry_t = self._carry_y = np.zeros(0)
        return np.concatenate(self.t or [np.zeros(0)]), np.concatenate(self.y or [np.zeros(0)])


class PlotTraces:
    """The plotted series of ``n_configs`` runs of ``n_frames`` frames, fed chunk by chunk with
    :meth:`add` (one ``{column: array}`` per configuration, as :class:`flightsim.replay.Replay` returns)."""

    def __init__(self, n_frames: int, n_configs: int):
        bucket = 1 if n_frames <= PLOT_FULL_FRAMES else math.ceil(n_frames / PLOT_BUCKETS)
        self.aircraft = _Envelope(bucket)
        self.sensed = [_Envelope(bucket) for _ in range(n_configs)]  # accel_filt_g
        self.commanded = [_Envelope(bucket) for _ in range(n_configs)]  # azhf_fps2

    def add(self, results: list[dict[str, np.ndarray]]) -> None:
        t = results[0]["t_s"]
        self.aircraft.add(t, results[0]["az_fps2"] + G_FPS2)
        for cols, s, c in zip(results, self.sensed, self.commanded):
            s.add(t, cols["accel_filt_g"])
            c.add(t, cols["azhf_fps2"])


def comparison_plot(traces: PlotTraces, sc1: list[float], names: list[str], file, title: str = "") -> None:
    """Draw the two-panel comparison of every run in ``traces`` into ``file`` (a path or binary file), PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7), sharex=True, constrained_layout=True)
    ax1.plot(*traces.aircraft.series(), color="k", lw=1.0, label="aircraft $a_z$ + g")
    single = len(names) == 1
    for i, (name, s1, sensed, commanded) in enumerate(zip(names, sc1, traces.sensed, traces.commanded)):
        t, acc = sensed.series()
        ax1.plot(t, acc * G_FPS2 * s1, lw=0.9, color=f"C{i}", label=f"simulator $a_{{sensed}}$ ({name})")
        # one run: commanded blue, measured orange; several: one colour per run, measured dashed
        ax2.plot(*commanded.series(), lw=0.9, color=f"C{i}", label=f"commanded $a_{{zHF}}$ ({name})")
        ax2.plot(t, 2.0 * G_FPS2 * acc, lw=0.9, ls="-" if single else "--",
                 color="C1" if single else f"C{i}", label=f"2 x measured ({name})")
    ax1.set_ylabel("ft/s$^2$ (down +)")
    ax1.set_title("Aircraft / simulator acceleration (thesis Fig. 5.4)")
    ax2.set_title("Algorithm commanded / twice the measured acceleration (thesis Fig. 5.6)")
    ax2.set_ylabel("ft/s$^2$ (down +)")
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
    if title:
        fig.suptitle(title)
    try:
        fig.savefig(file, dpi=110, format="png")
    finally:
        plt.close(fig)
