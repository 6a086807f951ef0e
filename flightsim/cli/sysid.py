"""``flightsim sysid``: identify the pitch accelerometer path (thesis Sections 3.3, 3.4)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

MODELS = ("rigid-beam", "identified", "lti")  # cueing.plant.PLANT_MODELS (a test checks), kept here for --help
TABLE_SUFFIXES = (".csv", ".mcap")
MODEL_DELAY_FRAMES = 0.5  # command held over the frame, output sampled at its end

SYSID_EPILOG = """\b
Examples:
  flightsim sysid rigid-beam --plot sysid.png
  flightsim sysid identified --json
  flightsim sysid rigid-beam --set plant.pitch_zeta=0.4 --out fitted.toml
  flightsim replay fc1 --config fitted.toml
  flightsim sysid recorded.csv --input-column pitch_cmd_v --output-column accel_meas_v
"""


def _band(text: str) -> tuple[float, float]:
    lo, sep, hi = text.partition(",")
    try:
        if not sep:
            raise ValueError
        return float(lo), float(hi)
    except ValueError:
        raise FlightsimError(f"--band {text!r}: write LOW,HIGH in Hz, e.g. 0.1,25") from None


def _check_png(path: Optional[Path], what: str) -> None:
    if path is not None and path.suffix.lower() != ".png":
        raise FlightsimError(f"{what} {path}: the plot is written as PNG; name it *.png")


def sysid_cmd(
    source: Annotated[str, typer.Argument(
        metavar="MODEL|FILE", help=f"Plant model to excite ({', '.join(MODELS)}) or a recorded table (.csv/.mcap).")]
        = "rigid-beam",
    config: Annotated[str, typer.Option("--config", "-c", metavar="PRESET|FILE.toml",
                                        help="Configuration whose plant is excited.")] = "final",
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", "-s", metavar="NAME=VALUE", help="Override a setting, e.g. plant.pitch_zeta=0.4.")] = None,
    band: Annotated[str, typer.Option(metavar="LOW,HIGH", help="Excitation and fit band (Hz).")] = "0.1,25",
    amplitude_v: Annotated[float, typer.Option(help="RMS of the pitch command noise (V).")] = 0.01,
    duration_s: Annotated[float, typer.Option(help="Length of the excitation (s).")] = 120.0,
    seed: Annotated[int, typer.Option(help="Seed of the excitation noise.")] = 0,
    rate_hz: Annotated[float, typer.Option(help="Sample rate of the model run (Hz).")] = 1000.0,
    segment_s: Annotated[float, typer.Option(help="Welch segment length (s): resolution 1/segment.")] = 10.0,
    order: Annotated[Optional[int], typer.Option(
        metavar="N", show_default="chosen by Akaike's criterion", help="Denominator order of the fit.")] = None,
    num_order: Annotated[Optional[int], typer.Option(
        metavar="M", show_default="N with --order, else chosen", help="Numerator order of the fit.")] = None,
    origin_zeros: Annotated[int, typer.Option(
        metavar="K", help="Zeros held exactly at s = 0 (2: accelerometer on a position servo; thesis H_xy: 1).")] = 0,
    input_column: Annotated[str, typer.Option(help="Command column of a table.")] = "pitch_cmd_v",
    output_column: Annotated[str, typer.Option(help="Response column of a table.")] = "accel_meas_v",
    delay_frames: Annotated[Optional[float], typer.Option(
        show_default="0.5 for a model, 0 for a table", help="Sampling delay removed from H1 (frames).")] = None,
    plot: Annotated[Optional[Path], typer.Option(metavar="FILE.png", help="Bode plot of data, fit, coherence.")] = None,
    out: Annotated[Optional[Path], typer.Option(
        metavar="FILE.toml", help="Write the fit as a configuration with an 'lti' plant (for --config).")] = None,
    record: Annotated[Optional[Path], typer.Option(
        metavar="FILE.csv|mcap", help="Write the model run's command and response as a table.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
) -> None:
    """Excite a plant with band-limited noise, estimate H1 and coherence, fit a transfer function."""
    run_sysid(source, config, set_ or [], _band(band), amplitude_v, duration_s, seed, rate_hz, segment_s, order,
              num_order, origin_zeros, input_column, output_column, delay_frames, plot, out, record, as_json)


def run_sysid(source, config, settings, band, amplitude_v, duration_s, seed, rate_hz, segment_s, order,
              num_order, origin_zeros, input_column, output_column, delay_frames, plot, out, record,
              as_json) -> dict:
    is_table = Path(source).suffix.lower() in TABLE_SUFFIXES
    if not is_table and source not in MODELS:
        raise FlightsimError(f"sysid {source!r}: not a plant model ({', '.join(MODELS)}) nor a .csv/.mcap table")
    _check_png(plot, "--plot")
    if out is not None and out.suffix.lower() != ".toml":
        raise FlightsimError(f"--out {out}: the fitted plant is written as a configuration; name it *.toml")
    if record is not None and (is_table or record.suffix.lower() not in TABLE_SUFFIXES):
        raise FlightsimError(f"--record {record}: records a model run, as .csv or .mcap")
    from flightsim.cli.common import check_output

    for path, what in ((plot, "--plot"), (out, "--out"), (record, "--record")):
        if path is not None:
            check_output(path, what)
    for name, v in (("--amplitude-v", amplitude_v), ("--duration-s", duration_s), ("--rate-hz", rate_hz),
                    ("--segment-s", segment_s)):
        if not v > 0.0 or v != v or v == float("inf"):
            raise FlightsimError(f"{name}: must be a positive finite number, got {v!r}")
    if seed < 0:
        raise FlightsimError(f"--seed: must be zero or positive, got {seed}")
    if order is not None and not 1 <= order <= 8:
        raise FlightsimError(f"--order {order}: must be 1 to 8 (the 'lti' plant's largest order)")
    if num_order is not None and order is None:
        raise FlightsimError("--num-order needs --order")

    import numpy as np

    from flightsim.design import sysid

    most = sysid.MAX_DEN_ORDER if order is None else order
    if not 0 <= origin_zeros <= most:
        raise FlightsimError(f"--origin-zeros {origin_zeros}: must be 0 to {most} "
                             + ("(--order)" if order is not None else "(the largest order the fit chooses)"))
    if num_order is not None and not origin_zeros <= num_order <= order:
        raise FlightsimError(f"--num-order {num_order}: must be between --origin-zeros {origin_zeros} and "
                             f"--order {order} (a proper model)")
    if not is_table:
        sysid.check_band(band, 1.0 / rate_hz)
        sysid.check_segments(int(round(duration_s * rate_hz)), 1.0 / rate_hz, segment_s)

    truth = None
    if is_table:
        from maneuvers.io import read_history

        table = read_history(source, require=(input_column, output_column))
        t = table["t_s"]
        dt_s = float(np.median(np.diff(t)))
        u, y = np.asarray(table[input_column]), np.asarray(table[output_column])
        delay = 0.0 if delay_frames is None else delay_frames
        label = f"{source} ({input_column} -> {output_column})"
        limited = None
    else:
        from cueing.presets import load_config

        settings = list(settings) + [f"plant.model={source}"]
        plant_cfg = load_config(config, settings).plant
        dt_s = 1.0 / rate_hz
        n = int(round(duration_s * rate_hz))
        sysid.check_band(band, dt_s)
        u = sysid.band_noise(n, dt_s, band, amplitude_v, seed)
        run = sysid.excite_plant(plant_cfg, u, dt_s)
        if run.rate_limited_frames or run.travel_limited_frames:
            what = (f"its rate limit ({plant_cfg.pitch_rate_max_dps:g} deg/s) in {run.rate_limited_frames}"
                    if run.rate_limited_frames else f"a travel stop in {run.travel_limited_frames}")
            raise FlightsimError(f"--amplitude-v {amplitude_v:g}: the excitation drove the pitch servo into {what} "
                                 f"of {n} frames, where the plant is not linear; lower --amplitude-v")
        y = run.accel_meas_v
        delay = MODEL_DELAY_FRAMES if delay_frames is None else delay_frames
        label = f"plant '{source}'" + (f" with {', '.join(settings[:-1])}" if settings[:-1] else "")
        from cueing.plant import build_plant

        truth = build_plant(plant_cfg, dt_s).pitch_accel_tf()
    ident = sysid.identify(u, y, dt_s, band, segment_s, order, num_order, delay, origin_zeros)
    if out is not None and not np.all(ident.fit.poles.real < 0.0):
        raise FlightsimError(f"--out {out}: the fit has an unstable pole; not written as a plant")
    result = _result(ident, label, truth)
    from maneuvers.atomic import AtomicFile

    if record is not None:
        from maneuvers.frames import FrameTable
        from maneuvers.io import write_frames

        write_frames(record, FrameTable({"t_s": dt_s * np.arange(1, u.size + 1), "pitch_cmd_v": u,
                                         "accel_meas_v": y}))
    if plot is not None:
        with AtomicFile(plot) as f:
            sysid.bode_plot(ident, f.file, f"sysid of {label}", truth)
    if out is not None:
        with AtomicFile(out) as f:
            f.write(sysid.plant_toml(ident.fit, label).encode())
    if as_json:
        typer.echo(json.dumps(result, indent=2, allow_nan=True))
    else:
        _print(result, ident)
        for path in (plot, out, record):
            if path is not None:
                typer.echo(f"wrote {path}")
    return result


def _result(ident, label, truth) -> dict:
    import numpy as np

    from flightsim.design import sysid

    fit = ident.fit
    r = {
        "source": label,
        "band_hz": list(ident.band_hz),
        "dt_s": ident.dt_s,
        "delay_frames": ident.delay_frames,
        "n_averages": ident.response.n_averages,
        "bins_in_band": int(np.count_nonzero((ident.response.f_hz >= ident.band_hz[0])
                                             & (ident.response.f_hz <= ident.band_hz[1]))),
        "bins_used": int(np.count_nonzero(ident.usable)),
        "coherence_min": sysid.COHERENCE_MIN,
        "order": {"num": len(fit.num) - 1, "den": len(fit.den) - 1, "origin_zeros": fit.origin_zeros,
                  "criterion": ident.criterion},
        "num": [float(c) for c in fit.num],
        "den": [float(c) for c in fit.den],
        "poles": sysid.modes(fit.poles),
        "zeros": sysid.modes(np.roots(fit.num)) if len(fit.num) > 1 else [],
        "fit_rel_rms": sysid.relative_error(ident),
        "candidates": ident.candidates,
        "set": sysid.plant_assignments(fit),
    }
    if truth is not None:
        r["model"] = {"num": [float(c) for c in truth[0]], "den": [float(c) for c in truth[1]],
                      "poles": sysid.modes(np.roots(truth[1]))}
    return r


def _print(r: dict, ident) -> None:
    from flightsim.design.sysid import polynomial_text

    lines = [f"sysid of {r['source']}: {r['bins_used']} of {r['bins_in_band']} bins in "
             f"{r['band_hz'][0]:g}-{r['band_hz'][1]:g} Hz with coherence >= {r['coherence_min']}, "
             f"{r['n_averages']} averages",
             f"order: num {r['order']['num']} (zeros held at s = 0: {r['order']['origin_zeros']}), den "
             f"{r['order']['den']}; {r['order']['criterion']}", "",
             "H(s) = " + polynomial_text(ident.fit.num), "       " + "-" * 40,
             "       " + polynomial_text(ident.fit.den), "",
             f"{'pole':>26}  {'wn (rad/s)':>10}  {'zeta':>7}"]
    for p in r["poles"]:
        txt = f"{p['re']:.4g}" + (f" ± {p['im']:.4g}j" if p["im"] > 0 else "")
        lines.append(f"{txt:>26}  {p['wn_rad_s']:>10.4g}  {p['zeta']:>7.4f}")
    if "model" in r:
        lines.append("model's own poles: " + ", ".join(
            f"wn {p['wn_rad_s']:.4g} zeta {p['zeta']:.4f}" for p in r["model"]["poles"]))
    lines.append(f"fit error: {100 * r['fit_rel_rms']:.3g} % RMS of |H_fit/H1 - 1| over the used bins")
    lines.append("as a plant: --set " + " --set ".join(r["set"]))
    typer.echo("\n".join(lines))


def register(app: typer.Typer) -> None:
    """Add ``sysid``."""
    app.command("sysid", epilog=SYSID_EPILOG)(sysid_cmd)
