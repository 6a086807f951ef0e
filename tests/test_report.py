"""The thesis sweep's results.csv and report.html, the report's statistics, and the page in headless Chromium.

The browser test loads report.html in Chromium (Debian's ``chromium``; ``.ci/run``
installs it and sets FLIGHTSIM_REQUIRE_BROWSER=1, so there a missing browser is a
failure, not a skip) with every request sent to a local proxy that records it:
the page must make none. A copy with a checking script appended reports each
image's decoded size; a screenshot of the page itself must be written.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import socket
import struct
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from flightsim.cli import main
from flightsim.fidelity.report import RATING_COLUMNS, conclusion_checks, disagreements, ratings, spearman

# Tables 5.7 and 5.9, the "Overall" column, typed from the thesis for this test
THESIS_OVERALL = {
    "fc1/af1-1": 1, "fc1/af1-2": 1, "fc1/cw-1": 1, "fc1/cw-2": 2, "fc1/af2-1": 3, "fc1/af2-2": 2,
    "fc1/af1-3": 2, "fc1/af1-4": 1, "fc1/cw-3": 1, "fc1/cw-4": 1,
    "fc2/af1-1": 2, "fc2/af1-2": 3, "fc2/cw-1": 3, "fc2/cw-2": 2, "fc2/af2-1": 1, "fc2/af2-2": 2,
    "fc2/af1-3": 1, "fc2/af1-4": 1, "fc2/cw-3": 1, "fc2/cw-4": 1, "fc2/cw-5": 2, "fc2/af2-3": 3,
}
REQUIRED = ("preset", "condition", "algorithm", "corr_az", "gain_az_scaled", "lag_az_ms", "corr_cmd_meas", "meas_over_cmd",
            "gain_1rad", "phase_1rad_deg", "fidelity", "perceived_err_rms", "false_cue_frac", "limit_time_frac",
            "max_pitch_deg", "end_pitch_deg", "jerk_rms", "pilot_overall")


@pytest.fixture(scope="module")
def thesis(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("thesis") / "out"
    assert main(["sweep", "thesis", "--out", str(out), "-q"]) == 0
    return out


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


# ------------------------------------------------------------------------------ data and statistics


def test_attribute_ratings_cover_the_22_presets_as_the_tables_print_them():
    from cueing.presets import thesis_preset_names

    assert {p for p in thesis_preset_names() if p != "final"} == set(THESIS_OVERALL)
    for p in THESIS_OVERALL:
        r = ratings(p)
        assert r["pilot_overall"] == THESIS_OVERALL[p]
        assert all(r[c] in (1, 2, 3) for c in RATING_COLUMNS[1:]), p
    # spot checks against Tables 5.7 / 5.9: sense, amplitude, phase lag, discomfort
    assert ratings("fc1/af2-1")["pilot_sense"] == 3
    assert ratings("fc2/cw-2")["pilot_amplitude"] == 1
    assert (ratings("fc2/af1-2")["pilot_phase_lag"], ratings("fc2/af1-2")["pilot_discomfort"]) == (3, 3)
    assert ratings("final")["pilot_overall"] == ""


def _rows_of(algos, conds, values, metric="corr_az"):
    return [{"algorithm": a, "condition": c, metric: repr(v), "pilot_overall": "1"}
            for a, c, v in zip(algos, conds, values)]


def test_conclusion_checks_state_holds_only_when_means_and_most_pairs_agree():
    rows = _rows_of(["AF1", "AF1", "CW", "CW"], ["I"] * 4, [0.9, 0.4, 0.5, 0.6])
    for r, v in zip(rows, [0.2, 0.3, 0.8, 0.7]):
        r["corr_cmd_meas"] = repr(v)
    checks = {(c["metric"], c["condition"]): c for c in conclusion_checks(rows)}
    az = checks[("corr_az", "I")]
    # means 0.65 against 0.55, but only 2 of 4 AF1-CW pairs have AF1 ahead: not "in most instances"
    assert az["mean_better"] == pytest.approx(0.65) and az["mean_worse"] == pytest.approx(0.55)
    assert az["pair_share"] == 0.5 and not az["holds"]
    cm = checks[("corr_cmd_meas", "I")]
    assert cm["better"] == "CW" and cm["pair_share"] == 1.0 and cm["holds"]


def test_spearman_of_the_ranking_equals_pearson_of_average_ranks():
    err = [0.3, 0.1, 0.5, 0.2, 0.6, 0.4]
    rating = [2, 1, 2, 1, 3, 3]
    rows = [{"perceived_err_rms": repr(e), "pilot_overall": str(p), "condition": "I"} for e, p in zip(err, rating)]
    rho, p, n = spearman(rows, "perceived_err_rms")

    def avg_ranks(x):
        x = np.asarray(x, float)
        return np.array([np.mean(np.flatnonzero(np.sort(x) == v)) + 1 for v in x])

    expect = np.corrcoef(avg_ranks(err), avg_ranks(rating))[0, 1]
    assert n == 6 and rho == pytest.approx(expect) and 0 < p < 0.1
    # corr_az is better when larger: its badness is the negative, so a falling corr_az with rating is agreement
    rows2 = [{"corr_az": repr(-e), "pilot_overall": str(p), "condition": "I"} for e, p in zip(err, rating)]
    assert spearman(rows2, "corr_az")[0] == pytest.approx(expect)


def test_disagreements_name_the_preset_ranked_furthest_from_the_pilot():
    rows = [{"preset": f"p{i}", "condition": "I", "algorithm": "AF1", "pilot_overall": str(r),
             "perceived_err_rms": repr(e)} for i, (r, e) in enumerate([(1, 0.1), (1, 0.2), (2, 0.3), (3, 0.05)])]
    (worst, obj, pil), *_ = disagreements(rows)
    assert worst["preset"] == "p3" and obj == 1.0 and pil == 4.0


# ------------------------------------------------------------------------------ the thesis sweep


def test_thesis_results_have_one_row_per_preset_with_the_ratings(thesis):
    rows = _rows(thesis)
    assert sorted(r["preset"] for r in rows) == sorted(THESIS_OVERALL)
    assert all(c in rows[0] for c in REQUIRED)
    assert {r["condition"] for r in rows if r["preset"].startswith("fc1/")} == {"I"}
    assert {r["condition"] for r in rows if r["preset"].startswith("fc2/")} == {"II"}
    assert all(r["status"] == "ok" for r in rows)
    for r in rows:
        assert int(r["pilot_overall"]) == THESIS_OVERALL[r["preset"]]
        assert r["algorithm"] == r["preset"].split("/")[1].split("-")[0].upper()
        assert -1.0 <= float(r["corr_az"]) <= 1.0
        assert float(r["max_pitch_deg"]) >= abs(float(r["end_pitch_deg"])) - 1e-9


def test_thesis_report_is_self_contained_with_the_numbers(thesis):
    page = (thesis / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'\b(?:src|href)="([^"]*)"', page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "<script" not in page and "http://" not in page and "https://" not in page
    assert len(re.findall(r"<img ", page)) == 22  # each preset's time-history plots
    rows = [r for r in _rows(thesis)]
    for cond in ("I", "II"):
        rho, p, n = spearman([r for r in rows if r["condition"] == cond], "perceived_err_rms")
        assert f"condition {cond}: rho = {rho:+.3f}, p = {p:.3g} (n = {n})" in page
    assert 'id="validation"' in page
    assert "Subject to <code>limit_time_frac&lt;=0.01</code> (the default" in page
    for c in conclusion_checks(rows):
        verdict = "holds" if c["holds"] else "does not hold"
        assert f"{c['better']} {c['mean_better']:.3f} vs {c['worse']} {c['mean_worse']:.3f}" in page
        assert verdict in page


def test_thesis_validation_csv_has_every_condition_attribute_and_metric(thesis):
    """validation.csv beside results.csv: 2 conditions x 7 attributes x each numeric metric, n = 10 and 12,
    rho as spearmanr of the results' column (oriented) against the rating, inside its interval."""
    from scipy.stats import spearmanr

    from flightsim.fidelity.report import badness, number
    from flightsim.sweep.validation import ATTRIBUTES

    with open(thesis / "validation.csv", newline="", encoding="utf-8") as f:
        val = list(csv.DictReader(f))
    rows = _rows(thesis)
    metrics = {v["metric"] for v in val}
    assert {"cue_defect_score", "limit_time_frac", "perceived_err_rms", "fidelity"} <= metrics
    assert len(val) == 2 * len(ATTRIBUTES) * len(metrics)
    assert {(v["condition"], v["n"]) for v in val if v["metric"] == "cue_defect_score"} == {("I", "10"), ("II", "12")}
    for v in val:  # a configuration whose metric is undefined (a lag not found within +-2 s) is left out
        at = [r for r in rows if r["condition"] == v["condition"]]
        assert int(v["n"]) == sum(r[v["metric"]].lower() not in ("", "nan") for r in at), v
    (one,) = [v for v in val if (v["condition"], v["attribute"], v["metric"]) == ("II", "overall", "cue_defect_score")]
    sel = [r for r in rows if r["condition"] == "II"]
    want = spearmanr([badness(one["metric"], number(r[one["metric"]])) for r in sel],
                     [float(r["pilot_overall"]) for r in sel]).statistic
    assert float(one["rho"]) == pytest.approx(want, abs=1e-4)
    assert float(one["ci_lo"]) <= float(one["rho"]) <= float(one["ci_hi"])
    # smoothness is 1 for all 22: no rho, and the row says why
    assert all(v["rho"] == "" and "rated the same" in v["note"] for v in val if v["attribute"] == "smoothness")


