"""Gain schedule on dynamic pressure (thesis Section 5.5.2, Fig. 5.27; listing ADAPT).

Two anchors (q_lo, g_lo), (q_hi, g_hi), q_lo < q_hi. The rule the core runs
(docs/cueing-frame-spec.md, step 7):

    g(q) = (g_hi - g_lo)/(q_hi - q_lo) q + a g_lo - b g_hi,   a = q_hi/(q_hi - q_lo), b = q_lo/(q_hi - q_lo)

for q < q_hi: linear through both anchors, and *continued below q_lo* (the
listing has no floor there); g(q) = g(q_hi) = g_hi above q_hi ("the feedback
gain remains constant at 0.6 to ensure the feedback gain does not become too
low or negative"); at exactly q_hi the core keeps the gain it had (a listing
quirk, equal to g_hi once the schedule has run above it). With
``listing_constants`` a and b are rounded to three decimals as the listing prints
them (1.484, 0.484 for 134/411 psf), which moves the line by up to
0.0005 (g_lo + g_hi).

The schedule is written as the ``[schedule]`` table of a configuration file,
which ``--config`` reads (``cueing.presets.load_config``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from flightsim.errors import FlightsimError

GAINS = ("kp", "sc2")  # AF: KP (KP_LO, KP_HI); CW: AZSCALE (AZSC_200, AZSC_500)
LISTING_DECIMALS = 3


@dataclasses.dataclass(frozen=True)
class Schedule:
    """Two anchors of ``gain`` ("kp" or "sc2") on q-bar (psf)."""

    qbar_lo_psf: float
    gain_lo: float
    qbar_hi_psf: float
    gain_hi: float
    gain: str = "kp"
    listing_constants: bool = True

    def __post_init__(self):
        if self.gain not in GAINS:
            raise FlightsimError(f"--gain {self.gain!r}: choose kp (acceleration feedback) or sc2 (classical washout)")
        for name in ("qbar_lo_psf", "gain_lo", "qbar_hi_psf", "gain_hi"):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise FlightsimError(f"--anchor: {name} must be finite, got {v!r}")
        if self.qbar_lo_psf < 0.0:
            raise FlightsimError(f"--anchor: dynamic pressure must be >= 0 psf, got {self.qbar_lo_psf:g}")
        if not self.qbar_hi_psf > self.qbar_lo_psf:
            raise FlightsimError(f"--anchor: the two anchors need different dynamic pressures "
                                 f"(got {self.qbar_lo_psf:g} and {self.qbar_hi_psf:g} psf)")
        if self.gain_lo < 0.0 or self.gain_hi < 0.0:
            raise FlightsimError(f"--anchor: gains must be >= 0 (got {self.gain_lo:g}, {self.gain_hi:g})")

    def coefficients(self) -> tuple[float, float]:
        """(a, b) of the intercept a g_lo - b g_hi, rounded as the listing prints them if asked."""
        den = self.qbar_hi_psf - self.qbar_lo_psf
        a, b = self.qbar_hi_psf / den, self.qbar_lo_psf / den
        if self.listing_constants:
            a, b = round(a, LISTING_DECIMALS), round(b, LISTING_DECIMALS)
        return a, b

    def __call__(self, qbar_psf):
        """Gain at q-bar: the line below q_hi (continued below q_lo), held at q_hi's value above."""
        a, b = self.coefficients()
        q = np.minimum(np.asarray(qbar_psf, float), self.qbar_hi_psf)
        slope = (self.gain_hi - self.gain_lo) / (self.qbar_hi_psf - self.qbar_lo_psf)
        g = slope * q + a * self.gain_lo - b * self.gain_hi
        return float(g) if g.ndim == 0 else g

    def zero_crossing_psf(self) -> float | None:
        """The q-bar below q_lo where the continued line reaches gain 0 (a rising schedule), else None."""
        if self.gain_hi <= self.gain_lo:
            return None
        a, b = self.coefficients()
        slope = (self.gain_hi - self.gain_lo) / (self.qbar_hi_psf - self.qbar_lo_psf)
        q0 = -(a * self.gain_lo - b * self.gain_hi) / slope
        return q0 if q0 >= 0.0 else None

    def mapping(self) -> dict:
        """The ``[schedule]`` table of a configuration (cueing.config.ScheduleConfig field names)."""
        return {"enabled": True, "qbar_lo_psf": self.qbar_lo_psf, "qbar_hi_psf": self.qbar_hi_psf,
                f"{self.gain}_lo": self.gain_lo, f"{self.gain}_hi": self.gain_hi,
                "listing_constants": self.listing_constants}

    def toml(self, base: str | None = None) -> str:
        """A configuration file holding this schedule (on top of preset ``base`` if given)."""
        import tomli_w

        what = "KP (acceleration feedback)" if self.gain == "kp" else "Sc2 (classical washout)"
        head = [f"# Gain schedule of {what} on qbar, written by `flightsim schedule` (thesis Sec. 5.5.2).",
                f"# Linear between {self.qbar_lo_psf:g} and {self.qbar_hi_psf:g} psf, held above, "
                "continued below (no floor)."]
        data = {"schedule": self.mapping()}
        if base is not None:
            data = {"base": base, **data}
        return "\n".join(head) + "\n" + tomli_w.dumps(data)


