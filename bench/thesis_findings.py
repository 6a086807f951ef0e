"""The thesis's findings of Sections 5.3-5.5 against the project's figures (docs/fidelity.md).

Every configuration of each flight condition (and ``final``) is replayed over
the shipped history of its condition (``maneuvers/histories/fc1.csv``,
``fc2.csv``: the thesis, too, replayed one recorded a_z history through all
configurations with MANGEN, Sec. 5.4.1) on the default plant, in two core
modes: ``engage`` (the project's defaults) and ``listing`` (the listing's
reference, hard clamps and no neutral return). Signals, ft/s^2 down positive:

* aircraft a_z + g (``az_fps2``), the input;
* commanded a_zHF (``azhf_fps2``, AZPOUTHI);
* measured g*ACC_FILT_SCALE (``accel_filt_g``): the code's reading, which
  converts volts with the listing's 0.5 V/g; "true" multiplies it by
  0.5 V/g / S (S the plant's sensitivity, 0.1 V/g), i.e. the cab's specific
  force through the 3 rad/s filter;
* cab truth ``az_cab_fps2`` + g.

Printed: each claim's figures (one block per claim, docs/fidelity.md's rows).
Usage: python bench/thesis_findings.py
Last line: claims_reproduced=<rows of docs/fidelity.md whose thesis direction the default core reproduces>
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import signal, stats

from cueing.analysis import closed_loop_poles
from cueing.constants import G_FPS2
from cueing.presets import load_config, preset_names, preset_rating
from flightsim.fidelity.metrics import Limits, run_metrics
from flightsim.replay import replay
from maneuvers.histories import load

LISTING = ("options.reference=listing", "limits.envelope=listing", "options.neutral_return_rad_s=0")
MODES = {"engage": (), "listing": LISTING}
LAST_S = 60.0
LPF_RAD_S = 3.0  # the core's accelerometer filter (LPBF)
# Sec. 5.4.3/5.4.4: the configurations the thesis plotted (overall rating 1), and those whose
# commanded/measured figure doubled the measurement ("Twice the Measured": Figs. 5.6, 5.8, 5.20, 5.24)
DOUBLED = {"fc1/af1-1", "fc1/af1-2", "fc2/af1-3", "fc2/cw-3"}
NOISE_V_RMS = 1e-4  # 1 mg rms per sample at 0.1 V/g: a noisy (Crossbow-class) sensor, Sec. 4.2.2


def presets_of(fc: str) -> list[str]:
    return [n for n in preset_names() if n.startswith(fc + "/")]


def algorithm(name: str) -> str:
    return name.split("/")[1].split("-")[0].upper()


def corr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a, b)[0, 1])


def lowpass(a: np.ndarray, dt_s: float) -> np.ndarray:
    """3/(s + 3) by Tustin, started at the first sample."""
    b, den = signal.bilinear([LPF_RAD_S], [1.0, LPF_RAD_S], fs=1.0 / dt_s)
    return signal.lfilter(b, den, a, zi=signal.lfilter_zi(b, den) * a[0])[0]


def median_freq_hz(a: np.ndarray, dt_s: float) -> float:
    """Frequency below which half the (mean-removed) signal's power lies (Welch, 30 s segments)."""
    f, p = signal.welch(a - a.mean(), fs=1.0 / dt_s, nperseg=int(30.0 / dt_s))
    c = np.cumsum(p)
    return float(f[np.searchsorted(c, 0.5 * c[-1])])