def test_no_metric_reads_the_same_for_every_preset(thesis):
    rows = _rows(thesis)
    from flightsim.fidelity.metrics import METRIC_NAMES

    same = [m for m in METRIC_NAMES if len({r[m] for r in rows}) == 1]
    assert same == [], same


def test_a_grid_sweep_report_has_a_heat_map_per_source_and_configuration(tmp_path):
    from tests.test_sweep import _history

    h = _history(tmp_path / "h.csv")
    spec = tmp_path / "g.toml"
    spec.write_text(f'histories = ["{h}"]\nconfigs = ["fc1/af1-1", "fc1/af1-4"]\n'
                    'metrics = ["corr_az", "perceived_err_rms", "max_pitch_deg"]\n'
                    '[grid]\n"heave.kp" = [0.5, 2.0, 6.0]\n"heave.tau_il_s" = [0.1, 0.5]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "1", "-q"]) == 0
    page = (tmp_path / "o" / "report.html").read_text(encoding="utf-8")
    assert page.count('alt="metrics over the grid,') == 2
    assert "The best 12 of 12 finished cases" in page


# ------------------------------------------------------------------------------ in a browser


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


class _Proxy:
    """A local proxy that only records the request line of each request it is sent (and answers nothing).

    A connection that sends nothing (Chromium opens spare sockets to its proxy and closes them
    at exit) is no request and is not recorded."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(64)
        self.port = self.sock.getsockname()[1]
        self.requests: list[str] = []
        self._readers: list[threading.Thread] = []
        self._server = threading.Thread(target=self._serve, daemon=True)
        self._server.start()

    def _read(self, conn: socket.socket):
        with conn:
            conn.settimeout(2.0)
            try:
                data = conn.recv(4096)
            except OSError:
                return
            if data:
                self.requests.append(data.decode("latin-1").split("\r\n", 1)[0])

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            reader = threading.Thread(target=self._read, args=(conn,), daemon=True)
            reader.start()
            self._readers.append(reader)

    def close(self):
        """Read what is still queued (the browser has exited), then stop."""
        self.sock.setblocking(False)
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                break
            conn.setblocking(True)
            self._read(conn)
        try:
            self.sock.shutdown(socket.SHUT_RDWR)  # wakes the accept of _serve
        except OSError:
            pass
        self.sock.close()
        self._server.join(5.0)
        for reader in list(self._readers):
            reader.join(5.0)


CHECK = """<script>
window.addEventListener("load", () => {
  const pre = document.createElement("pre");
  pre.id = "flightsim-check";
  pre.textContent = JSON.stringify({
    images: [...document.images].map(i => i.complete ? [i.naturalWidth, i.naturalHeight] : [0, 0]),
    resources: performance.getEntriesByType("resource").map(e => e.name)});
  document.body.appendChild(pre);
});
</script></body>"""


def _host(request_line: str) -> str:
    """The host of a proxy request line: ``GET http://HOST/...`` or ``CONNECT HOST:443``."""
    words = request_line.split()
    target = words[1] if len(words) > 1 else ""
    return re.sub(r"^[a-z]+://", "", target).split("/")[0].split(":")[0]


def _visit(browser: str, profile: Path, args: list[str]) -> tuple[subprocess.CompletedProcess, list[str]]:
    """Run headless Chromium with every request sent to a recording proxy; returns the run and the requests."""
    proxy = _Proxy()
    base = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-extensions",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-default-apps", "--no-pings", f"--user-data-dir={profile}",
            f"--proxy-server=http://127.0.0.1:{proxy.port}", "--proxy-bypass-list=<-loopback>"]
    try:
        run = subprocess.run(base + args, capture_output=True, text=True, timeout=180)
    finally:
        proxy.close()
    return run, proxy.requests


