"""report.html of a sweep: one self-contained page (plots embedded as data: URIs, no script, no network).

Every sweep's page has the ranking of its cases by the spec's ``rank`` metric under its
``constraints`` (default ``perceived_err_rms`` subject to ``limit_time_frac<=0.01``: a case that
breaks a constraint ranks after every case that meets them, :func:`ranked`) and, for a grid, a
heat map of each metric over the first two grid axes (mean over any further axes) per source and
configuration, or a line per metric over a one-axis grid. A sweep with the pilot's ratings (the
built-in ``thesis`` and ``validation`` sweeps) adds the ratings beside the metrics (Tables 5.7
and 5.9, ``flightsim/data/thesis_ratings.toml`` and the presets' overall ratings), the
validation tables of ``validation.csv`` (``flightsim.sweep.validation``: per condition, attribute
and metric, Spearman rho with its bootstrap 90 % interval), each preset's two time-history plots
(thesis Figs. 5.4 and 5.6, of the first flight of its condition), the presets where the ranking
and the pilot disagree most, and the check of the thesis's conclusions of Section 5.5.1 (AF1
matches aircraft/simulator better than CW, CW matches commanded/measured better).

matplotlib and scipy are imported inside the functions that use them.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import math
import tomllib
from functools import lru_cache
from importlib import resources
from pathlib import Path

RATING_ATTRIBUTES = ("smoothness", "sense", "amplitude", "phase_lag", "discomfort", "disorientation")
RATING_COLUMNS = ("pilot_overall",) + tuple(f"pilot_{a}" for a in RATING_ATTRIBUTES)
REGION_ORDER = {"low": 1.0, "medium": 2.0, "high": 3.0}  # the Sinacori/Schroeder fidelity regions, worst to best
HEAT_COLS = 3
HEAT_TICKS = 6
"""Tick labels per heat-map axis (at most; evenly spaced over its grid values)."""
HEAT_FONT = {"tick": 10, "label": 11, "title": 12, "suptitle": 13}  # points, at the page's 96 dpi


@lru_cache(maxsize=1)
def _rating_table() -> dict[str, list[int]]:
    text = resources.files("flightsim").joinpath("data", "thesis_ratings.toml").read_text(encoding="utf-8")
    data = tomllib.loads(text)
    assert tuple(data["columns"]) == RATING_ATTRIBUTES, "thesis_ratings.toml columns"
    return data["ratings"]


def ratings(preset: str) -> dict[str, int | str]:
    """The pilot's ratings of a thesis preset: overall (the preset's) and the six attributes; "" where none."""
    from cueing.presets import preset_rating

    overall = preset_rating(preset)
    attrs = _rating_table().get(preset)
    out: dict[str, int | str] = {"pilot_overall": "" if overall is None else overall}
    out.update({f"pilot_{a}": "" if attrs is None else attrs[i] for i, a in enumerate(RATING_ATTRIBUTES)})
    return out


# ------------------------------------------------------------------------------------------ data


def read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def number(v: str) -> float:
    """A results.csv cell as a number: floats, the fidelity regions in order, else NaN."""
    if v in REGION_ORDER:
        return REGION_ORDER[v]
    try:
        return float(v)
    except ValueError:
        return math.nan


def badness(metric: str, v: float) -> float:
    """A number that grows as the metric gets worse: ``flightsim.design.tune.score``'s minimisation form (errors
    as they are, correlations negated, lags and phases by magnitude, gains as |ln g|), the fidelity region
    negated (high is best); nan stays nan."""
    if math.isnan(v):
        return math.nan
    if metric == "fidelity":
        return -v
    from flightsim.design.tune import score

    return float(score(metric, v))


def ranked(rows: list[dict[str, str]], metric: str, constraints=()) -> list[tuple[dict[str, str], bool]]:
    """``rows`` best first by ``metric`` under ``constraints`` (``flightsim.design.tune`` syntax, e.g.
    ``limit_time_frac<=0.01``), each with whether it meets them: every case that meets them ranks
    ahead of every case that does not (those by their total violation, then by the metric)."""
    import numpy as np

    from flightsim.design.tune import parse_constraint

    cons = [parse_constraint(c) for c in constraints]

    def key(r):
        viol = sum(float(c.violation(np.float64(number(r.get(c.metric, ""))))) for c in cons)
        b = badness(metric, number(r.get(metric, "")))
        return (viol > 0.0, viol, math.inf if math.isnan(b) else b)

    keyed = sorted(((key(r), r) for r in rows), key=lambda kr: kr[0])
    return [(r, not k[0]) for k, r in keyed]


def constraint_note(constraints) -> str:
    """The sentence that says what the ranking's constraints are and where they come from."""
    from flightsim.sweep.spec import RANK_CONSTRAINTS

    if not constraints:
        return "No constraint (the spec's <code>constraints = []</code>)."
    said = ", ".join(f"<code>{html.escape(c)}</code>" for c in constraints)
    origin = ("the default: a case at a clamp or stop beyond 1 % of its frames never ranks ahead of one within "
              "it; a spec's <code>constraints</code> replaces it" if tuple(constraints) == RANK_CONSTRAINTS
              else "the spec's <code>constraints</code>")
    return f"Subject to {said} ({origin}); a case that breaks a constraint ranks after every case that meets them."