def run(fc: str, mode: str, names: list[str], sensor: dict | None = None):
    """Replay ``names`` over history ``fc`` in core ``mode``: {name: dict of signals and figures}."""
    hist = load(fc)
    cfgs = [load_config(n, MODES[mode]) for n in names]
    if sensor:
        cfgs = [dataclasses.replace(c, plant=dataclasses.replace(c.plant, sensor=dataclasses.replace(
            c.plant.sensor, **sensor))) for c in cfgs]
    tables, _ = replay(hist, cfgs)
    dt_s = float(hist["t_s"][1] - hist["t_s"][0])
    last = hist["t_s"] >= hist["t_s"][-1] - LAST_S
    out = {}
    for name, cfg, t in zip(names, cfgs, tables):
        x = t["az_fps2"] + G_FPS2
        cmd = t["azhf_fps2"]
        meas = G_FPS2 * t["accel_filt_g"]  # the code's reading (0.5 V/g)
        true_per_code = 1.0 / (cfg.plant.sensor.sensitivity_v_per_g * cfg.accel.g_per_v)
        cab = t["az_cab_fps2"] + G_FPS2
        jerk = np.diff(cab) / dt_s
        m = run_metrics({k: t[k] for k in t.names}, dt_s, Limits.from_configs([cfg]))
        out[name] = {
            "corr_ac_meas": corr(x, meas), "corr_ac_meas_last": corr(x[last], meas[last]),
            "corr_cmd_meas": corr(cmd, meas), "corr_cmd_meas_last": corr(cmd[last], meas[last]),
            "cmd_over_meas_code": float(cmd.std() / meas.std()),
            "cmd_over_meas_true": float(cmd.std() / (true_per_code * meas.std())),
            "cmd_over_lpf_cmd": float(cmd.std() / lowpass(cmd, dt_s).std()),
            "corr_cmd_lpf_cmd": corr(cmd, lowpass(cmd, dt_s)),
            "cmd_median_hz": median_freq_hz(cmd, dt_s),
            "max_theta_deg": float(np.abs(t["theta_meas_deg"]).max()),
            "cab_rms_fps2": float(cab.std()), "jerk_rms_fps3": float(jerk.std()),
            "rms_freq_hz": float(jerk.std() / cab.std() / (2.0 * np.pi)),
            "cab_median_hz": median_freq_hz(cab, dt_s),
            "ref_rms_fps2": float((G_FPS2 * cfg.heave.sc1 * t["azol_g"]).std()),
            "limit_frac": float(m["limit_time_frac"]), "metrics": m,
        }
    return out, hist, last


def least_damped_pitch_mode(name: str) -> tuple[float, float]:
    """(omega rad/s, zeta) of the least-damped oscillatory closed-loop pole at trim, the roll and yaw
    servo modes (open loop, the same for every configuration) left out."""
    cfg = load_config(name)
    z = closed_loop_poles(cfg)
    z = z[np.abs(z) > 0.0]
    s = np.log(z.astype(complex)) / (1.0 / 60.0)
    servo = [(cfg.plant.roll_wn_rad_s, cfg.plant.roll_zeta), (cfg.plant.yaw_wn_rad_s, cfg.plant.yaw_zeta)]
    modes = [(abs(p), -p.real / abs(p)) for p in s if p.imag > 1e-6]
    modes = [m for m in modes if not any(abs(m[0] - w) < 1e-3 * w and abs(m[1] - zt) < 1e-3 for w, zt in servo)]
    return min(modes, key=lambda m: m[1])


def mean(rs: dict, names, key: str) -> float:
    return float(np.mean([rs[n][key] for n in names]))


def wins(rs: dict, a_names, b_names, key: str) -> tuple[int, int]:
    """Pairs (a, b) with a's ``key`` above b's, of all pairs."""
    pairs = [(a, b) for a in a_names for b in b_names]
    return sum(rs[a][key] > rs[b][key] for a, b in pairs), len(pairs)


