"""flightsim.sweep.validation: Spearman rho per condition, attribute and metric, against hand-ranked tables."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import spearmanr

from flightsim.sweep import validation as V

# five FC I presets: perceived error (lower is better), corr_az (higher is better), the overall rating and
# the amplitude rating (a size: 1 = no motion); the cab's rms cue for the amplitude
ERR = [0.30, 0.10, 0.50, 0.20, 0.40]
CORR = [0.2, 0.9, 0.1, 0.5, 0.3]
OVERALL = [2, 1, 3, 1, 3]
AMPLITUDE = [1, 2, 3, 2, 2]
RMS = [0.05, 0.10, 0.30, 0.20, 0.15]

# ranks by hand (1 = smallest; ties share the mean of their places)
RANK_ERR = [3, 1, 5, 2, 4]
RANK_NEG_CORR = [4, 1, 5, 2, 3]   # the badness of corr_az is -corr_az
RANK_OVERALL = [3, 1.5, 4.5, 1.5, 4.5]
RANK_RMS = [1, 2, 5, 4, 3]
RANK_AMPLITUDE = [1, 3, 5, 3, 3]


def _pearson(a, b):
    a, b = np.asarray(a, float) - np.mean(a), np.asarray(b, float) - np.mean(b)
    return float(a @ b / math.sqrt((a @ a) * (b @ b)))


def _rows(split_seeds=False):
    """results.csv rows of the five presets; with ``split_seeds`` each preset flown twice, its two values
    0.05 either side of the table's (their mean is the table's value)."""
    rows = []
    for i in range(5):
        base = {"preset": f"fc1/p{i}", "condition": "I", "status": "ok", "pilot_overall": str(OVERALL[i]),
                "pilot_amplitude": str(AMPLITUDE[i]), "pilot_smoothness": "1"}
        deltas = (-0.05, 0.05) if split_seeds else (0.0,)
        for d in deltas:
            rows.append(base | {"perceived_err_rms": repr(ERR[i] + d), "corr_az": repr(CORR[i] - d),
                                "az_cab_rms_mps2": repr(RMS[i] + d / 10)})
    # a preset run at the other condition is not its own: left out
    rows.append({"preset": "fc1/p0", "condition": "II", "status": "ok", "pilot_overall": "3", "pilot_amplitude": "3",
                 "pilot_smoothness": "1", "perceived_err_rms": "9", "corr_az": "-1", "az_cab_rms_mps2": "9"})
    return rows


def _get(out, attribute, metric):
    (row,) = [r for r in out if r["attribute"] == attribute and r["metric"] == metric]
    return row


@pytest.mark.parametrize("split_seeds", [False, True])
def test_rho_equals_pearson_of_hand_ranks_each_preset_once(split_seeds):
    out = V.validate(_rows(split_seeds), ["perceived_err_rms", "corr_az", "az_cab_rms_mps2"])
    assert {r["condition"] for r in out} == {"I"}
    err = _get(out, "overall", "perceived_err_rms")
    assert err["n"] == 5 and err["n_sources"] == ("2" if split_seeds else "1")
    assert err["orientation"] == "badness"
    assert err["rho"] == pytest.approx(_pearson(RANK_ERR, RANK_OVERALL), rel=1e-12)
    assert err["rho"] == pytest.approx(3.0 / math.sqrt(10.0), rel=1e-12)  # 9 / sqrt(10 * 9), by hand
    corr = _get(out, "overall", "corr_az")
    assert corr["rho"] == pytest.approx(_pearson(RANK_NEG_CORR, RANK_OVERALL), rel=1e-12) and corr["rho"] > 0
    amp = _get(out, "amplitude", "az_cab_rms_mps2")
    assert amp["orientation"] == "value"
    assert amp["rho"] == pytest.approx(_pearson(RANK_RMS, RANK_AMPLITUDE), rel=1e-12)
    # a constant rating (smoothness all 1) has no rho, and says why
    smooth = _get(out, "smoothness", "perceived_err_rms")
    assert math.isnan(smooth["rho"]) and "rated the same" in smooth["note"]


def test_bootstrap_interval_is_the_percentile_interval_of_spearmanr_over_the_resamples():
    x = np.array(ERR + [0.25, 0.35, 0.05])
    y = np.array(OVERALL + [2, 2, 1], dtype=float)
    idx = np.random.default_rng(V.BOOT_SEED).integers(0, len(x), size=(V.N_BOOT, len(x)))
    got = V.rank_correlation(x, y, idx)
    rhos = [spearmanr(x[i], y[i]).statistic for i in idx if np.ptp(x[i]) > 0 and np.ptp(y[i]) > 0]
    assert got["n_boot"] == len(rhos) < V.N_BOOT  # some resamples draw a constant rating
    lo, hi = np.percentile(rhos, [5.0, 95.0])
    assert (got["ci_lo"], got["ci_hi"]) == (pytest.approx(lo, abs=1e-12), pytest.approx(hi, abs=1e-12))
    assert got["ci_lo"] < got["rho"] < got["ci_hi"]
    assert got["rho"] == pytest.approx(spearmanr(x, y).statistic) and 0.0 < got["p_value"] < 1.0


def test_validation_csv_is_written_beside_results(tmp_path):
    import csv

    rows = _rows()
    cols = list(rows[0])
    with open(tmp_path / "results.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        w.writerows(rows)
    path = V.write_validation(tmp_path, ["perceived_err_rms", "corr_az"])
    assert path == tmp_path / "validation.csv"
    with open(path, newline="", encoding="utf-8") as f:
        got = list(csv.DictReader(f))
    assert tuple(got[0]) == V.COLUMNS
    row = [r for r in got if r["attribute"] == "overall" and r["metric"] == "perceived_err_rms"][0]
    assert float(row["rho"]) == pytest.approx(_pearson(RANK_ERR, RANK_OVERALL), abs=1e-4)
    assert float(row["ci_lo"]) <= float(row["rho"]) <= float(row["ci_hi"])


def test_one_configuration_apart_is_flagged_not_evidence():
    """Nine presets rated 2 and one 3 (FC I's amplitude): rho exists, the note says its interval is not informative."""
    x = np.arange(10.0)
    y = np.array([2.0] * 9 + [3.0])
    idx = np.random.default_rng(V.BOOT_SEED).integers(0, 10, size=(V.N_BOOT, 10))
    got = V.rank_correlation(x, y, idx)
    assert got["note"] == V.ONE_APART and got["rho"] == pytest.approx(spearmanr(x, y).statistic)
    assert V.rank_correlation(x, np.array([1.0] * 5 + [2.0] * 5), idx)["note"] == ""