def test_report_in_headless_chromium_every_image_decodes_and_nothing_is_fetched(thesis, tmp_path):
    browser = _browser()
    if browser is None:
        if os.environ.get("FLIGHTSIM_REQUIRE_BROWSER"):
            pytest.fail("chromium is not installed (.ci/run installs it with apt)")
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    profile = tmp_path / "profile"
    dump = ["--virtual-time-budget=3000", "--dump-dom"]
    # Chromium's own calls home (update, time, accounts) happen for any page: learn them on a blank one
    _, own = _visit(browser, profile, dump + ["about:blank"])
    own_hosts = {_host(r) for r in own}
    # the proxy sees a page's fetch: a control page with one remote image is caught
    control = tmp_path / "control.html"
    control.write_text('<html><body><img src="http://flightsim-control.invalid/x.png"></body></html>')
    _, got = _visit(browser, profile, dump + [control.as_uri()])
    assert "flightsim-control.invalid" in {_host(r) for r in got} - own_hosts, got

    page = (thesis / "report.html").read_text(encoding="utf-8")
    check = tmp_path / "check.html"
    check.write_text(page.replace("</body>", CHECK), encoding="utf-8")
    dom, fetched = _visit(browser, profile, dump + [check.as_uri()])
    shot = tmp_path / "report.png"
    _, fetched2 = _visit(browser, profile, ["--hide-scrollbars", "--window-size=1280,2000", f"--screenshot={shot}",
                                            (thesis / "report.html").as_uri()])
    found = re.search(r'<pre id="flightsim-check">(.*?)</pre>', dom.stdout, re.S)
    assert found, dom.stderr[-2000:]
    result = json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert len(result["images"]) == 22
    assert all(w > 100 and h > 100 for w, h in result["images"]), result["images"]
    assert not [r for r in result["resources"] if not r.startswith("data:")], result["resources"]
    assert [r for r in fetched + fetched2 if _host(r) not in own_hosts] == []
    head = shot.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", head[16:24]) == (1280, 2000)