def _fmt(v: str) -> str:
    x = number(v)
    if v in REGION_ORDER or math.isnan(x):
        return html.escape(v)
    if x != 0 and (abs(x) >= 1e4 or abs(x) < 1e-3):
        return f"{x:.3g}"
    return f"{x:.4g}"


def heat_ticks(n: int, most: int = HEAT_TICKS) -> list[int]:
    """Indices of at most ``most`` evenly spaced ticks over ``n`` grid values, both ends included."""
    import numpy as np

    return sorted({int(round(v)) for v in np.linspace(0, n - 1, min(n, most))})


def tick_label(v) -> str:
    """A grid value as a tick label: numbers to 3 significant figures, other values as written."""
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _png(fig, dpi: int = 72) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _table(header: list[str], rows: list[list[str]], cls: str = "") -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


# ------------------------------------------------------------------------------------------ thesis


def spearman(rows: list[dict[str, str]], metric: str) -> tuple[float, float, int]:
    """Spearman's rho (and two-sided p) between a metric's badness and the overall rating, over rated rows."""
    from scipy.stats import spearmanr

    pairs = [(badness(metric, number(r[metric])), float(r["pilot_overall"])) for r in rows
             if r.get("pilot_overall") and not math.isnan(number(r.get(metric, "")))]
    if len(pairs) < 3 or len({p[0] for p in pairs}) < 2:
        return math.nan, math.nan, len(pairs)
    res = spearmanr([p[0] for p in pairs], [p[1] for p in pairs])
    return float(res.statistic), float(res.pvalue), len(pairs)


def _ranks(values: list[float]) -> list[float]:
    from scipy.stats import rankdata

    return list(rankdata(values, method="average"))


def disagreements(rows: list[dict[str, str]], metric: str = "perceived_err_rms",
                  n: int = 3) -> list[tuple[dict[str, str], float, float]]:
    """Per condition, the presets whose objective rank (by ``metric``) is furthest from the pilot's (ties averaged)."""
    out = []
    for cond in sorted({r["condition"] for r in rows}):
        group = [r for r in rows if r["condition"] == cond and r.get("pilot_overall")
                 and not math.isnan(number(r[metric]))]
        if len(group) < 2:
            continue
        obj = _ranks([badness(metric, number(r[metric])) for r in group])
        pil = _ranks([float(r["pilot_overall"]) for r in group])
        scored = sorted(zip(group, obj, pil), key=lambda x: -abs(x[1] - x[2]))
        out += [s for s in scored[:n] if abs(s[1] - s[2]) >= 1.0]
    return out