def parse_anchor(text: str, design_gain: str = "p") -> tuple[float, float]:
    """``QBAR:GAIN``; GAIN a number or a ``flightsim design --json`` file (its configuration-units kp)."""
    q, sep, g = text.partition(":")
    if not sep or not q.strip() or not g.strip():
        raise FlightsimError(f"--anchor {text!r}: write QBAR_PSF:GAIN, e.g. 134:2.5 (GAIN may be a design .json)")
    try:
        qbar = float(q)
    except ValueError:
        raise FlightsimError(f"--anchor {text!r}: {q!r} is not a number (psf)") from None
    g = g.strip()
    try:
        return qbar, float(g)
    except ValueError:
        pass
    path = Path(g)
    if path.suffix.lower() != ".json":
        raise FlightsimError(f"--anchor {text!r}: {g!r} is neither a number nor a design .json file")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FlightsimError(f"--anchor {text!r}: cannot read {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise FlightsimError(f"--anchor {text!r}: {path} is not JSON ({exc})") from None
    key = "kp_p" if design_gain == "p" else "kp_pi"
    try:
        value = data["config_gains"][key]
    except (KeyError, TypeError):
        raise FlightsimError(f"--anchor {text!r}: {path} has no config_gains.{key} "
                             "(write it with flightsim design --json)") from None
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise FlightsimError(f"--anchor {text!r}: {path}: config_gains.{key} is not a number")
    return qbar, float(value)


def plot(sch: Schedule, file, qbar_max_psf: float | None = None) -> None:
    """Gain against q-bar with the anchors (Fig. 5.27)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    q_end = qbar_max_psf or 1.5 * sch.qbar_hi_psf
    q = np.linspace(0.0, q_end, 600)
    g = sch(q)
    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    below = q < sch.qbar_lo_psf
    ax.plot(q[~below], g[~below], "k-", lw=1.4, label="schedule")
    ax.plot(q[below], g[below], "k--", lw=1.0, label=f"below {sch.qbar_lo_psf:g} psf: line continued (no floor)")
    ax.plot([sch.qbar_lo_psf, sch.qbar_hi_psf], [sch.gain_lo, sch.gain_hi], "ko", mfc="white", ms=6,
            label="anchors")
    name = "K_P" if sch.gain == "kp" else "Sc2"
    for qa, ga in ((sch.qbar_lo_psf, sch.gain_lo), (sch.qbar_hi_psf, sch.gain_hi)):
        ax.annotate(f"{ga:.3g} at {qa:g} psf", (qa, ga), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_xlabel("dynamic pressure q̄ (lb/ft²)")
    ax.set_ylabel(f"feedback gain {name}" if sch.gain == "kp" else "scaling Sc2")
    ax.set_title(f"gain schedule (Fig. 5.27): {name} held above {sch.qbar_hi_psf:g} psf", fontsize=10)
    ax.set_xlim(0.0, q_end)
    ax.set_ylim(bottom=min(0.0, float(np.min(g))))
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110, format="png")
    plt.close(fig)