def section_551(results, hists) -> list[bool]:
    """Sec. 5.5.1: AF1 beats CW on aircraft/simulator, CW beats AF1 on commanded/measured."""
    print("\n## Sec. 5.5.1 / Ch. 6: AF1 vs CW (rated-1 configurations the thesis plotted; all in brackets)")
    print("fc mode window | aircraft/measured r: AF1 CW (AF1>CW pairs) [all] | commanded/measured r: AF1 CW "
          "(CW>AF1 pairs) [all]")
    agree = {"ac": [], "cm": []}
    for fc in ("fc1", "fc2"):
        names = presets_of(fc)
        for mode in MODES:
            rs = results[fc, mode]
            for suffix, label in (("", "whole"), ("_last", "last 60 s")):
                row = []
                for key, first in (("corr_ac_meas", "AF1"), ("corr_cmd_meas", "CW")):
                    k = key + suffix
                    parts = []
                    for sel in ("rated1", "all"):
                        pool = [n for n in names if sel == "all" or preset_rating(n) == 1]
                        af1 = [n for n in pool if algorithm(n) == "AF1"]
                        cw = [n for n in pool if algorithm(n) == "CW"]
                        w, n_pairs = wins(rs, af1, cw, k) if first == "AF1" else wins(rs, cw, af1, k)
                        parts.append((mean(rs, af1, k), mean(rs, cw, k), w, n_pairs))
                    (a1, c1, w1, p1), (a2, c2, w2, p2) = parts
                    row.append(f"{a1:+.3f} {c1:+.3f} ({w1}/{p1}) [{a2:+.3f} {c2:+.3f} ({w2}/{p2})]")
                    if mode == "engage" and suffix == "":
                        agree["ac" if first == "AF1" else "cm"].append(w1 > p1 / 2)
                print(f"{fc} {mode} {label} | {row[0]} | {row[1]}")
    print("per configuration, engage: r(aircraft, measured), r(commanded, measured) whole flight | last 60 s |"
          " r(a_zHF, 3 rad/s-filtered a_zHF) whole flight")
    for fc in ("fc1", "fc2"):
        rs = results[fc, "engage"]
        for n in presets_of(fc) + ["final"]:
            r = rs[n]
            print(f"  {n:10s} rating {preset_rating(n) or '-'}: {r['corr_ac_meas']:+.3f} {r['corr_cmd_meas']:+.3f}"
                  f" | {r['corr_ac_meas_last']:+.3f} {r['corr_cmd_meas_last']:+.3f} | {r['corr_cmd_lpf_cmd']:+.3f} | at a limit "
                  f"{100 * r['limit_frac']:.1f} %")
    for fc, (h, _) in hists.items():
        az = h["az_fps2"] - h["az_fps2"].mean()
        f, p = signal.welch(az, fs=1.0 / float(h["t_s"][1] - h["t_s"][0]), nperseg=int(30.0 / float(h["t_s"][1] - h["t_s"][0])))
        print(f"aircraft a_z power below 0.1 Hz, {fc}: {100 * p[f < 0.1].sum() / p.sum():.0f} %")
    every = [results[fc, "engage"][n] for fc in ("fc1", "fc2") for n in presets_of(fc)]
    rho = stats.spearmanr([r["corr_cmd_meas"] for r in every], [r["corr_cmd_lpf_cmd"] for r in every])[0]
    print(f"Spearman rho, r(commanded, measured) against r(a_zHF, filtered a_zHF), 22 presets: {rho:.2f}")
    return [all(agree["ac"]), all(agree["cm"])]


def section_542(results) -> bool:
    """Sec. 5.4.2: measured two to four times less than commanded."""
    print("\n## Sec. 5.4.2: commanded/measured RMS ratio (rated-1 configurations; * = figure doubled the "
          "measurement), engage | listing")
    print("config | code reading 0.5 V/g | true 0.1 V/g | 3 rad/s filter alone on a_zHF | a_zHF median Hz")
    true_all = []
    for fc in ("fc1", "fc2"):
        for n in presets_of(fc):
            if preset_rating(n) != 1:
                continue
            e, li = results[fc, "engage"][n], results[fc, "listing"][n]
            true_all.append(e["cmd_over_meas_true"])
            print(f"  {n:10s}{'*' if n in DOUBLED else ' '} | {e['cmd_over_meas_code']:.2f} {li['cmd_over_meas_code']:.2f}"
                  f" | {e['cmd_over_meas_true']:.2f} {li['cmd_over_meas_true']:.2f}"
                  f" | {e['cmd_over_lpf_cmd']:.2f} | {e['cmd_median_hz']:.2f}")
    code = [results[fc, "engage"][n]["cmd_over_meas_code"] for fc in ("fc1", "fc2") for n in presets_of(fc)
            if preset_rating(n) == 1]
    print(f"range engage: code {min(code):.2f}-{max(code):.2f}, true {min(true_all):.2f}-{max(true_all):.2f}")
    # the sensitivity that would put the code's reading at 2-4x, for CW (open loop in heave: the reading scales)
    cw = [results[fc, "engage"][n]["cmd_over_meas_true"] for fc in ("fc1", "fc2") for n in presets_of(fc)
          if preset_rating(n) == 1 and algorithm(n) == "CW"]
    lo, hi = 0.5 * min(cw) / 4.0, 0.5 * max(cw) / 2.0
    print(f"CW rated 1: true ratio {min(cw):.2f}-{max(cw):.2f}; a code reading of 2-4x needs S = {lo:.3f}-{hi:.3f} V/g")
    return all(1.0 < r for r in code + true_all)