def conclusion_checks(rows: list[dict[str, str]]) -> list[dict]:
    """Section 5.5.1's two conclusions, per condition and over both: means and the share of AF1-CW pairs that agree."""
    checks = []
    claims = (("corr_az", "AF1", "CW", "AF1 matches the aircraft/simulator acceleration better than CW "
               "(correlation of aircraft a_z with the cab's a_z, higher is better)"),
              ("corr_cmd_meas", "CW", "AF1", "CW matches commanded/measured acceleration better than AF1 "
               "(correlation of commanded a_zHF with the measured low-passed accelerometer, higher is better)"))
    conditions = sorted({r["condition"] for r in rows})
    for metric, better, worse, text in claims:
        for cond in conditions + ["both"]:
            sel = [r for r in rows if cond == "both" or r["condition"] == cond]
            a = [number(r[metric]) for r in sel if r["algorithm"] == better and not math.isnan(number(r[metric]))]
            b = [number(r[metric]) for r in sel if r["algorithm"] == worse and not math.isnan(number(r[metric]))]
            if not a or not b:
                continue
            if cond == "both":
                pairs = [(x, y) for c in conditions
                         for x in [number(r[metric]) for r in rows if r["condition"] == c and r["algorithm"] == better]
                         for y in [number(r[metric]) for r in rows if r["condition"] == c and r["algorithm"] == worse]]
            else:
                pairs = [(x, y) for x in a for y in b]
            share = sum(x > y for x, y in pairs) / len(pairs)
            ma, mb = sum(a) / len(a), sum(b) / len(b)
            checks.append({"claim": text, "condition": cond, "metric": metric, "better": better, "worse": worse,
                           "mean_better": ma, "mean_worse": mb, "pair_share": share,
                           "holds": ma > mb and share > 0.5})
    return checks


def _span(whole, *runs) -> tuple[float, float]:
    """The y range of ``whole`` (or None) entirely and of ``runs`` but their outer 0.5 % (one wild run does
    not flatten the others)."""
    import numpy as np

    lo = min([float(np.nanpercentile(r, 0.5)) for r in runs] + ([float(np.nanmin(whole))] if whole is not None else []))
    hi = max([float(np.nanpercentile(r, 99.5)) for r in runs] + ([float(np.nanmax(whole))] if whole is not None else []))
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    return lo - pad, hi + pad


def time_history_pngs(t, series: dict, titles: list[str]) -> list[str]:
    """Each run's two time-history plots (thesis Figs. 5.4 and 5.6 style) as PNG data: URIs.

    ``series``: "aircraft" (frames,) and "sensed", "commanded", "measured2"
    (runs, frames), ft/s^2. All runs share the axes' ranges (so they compare
    at a glance), which lets the axes, labels and legends be drawn once: each
    run only redraws its lines on a copy of that background (text rendering is
    most of a figure's cost). ``titles`` label the runs in the top panel.
    """
    import io

    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 4.6), sharex=True)
    fig.subplots_adjust(left=0.075, right=0.99, top=0.9, bottom=0.1, hspace=0.38)
    ax1.plot(t, series["aircraft"], color="k", lw=0.8, label="aircraft a_z + g")
    sensed = ax1.plot(t, series["sensed"][0], color="C0", lw=0.8, label="simulator a_sensed = g Sc1 a_accelLF")[0]
    commanded = ax2.plot(t, series["commanded"][0], color="C0", lw=0.8, label="commanded a_zHF")[0]
    measured = ax2.plot(t, series["measured2"][0], color="C1", lw=0.8, label="2 x measured")[0]
    ax1.set_ylim(*_span(series["aircraft"], series["sensed"]))
    ax2.set_ylim(*_span(None, series["commanded"], series["measured2"]))
    ax1.set_xlim(t[0], t[-1])
    ax1.set_title("aircraft / simulator acceleration (Fig. 5.4 style)", fontsize=9, loc="left")
    ax2.set_title("commanded / twice the measured acceleration (Fig. 5.6 style)", fontsize=9, loc="left")
    for ax in (ax1, ax2):
        ax.set_ylabel("ft/s² (down +)", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, frameon=False,
                  borderaxespad=0.1)
        ax.tick_params(labelsize=7)
    ax2.set_xlabel("time (s)", fontsize=8)
    label = fig.text(0.5, 0.985, "", ha="center", va="top", fontsize=9)
    moving = (sensed, commanded, measured)
    for line in moving:
        line.set_visible(False)
    pngs = []
    try:
        fig.canvas.draw()
        background = fig.canvas.copy_from_bbox(fig.bbox)
        for line in moving:
            line.set_visible(True)
        for i, title in enumerate(titles):
            fig.canvas.restore_region(background)
            sensed.set_ydata(series["sensed"][i])
            commanded.set_ydata(series["commanded"][i])
            measured.set_ydata(series["measured2"][i])
            label.set_text(title)
            for artist in moving:
                artist.axes.draw_artist(artist)
            fig.draw_artist(label)
            rgb = np.asarray(fig.canvas.buffer_rgba())[:, :, :3]
            buf = io.BytesIO()
            Image.fromarray(rgb).save(buf, format="png", compress_level=1)  # fast; the page is local
            pngs.append("data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii"))
    finally:
        plt.close(fig)
    return pngs


