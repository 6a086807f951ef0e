"""validation.csv: how each metric ranks the thesis presets against the pilot's ratings.

For each flight condition, each of the pilot's seven attributes (Tables 5.7 and 5.9: overall and
the six of ``flightsim/data/thesis_ratings.toml``) and each numeric metric of the sweep, the
Spearman rank correlation rho of the metric with the rating over the rated presets flown at their
own condition (fc1/* on fc1, fc2/* on fc2), with n and a bootstrap 90 % interval. A preset flown on
several sources of its condition (the ``validation`` sweep: fc1 and fc2 at seeds 1, 2, 3) enters
once, with its metric averaged over them: n is the number of configurations (10 at FC I, 12 at
FC II), never of flights.

Sign: rho > 0 means the metric agrees with the pilot. The ratings run from 1 (best) to 5, except
amplitude, which runs from 1 "no motion experienced" to 5 "at least twice that expected" (thesis
Fig. 5.1): for the six others the metric enters as its *badness* (``flightsim.fidelity.report.badness``:
larger = worse by the direction fixed in ``flightsim.fidelity.report.BETTER``, before any rating was looked
at), so rho > 0 is "worse by the metric, worse by the pilot"; for amplitude it enters as its value,
so rho > 0 is "larger metric, more motion felt".

rho is ``scipy.stats.spearmanr`` (ties, which the ratings are full of, take average ranks). The
interval is the percentile interval of rho over ``N_BOOT`` resamples of the configurations (with
replacement, numpy's seeded generator, the same resamples for every metric and attribute of a
condition). Not ``scipy.stats.bootstrap``: with ten configurations rated 1 to 3 many resamples have
a constant rating or metric, where rho is undefined; scipy's bootstrap then returns a nan interval
(and its default BCa needs a jackknife that degenerates the same way), while here those resamples are
dropped and counted (``n_boot``). rho of every resample is the Pearson correlation of its average
ranks (``scipy.stats.rankdata``), which is spearmanr's definition, vectorised over the resamples.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

VALIDATION = "validation.csv"
ATTRIBUTES = ("overall", "smoothness", "sense", "amplitude", "phase_lag", "discomfort", "disorientation")
MAGNITUDE_ATTRIBUTES = ("amplitude",)
"""Attributes rated as a size (1 = no motion), not a quality (1 = best): the metric enters as its value."""
COLUMNS = ("condition", "attribute", "metric", "orientation", "n", "n_sources", "rho", "ci_lo", "ci_hi", "p_value",
           "n_boot", "note")
N_BOOT = 4000
CI_LEVEL = 0.90
BOOT_SEED = 20260101
ONE_APART = "one configuration apart from the rest: rho takes a few values, the interval is not informative"


def own_condition(preset: str) -> str:
    """The flight condition a thesis preset was rated at, as results.csv names it (fc1/af1-1: I)."""
    from maneuvers import histories

    prefix = preset.split("/")[0]
    return histories.HISTORIES.get(prefix, {}).get("flight_condition", prefix)


def _rated_means(rows: list[dict[str, str]], metrics) -> dict[str, dict[str, dict]]:
    """condition -> preset -> {"ratings": {attribute: r}, "values": {metric: mean over its sources}, "n": sources}:
    the ok rows of rated presets on their own condition."""
    from flightsim.fidelity.report import number

    acc: dict[str, dict[str, dict]] = {}
    for r in rows:
        preset, cond = r.get("preset", ""), r.get("condition", "")
        if r.get("status") != "ok" or not r.get("pilot_overall") or own_condition(preset) != cond:
            continue
        e = acc.setdefault(cond, {}).setdefault(preset, {"ratings": {}, "values": {m: [] for m in metrics}})
        e["ratings"] = {a: float(r[f"pilot_{a}"]) for a in ATTRIBUTES if r.get(f"pilot_{a}", "") != ""}
        for m in metrics:
            e["values"][m].append(number(r.get(m, "")))
    for by_preset in acc.values():
        for e in by_preset.values():
            e["n"] = len(next(iter(e["values"].values()))) if e["values"] else 0
            e["values"] = {m: float(np.mean(v)) if v and not any(math.isnan(x) for x in v) else math.nan
                           for m, v in e["values"].items()}
    return acc


def rank_correlation(x, y, idx: np.ndarray, level: float = CI_LEVEL) -> dict:
    """Spearman rho of x with y (spearmanr), its p-value, and the percentile interval at ``level`` over the
    resamples ``idx`` ((B, n) indices of x and y); resamples where x or y is constant are dropped."""
    from scipy.stats import rankdata, spearmanr

    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    out = {"rho": math.nan, "p_value": math.nan, "ci_lo": math.nan, "ci_hi": math.nan, "n_boot": 0, "note": ""}
    if len(set(y.tolist())) < 2:
        out["note"] = "every configuration rated the same"
        return out
    if len(x) < 3:
        out["note"] = "fewer than 3 configurations"
        return out
    if len(set(x.tolist())) < 2:
        out["note"] = "the metric is the same for every configuration"
        return out
    res = spearmanr(x, y)
    out["rho"], out["p_value"] = float(res.statistic), float(res.pvalue)
    if any(min(np.unique(v, return_counts=True)[1]) == 1 and len(set(v.tolist())) == 2 for v in (x, y)):
        out["note"] = ONE_APART
    xs, ys = x[idx], y[idx]
    ok = (xs.max(axis=1) != xs.min(axis=1)) & (ys.max(axis=1) != ys.min(axis=1))
    rx, ry = rankdata(xs[ok], axis=1), rankdata(ys[ok], axis=1)
    rx -= rx.mean(axis=1, keepdims=True)
    ry -= ry.mean(axis=1, keepdims=True)
    rho = np.einsum("ij,ij->i", rx, ry) / np.sqrt(np.einsum("ij,ij->i", rx, rx) * np.einsum("ij,ij->i", ry, ry))
    out["n_boot"] = int(ok.sum())
    if out["n_boot"]:
        tail = 100.0 * (1.0 - level) / 2.0
        out["ci_lo"], out["ci_hi"] = (float(v) for v in np.percentile(rho, [tail, 100.0 - tail]))
    return out


def validate(rows: list[dict[str, str]], metrics) -> list[dict]:
    """The rows of validation.csv (``COLUMNS``) for the results rows ``rows``: condition x attribute x metric."""
    from flightsim.fidelity.report import badness
    from flightsim.design.tune import NUMERIC_METRICS

    metrics = [m for m in metrics if m in NUMERIC_METRICS or m == "fidelity"]
    out = []
    for cond, by_preset in sorted(_rated_means(rows, metrics).items()):
        presets = sorted(by_preset)
        n = len(presets)
        idx = np.random.default_rng(BOOT_SEED).integers(0, n, size=(N_BOOT, n))
        sources = sorted({by_preset[p]["n"] for p in presets})
        for attr in ATTRIBUTES:
            if any(attr not in by_preset[p]["ratings"] for p in presets):
                continue
            y = [by_preset[p]["ratings"][attr] for p in presets]
            magnitude = attr in MAGNITUDE_ATTRIBUTES
            for m in metrics:
                v = [by_preset[p]["values"][m] for p in presets]
                x = v if magnitude else [badness(m, a) for a in v]
                keep = [i for i, a in enumerate(x) if not math.isnan(a)]
                res = rank_correlation([x[i] for i in keep], [y[i] for i in keep],
                                       idx if len(keep) == n else
                                       np.random.default_rng(BOOT_SEED).integers(0, len(keep), (N_BOOT, len(keep))))
                out.append({"condition": cond, "attribute": attr, "metric": m,
                            "orientation": "value" if magnitude else "badness", "n": len(keep),
                            "n_sources": "/".join(map(str, sources)), **res})
    return out


def _fmt(v) -> str:
    return "" if isinstance(v, float) and math.isnan(v) else (f"{v:.4f}" if isinstance(v, float) else str(v))


def write_validation(out: Path, metrics) -> Path:
    """``out/validation.csv`` from ``out/results.csv`` (atomically); returns its path."""
    from flightsim.fidelity.report import read_rows
    from maneuvers.atomic import AtomicFile

    _, rows = read_rows(out / "results.csv")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in validate(rows, metrics):
        w.writerow([_fmt(r[c]) for c in COLUMNS])
    path = out / VALIDATION
    with AtomicFile(path) as f:
        f.write(buf.getvalue().encode("utf-8"))
    return path