def section_af2_fc1(results, noisy) -> list[bool]:
    """Table 5.8: AF2-2 'jerky or oscillatory', 'low amplitude oscillations'; Sec. 5.5.1: AF2 poor at FC I."""
    print("\n## Table 5.8: AF2-2 at FC I, cab motion (engage | listing; noisy sensor 1 mg rms: engage)")
    print("config | max |theta| deg | cab a_z rms ft/s^2 | jerk rms ft/s^3 | rms freq Hz | cab median Hz | ref rms")
    for n in presets_of("fc1"):
        e, li, z = results["fc1", "engage"][n], results["fc1", "listing"][n], noisy[n]
        print(f"  {n:10s} | {e['max_theta_deg']:.2f} {li['max_theta_deg']:.2f} {z['max_theta_deg']:.2f}"
              f" | {e['cab_rms_fps2']:.3f} {li['cab_rms_fps2']:.3f} {z['cab_rms_fps2']:.3f}"
              f" | {e['jerk_rms_fps3']:.2f} {li['jerk_rms_fps3']:.2f} {z['jerk_rms_fps3']:.2f}"
              f" | {e['rms_freq_hz']:.2f} {z['rms_freq_hz']:.2f} | {e['cab_median_hz']:.2f} {z['cab_median_hz']:.2f}"
              f" | {e['ref_rms_fps2']:.3f}")
    rs = results["fc1", "engage"]
    freq_rank = sorted(presets_of("fc1"), key=lambda n: -rs[n]["rms_freq_hz"])
    print("least-damped pitch-loop mode at trim (closed_loop_poles):")
    for n in presets_of("fc1"):
        w, zt = least_damped_pitch_mode(n)
        print(f"  {n:10s} omega {w:.2f} rad/s ({w / (2 * np.pi):.2f} Hz), zeta {zt:.3f}")
    print(f"rms frequency rank of fc1/af2-2 (1 = highest): {freq_rank.index('fc1/af2-2') + 1} of {len(freq_rank)}")
    oscillatory = freq_rank.index("fc1/af2-2") == 0

    print("\n## Table 5.7 / Sec. 5.5.1: AF2 rated poorly at FC I (rank among the 10 FC I presets, 1 = best)")
    names = presets_of("fc1")
    keys = (("corr_ac_meas", -1), ("corr_az", -1), ("perceived_err_rms", 1), ("false_cue_frac", 1),
            ("jerk_rms", 1), ("limit_time_frac", 1))
    bottom = []
    for key in keys:
        k, sign = key
        val = {n: (rs[n][k] if k in rs[n] else rs[n]["metrics"][k]) for n in names}
        order = sorted(names, key=lambda n: sign * val[n])
        ranks = {n: order.index(n) + 1 for n in names}
        print(f"  {k:18s}: af2-1 {ranks['fc1/af2-1']} ({val['fc1/af2-1']:.3g}), af2-2 {ranks['fc1/af2-2']} "
              f"({val['fc1/af2-2']:.3g}); best {order[0]} ({val[order[0]]:.3g})")
        bottom.append(min(ranks["fc1/af2-1"], ranks["fc1/af2-2"]) > len(names) / 2)
    print(f"metrics ranking both AF2 in the lower half: {sum(bottom)} of {len(bottom)}")
    return [oscillatory, sum(bottom) > len(bottom) / 2]