def _mean_rows(rows: list[dict[str, str]], metrics: list[str]) -> list[dict[str, str]]:
    """One row per (condition, preset): each metric's mean over the sources of that condition (a thesis sweep
    on several flights per condition), the rest of the first row; ``n_sources`` the flights averaged."""
    import numpy as np

    groups: dict[tuple[str, str], list[dict[str, str]]] = {}
    for r in rows:
        groups.setdefault((r["condition"], r["preset"]), []).append(r)
    out = []
    for g in groups.values():
        m = dict(g[0])
        m["n_sources"] = str(len(g))
        if len(g) > 1:
            for k in metrics:
                vals = [number(r[k]) for r in g]
                if k == "fidelity":  # the worst region of its flights
                    m[k] = min((r[k] for r in g), key=lambda v: REGION_ORDER.get(v, 0.0))
                else:
                    m[k] = repr(float(np.mean(vals)))
        out.append(m)
    return out


def _validation_section(ok: list[dict[str, str]], metrics: list[str]) -> str:
    """validation.csv as tables: per condition, each metric's rho [90 % interval] for each attribute."""
    from flightsim.sweep.validation import ATTRIBUTES, BOOT_SEED, N_BOOT, ONE_APART, validate

    vrows = validate(ok, metrics)
    parts = ["<h2 id=\"validation\">Validation against the pilot's ratings (validation.csv)</h2>"
             "<p>Spearman rho of each metric with each of the pilot's attributes (Tables 5.7 and 5.9), per flight "
             "condition, over the rated presets flown at their own condition, each preset once (its metric "
             "averaged over the condition's flights); in brackets the bootstrap 90 % interval (percentile, "
             f"{N_BOOT} resamples of the configurations, seed {BOOT_SEED}). <b>rho &gt; 0 means the metric "
             "agrees with the pilot</b>: for every attribute but amplitude the metric's badness against the "
             "rating (1 = best), so a positive rho is &ldquo;worse by the metric, worse by the pilot&rdquo;; "
             "amplitude is rated from 1 &ldquo;no motion experienced&rdquo; to 5 &ldquo;at least twice that "
             "expected&rdquo;, so there the metric's value enters and a positive rho is &ldquo;larger metric, "
             "more motion felt&rdquo;. One pilot, ratings 1 to 3 with many ties, n = 10 and 12: |rho| of about "
             "0.6 is needed for p &lt; 0.05, and an interval that spans 0 is no evidence either way. "
             "<code>cue_defect_score</code> is the composite fixed a priori (docs/metrics.md); blank: "
             "undefined (every preset rated the same, or the metric constant).</p>"]
    for cond in sorted({v["condition"] for v in vrows}):
        sel = [v for v in vrows if v["condition"] == cond]
        attrs = [a for a in ATTRIBUTES if any(v["attribute"] == a for v in sel)]
        cell = {(v["metric"], v["attribute"]): v for v in sel}
        n = max(v["n"] for v in sel)
        body = []
        for m in dict.fromkeys(v["metric"] for v in sel):
            row = [f"<code>{html.escape(m)}</code>"]
            for a in attrs:
                v = cell[(m, a)]
                if math.isnan(v["rho"]):
                    row.append("")
                    continue
                strong = not math.isnan(v["ci_lo"]) and (v["ci_lo"] > 0.0 or v["ci_hi"] < 0.0)
                text = f"{v['rho']:+.2f} [{v['ci_lo']:+.2f}, {v['ci_hi']:+.2f}]"
                if v["note"] == ONE_APART:
                    row.append(f"({text})")
                else:
                    row.append(f"<b>{text}</b>" if strong else text)
            body.append(row)
        notes = sorted({f"{v['attribute']}: {v['note']}" for v in sel if v["note"] and math.isnan(v["rho"])
                        and v["metric"] == sel[0]["metric"]})
        parts.append(f"<h3>Condition {html.escape(cond)} (n = {n} configurations, flights per configuration "
                     f"{html.escape(sel[0]['n_sources'])})</h3>" + _table(["metric"] + attrs, body, "wide")
                     + (f"<p>{html.escape('; '.join(notes))}.</p>" if notes else "")
                     + "<p>Bold: the interval excludes 0. In parentheses: the metric or the rating sets one "
                       "configuration apart from all the others, so rho takes a few values and its interval "
                       "is not informative.</p>")
    return "".join(parts)


