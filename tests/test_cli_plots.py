"""Issue 19, item 6: the flight's formation axis keeps its labels apart; the OMCT's gain axes are labelled
once per 1-2-5 step with the units of their ratio."""

from __future__ import annotations

import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

def _label_gaps_px(fig, axis) -> np.ndarray:
    """Vertical gaps between the drawn tick labels' boxes (negative: two labels overlap)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    lo, hi = axis.get_view_interval()
    boxes = sorted((t.label1.get_window_extent(renderer) for t in axis.get_major_ticks()
                    if t.label1.get_visible() and t.label1.get_text() and lo <= t.get_loc() <= hi),
                   key=lambda b: b.y0)
    return np.array([b.y0 - a.y1 for a, b in zip(boxes, boxes[1:])])


def test_the_symlog_formation_axis_spaces_its_labels():
    from flightsim.fly.plots import _symlog_ticks

    fig, ax = plt.subplots(figsize=(11, 4), dpi=110)
    t = np.linspace(0.0, 40.0, 400)
    ax.plot(t, 1900.0 * np.exp(-t / 8.0) - 5.0)
    ax.plot(t, -1800.0 * np.exp(-t / 10.0))
    ax.set_yscale("symlog", linthresh=50.0)
    assert _label_gaps_px(fig, ax.yaxis).min() < 0.0  # matplotlib's own: 0 and +-10^1 overlap
    _symlog_ticks(ax, 50.0, 1900.0)
    assert _label_gaps_px(fig, ax.yaxis).min() > 2.0
    labels = [t.label1.get_text() for t in ax.yaxis.get_major_ticks() if t.label1.get_text()]
    assert {"0", "50", "-50", "1,000", "-1,000"} <= set(labels)
    plt.close(fig)


def test_omct_gain_axes_label_1_2_5_steps_and_name_their_units():
    from flightsim.fidelity.omct import TESTS, bode_plot

    w = [10.0 ** (k / 5.0) for k in range(-5, 7)]
    rows = [{"test": "roll", "omega_rad_s": x, "gain": 0.015 * x ** 0.6, "phase_deg": 80.0 - 10.0 * math.log(x),
             "limited": False} for x in w]
    captured = {}
    orig = plt.close

    def keep(fig):
        captured["fig"] = fig

    plt.close = keep
    try:
        bode_plot(rows, io.BytesIO())
    finally:
        plt.close = orig
    fig = captured["fig"]
    ax_g = fig.axes[0]
    labels = [t.label1.get_text() for t in ax_g.yaxis.get_major_ticks()
              if t.label1.get_text() and ax_g.get_ylim()[0] <= t.get_loc() <= ax_g.get_ylim()[1]]
    values = sorted(float(v) for v in labels)
    mantissas = {round(v / 10.0 ** math.floor(math.log10(v)), 6) for v in values}
    assert 2 <= len(values) <= 6 and mantissas <= {1.0, 2.0, 5.0}
    assert not [t for t in ax_g.yaxis.get_minor_ticks() if t.label1.get_text()]
    roll = next(t for t in TESTS if t.name == "roll")
    assert ax_g.get_ylabel() == f"gain: {roll.gain_label}" and "deg per deg" in roll.gain_label
    orig(fig)