def section_phase(results) -> None:
    """Sec. 5.4.3-5.4.4: phase between commanded and measured; AF2-1's aircraft/simulator match at FC II."""
    print("\n## Sec. 5.4.3-5.4.4: lag of measured behind commanded (lag_cmd_meas_ms), rated-1 configurations")
    for fc in ("fc1", "fc2"):
        rs = results[fc, "engage"]
        row = [f"{n.split('/')[1]} {float(rs[n]['metrics']['lag_cmd_meas_ms']):.0f}" for n in presets_of(fc)
               if preset_rating(n) == 1]
        print(f"  {fc}: " + ", ".join(row) + " ms")
    rs = results["fc2", "engage"]
    rated = [n for n in presets_of("fc2") if preset_rating(n) == 1]
    order = sorted(rated, key=lambda n: -rs[n]["corr_ac_meas"])
    print("  fc2 rated 1, r(aircraft, measured) whole | last 60 s: " + ", ".join(
        f"{n.split('/')[1]} {rs[n]['corr_ac_meas']:.3f} | {rs[n]['corr_ac_meas_last']:.3f}" for n in order))


def section_qbar(hists) -> bool:
    """Sec. 4.4.5: higher dynamic pressure, larger accelerations for the same task."""
    print("\n## Sec. 4.4.5: higher qbar, larger a_z (shipped histories)")
    out = []
    for label, sel in (("whole flight", None), ("last 60 s", "last")):
        s = {}
        for fc, (h, last) in hists.items():
            az = h["az_fps2"] if sel is None else h["az_fps2"][last]
            s[fc] = float(az.std())
        q = {fc: float(h["qbar_psf"].mean()) for fc, (h, _) in hists.items()}
        print(f"  {label}: a_z std FC I {s['fc1']:.2f}, FC II {s['fc2']:.2f} ft/s^2, ratio {s['fc2'] / s['fc1']:.2f}"
              f" (qbar {q['fc1']:.0f} / {q['fc2']:.0f} psf)")
        out.append(s["fc2"] > s["fc1"])
    return all(out)


METRICS_TABLE = ("corr_az", "gain_az", "lag_az_ms", "corr_cmd_meas", "meas_over_cmd", "gain_1rad", "phase_1rad_deg",
                 "perceived_err_rms", "false_cue_frac", "limit_time_frac", "max_pitch_deg", "jerk_rms")


def metrics_table(rs: dict, names) -> None:
    """docs/metrics.md's fc1 table (run_metrics of each replay, default core and plant)."""
    print("\n## docs/metrics.md fc1 table (replay of maneuvers/histories/fc1.csv, default core and plant)")
    print("| preset | " + " | ".join(METRICS_TABLE) + " |")
    print("|---|" + "---|" * len(METRICS_TABLE))
    for n in names:
        m = rs[n]["metrics"]
        print(f"| {n} | " + " | ".join(f"{float(m[k]):.3g}" for k in METRICS_TABLE) + " |")


def main() -> None:
    results, hists = {}, {}
    for fc in ("fc1", "fc2"):
        names = presets_of(fc) + ["final"]
        for mode in MODES:
            results[fc, mode], h, last = run(fc, mode, names)
        hists[fc] = (h, last)
    noisy, _, _ = run("fc1", "engage", presets_of("fc1"), sensor={"noise_v_rms": NOISE_V_RMS})
    agree = section_551(results, hists)
    agree.append(section_542(results))
    agree += section_af2_fc1(results, noisy)
    section_phase(results)
    agree.append(section_qbar(hists))
    metrics_table(results["fc1", "engage"], presets_of("fc1") + ["final"])
    print(f"\nrows reproduced (5.5.1 AF1 aircraft/sim, 5.5.1 CW cmd/meas, 5.4.2 measured below commanded, "
          f"AF2-2 oscillatory, AF2 poor at FC I, qbar): {agree}")
    print(f"claims_reproduced={sum(agree)}")


if __name__ == "__main__":
    main()