def _thesis_sections(rows: list[dict[str, str]], metrics: list[str], plots: dict, spec) -> list[str]:
    parts = []
    ok = [r for r in rows if r["status"] == "ok"]
    means = _mean_rows(ok, metrics)
    rank = spec.rank
    # ranking with the ratings beside, within each condition
    header = ["rank", "preset", "condition", "algorithm", "meets"] + list(RATING_COLUMNS) + metrics
    body = []
    for cond in sorted({r["condition"] for r in means}):
        for i, (r, meets) in enumerate(ranked([r for r in means if r["condition"] == cond], rank, spec.constraints)):
            body.append([str(i + 1), html.escape(r["preset"]), html.escape(r["condition"]), html.escape(r["algorithm"]),
                         "yes" if meets else "<b>no</b>"]
                        + [html.escape(r.get(c, "")) for c in RATING_COLUMNS] + [_fmt(r[m]) for m in metrics])
    several = any(r["n_sources"] != "1" for r in means)
    parts.append(f"<h2>Ranking and the pilot's ratings</h2><p>Within each flight condition, presets ranked by "
                 f"<code>{html.escape(rank)}</code> (smaller is better; correlations larger, gains nearer 1). "
                 f"{constraint_note(spec.constraints)} Pilot ratings: 1 = best (Tables 5.7 and 5.9; "
                 "<code>pilot_overall</code> is the overall rating; amplitude: 1 = no motion experienced)."
                 + (" Metrics are the means over each condition's flights." if several else "") + "</p>"
                 + _table(header, body, "wide"))
    per_cond = []
    for c in sorted({r["condition"] for r in means}):
        rc, pc, nc = spearman([r for r in means if r["condition"] == c], rank)
        per_cond.append(f"condition {html.escape(c)}: rho = {rc:+.3f}, p = {pc:.3g} (n = {nc})")
    parts.append(
        "<h2>Objective ranking against the pilot</h2>"
        f"<p id=\"spearman\">Spearman rank correlation of <code>{html.escape(rank)}</code> (worse = larger) "
        f"with the overall pilot rating (worse = larger): {'; '.join(per_cond)}. A positive rho means the two "
        "agree. The ratings come from one pilot who flew the task himself, in flight; the metrics here come from "
        "the scripted pilot's flights: a weak correlation is expected and does not by itself disqualify "
        "either.</p>")
    parts.append(_validation_section(ok, metrics))
    ok = means
    dis = disagreements(ok, rank)
    if dis:
        items = []
        for r, ro, rp in dis:
            ahead = "better" if ro < rp else "worse"
            items.append(
                f"<li><b>{html.escape(r['preset'])}</b> ({html.escape(r['algorithm'])}, condition "
                f"{html.escape(r['condition'])}): pilot overall {html.escape(r['pilot_overall'])} (rank {rp:g}), "
                f"objective rank {ro:g}: the metrics place it {ahead} than the pilot did. Its "
                f"{rank} = {_fmt(r[rank])}, corr_az = {_fmt(r['corr_az'])}, lag_az_ms = "
                f"{_fmt(r['lag_az_ms'])}, limit_time_frac = {_fmt(r['limit_time_frac'])}, jerk_rms = "
                f"{_fmt(r['jerk_rms'])}; the pilot's phase-lag rating {html.escape(r.get('pilot_phase_lag', ''))}, "
                f"amplitude {html.escape(r.get('pilot_amplitude', ''))}.</li>")
        parts.append("<h2>Where they disagree</h2><p>The presets whose objective rank is furthest from the "
                     "pilot's, per condition. A perceived-error metric rewards following the aircraft's "
                     "acceleration closely; the pilot also judged amplitude and phase lag against the visual "
                     "scene, which a replay without the pilot in the loop cannot see, and the shipped histories "
                     "stand in for the flights the pilot flew.</p><ul>" + "".join(items) + "</ul>")
    checks = conclusion_checks(ok)
    crow = [[html.escape(c["claim"]), html.escape(c["condition"]),
             f"{c['better']} {c['mean_better']:.3f} vs {c['worse']} {c['mean_worse']:.3f}",
             f"{100 * c['pair_share']:.0f} %", "<b>holds</b>" if c["holds"] else "<b>does not hold</b>"]
            for c in checks]
    parts.append("<h2>The thesis’s conclusions (Section 5.5.1, from the time histories of Section 5.4)</h2><p>&ldquo;The AF1 algorithm matched the "
                 "aircraft/simulator acceleration comparison better than the CW in most instances. Conversely, "
                 "the CW algorithm achieved better correlation in the commanded/measured acceleration plots.&rdquo; "
                 "A claim holds when the mean is better and more than half of the AF1-CW pairs within a condition "
                 "agree.</p>" + _table(["claim", "condition", "means", "pairs agreeing", "verdict"], crow,
                                       "checks"))
    # time histories
    figs = [f'<figure><img alt="{html.escape(r["preset"])} time histories" src="{plots[int(r["case"])]}">'
            f"<figcaption>{html.escape(r['preset'])}</figcaption></figure>" for r in rows if int(r["case"]) in plots]
    parts.append("<h2>Time histories</h2><p>Top: aircraft a<sub>z</sub> against the simulator's scaled-up "
                 "measured acceleration; bottom: the commanded a<sub>zHF</sub> against twice the measured cab "
                 "acceleration, as the thesis plots them.</p>" + "".join(figs))
    return parts


# ------------------------------------------------------------------------------------------ grids


def _grid_sections(spec, rows: list[dict[str, str]], metrics: list[str]) -> list[str]:
    import matplotlib.pyplot as plt
    import numpy as np

    axes = spec.axes
    if not axes:
        return []
    config_col = "preset" if spec.thesis else "config"
    parts = ["<h2>Metrics over the grid</h2>"]
    for key in dict.fromkeys((r["source"], r[config_col]) for r in rows):
        sel = [r for r in rows if (r["source"], r[config_col]) == key]
        ncol = min(HEAT_COLS, len(metrics))
        nrow = math.ceil(len(metrics) / ncol)
        fig, axs = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.9 * nrow), constrained_layout=True, squeeze=False)
        a0 = axes[0]
        x_of = {a0.label(i): i for i in range(len(a0.values))}
        if len(axes) >= 2:
            a1 = axes[1]
            y_of = {a1.label(i): i for i in range(len(a1.values))}
        for ax, m in zip(axs.flat, metrics):
            if len(axes) == 1:
                v = np.full(len(a0.values), np.nan)
                for r in sel:
                    v[x_of[r[a0.name]]] = number(r[m])
                ax.plot(a0.values, v, marker=".", lw=0.8) if isinstance(a0.values[0], float) else ax.plot(v, marker=".")
                ax.set_xlabel(a0.name, fontsize=HEAT_FONT["label"])
            else:
                acc = np.zeros((len(a1.values), len(a0.values)))
                cnt = np.zeros_like(acc)
                for r in sel:
                    x = number(r[m])
                    if not math.isnan(x):
                        acc[y_of[r[a1.name]], x_of[r[a0.name]]] += x
                        cnt[y_of[r[a1.name]], x_of[r[a0.name]]] += 1
                with np.errstate(invalid="ignore"):
                    grid = acc / cnt
                img = ax.imshow(grid, origin="lower", aspect="auto", interpolation="nearest", cmap="viridis")
                fig.colorbar(img, ax=ax, shrink=0.9).ax.tick_params(labelsize=HEAT_FONT["tick"])
                for a, setter in ((a0, ax.set_xticks), (a1, ax.set_yticks)):
                    ticks = heat_ticks(len(a.values))
                    setter(ticks, [tick_label(a.values[i]) for i in ticks], fontsize=HEAT_FONT["tick"])
                ax.tick_params(axis="x", labelrotation=30)
                ax.set_xlabel(a0.name, fontsize=HEAT_FONT["label"])
                ax.set_ylabel(a1.name, fontsize=HEAT_FONT["label"])
            ax.set_title(m, fontsize=HEAT_FONT["title"])
            ax.tick_params(labelsize=HEAT_FONT["tick"])
        for ax in list(axs.flat)[len(metrics):]:
            ax.set_visible(False)
        note = " (mean over the further grid axes)" if len(axes) > 2 else ""
        fig.suptitle(f"{key[0]}, {key[1]}{note}", fontsize=HEAT_FONT["suptitle"])
        parts.append(f'<figure><img alt="metrics over the grid, {html.escape(key[0])} {html.escape(key[1])}" '
                     f'src="{_png(fig, 96)}"><figcaption>{html.escape(key[0])}, {html.escape(key[1])}{note}'
                     "</figcaption></figure>")
        plt.close(fig)
    return parts


def _ranking_section(spec, rows: list[dict[str, str]], metrics: list[str], top: int = 25) -> str:
    config_col = "preset" if spec.thesis else "config"
    ok = [r for r in rows if r["status"] == "ok" and spec.rank in r]
    order = ranked(ok, spec.rank, spec.constraints)
    header = ["rank", "source", config_col, "meets"] + [a.name for a in spec.axes] + metrics
    body = [[str(i + 1), html.escape(r["source"]), html.escape(r[config_col]), "yes" if meets else "<b>no</b>"]
            + [html.escape(r[a.name]) for a in spec.axes] + [_fmt(r[m]) for m in metrics]
            for i, (r, meets) in enumerate(order[:top])]
    n_meet = sum(meets for _, meets in order)
    return (f"<h2>Ranking</h2><p>The best {min(top, len(ok))} of {len(ok)} finished cases by "
            f"<code>{html.escape(spec.rank)}</code> (smaller is better; correlations larger, gains nearer 1). "
            f"{constraint_note(spec.constraints)} {n_meet} of {len(ok)} cases meet them.</p>"
            + _table(header, body, "wide"))


# ------------------------------------------------------------------------------------------ page

STYLE = """body{font-family:sans-serif;margin:1.5em;max-width:1300px;color:#222}
table{border-collapse:collapse;margin:.6em 0;font-size:12px}th,td{border:1px solid #ccc;padding:2px 6px;text-align:right;white-space:nowrap}
th{background:#eee}td:nth-child(-n+4){text-align:left}.checks td{text-align:left;white-space:normal}
.wide{display:block;overflow-x:auto}figure{margin:1em 0}img{max-width:100%}code{font-size:12px}"""


def write_report(spec, out: Path, plots: dict, sources: dict) -> Path:
    """Write ``out/report.html`` from ``out/results.csv`` (and ``plots``, the thesis sweep's time-history plots by case); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    from maneuvers.atomic import AtomicFile

    _, rows = read_rows(out / "results.csv")
    metrics = [m for m in spec.metrics]
    failed = [r for r in rows if r["status"] != "ok"]
    src_notes = []
    for s in sources.values():
        kind = f"condition {html.escape(s.condition)}" if s.condition else "no flight condition"
        src_notes.append(f"<li><code>{html.escape(s.label)}</code>: {len(s.inputs['t_s'])} frames at "
                         f"{1.0 / s.dt_s:.4g} Hz, {kind}{'; ' + html.escape(s.note) if s.note else ''}</li>")
    parts = [f"<h1>flightsim sweep: {html.escape(spec.name)}</h1>",
             f"<p>{len(rows)} cases, {len(failed)} failed. Plant: {html.escape(spec.plant or 'each configuration’s own')}."
             " Metrics: <code>flightsim.fidelity.metrics</code>.</p><ul>" + "".join(src_notes) + "</ul>"]
    if failed:
        parts.append("<h2>Failed cases</h2>" + _table(["case", "error"], [[html.escape(r["case"]), html.escape(r["error"])]
                                                                            for r in failed[:50]]))
    if spec.thesis:
        parts += _thesis_sections(rows, metrics, plots, spec)
    else:
        parts.append(_ranking_section(spec, rows, metrics))
    parts += _grid_sections(spec, [r for r in rows if r["status"] == "ok"], metrics)
    page = ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>flightsim sweep {html.escape(spec.name)}</title><style>{STYLE}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    path = out / "report.html"
    with AtomicFile(path) as f:
        f.write(page.encode("utf-8"))
    return path
