"""``flightsim design``: P and PI acceleration-feedback gains by root locus (thesis Section 4.2)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

SLOW_POLE_RAD_S = 20.0  # the plant's own closed-loop poles printed: those of the cueing band, below the servo mode

DESIGN_EPILOG = """\b
Examples:
  flightsim design
  flightsim design --thesis --json
  flightsim design --thesis --plot design.png
  flightsim design --config fc1/af1-1 --set plant.model=identified
  flightsim design --config fitted.toml --zeta 0.8 --pi-zero -2
"""


def design_cmd(
    thesis: Annotated[bool, typer.Option("--thesis", help="The thesis's own case: App. B ClassicalPI.m, eq. 4.7.")]
        = False,
    config: Annotated[Optional[str], typer.Option(
        "--config", "-c", metavar="PRESET|FILE.toml",
        help="Configuration whose AF loop and plant are designed for (default: final).")] = None,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", "-s", metavar="NAME=VALUE", help="Override a setting, e.g. heave.tau_il_s=0.15.")] = None,
    zeta: Annotated[float, typer.Option(help="Target damping ratio of the dominant pair.")] = 0.707,
    pi_zero: Annotated[float, typer.Option(
        metavar="S", help="PI compensator zero s = -K_I/K_P (negative), e.g. --pi-zero=-3.1.")] = -3.1,
    plot: Annotated[Optional[Path], typer.Option(
        metavar="FILE.png", help="Root loci, step and sine responses (Figs. 4.5-4.12).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
) -> None:
    """P and PI feedback gains by root locus for a damping ratio (thesis Section 4.2, eqs 4.6-4.10)."""
    run_design(thesis, config, set_ or [], zeta, pi_zero, plot, as_json)


def run_design(thesis: bool, config: str | None, settings: list[str], zeta: float, pi_zero: float,
               plot: Path | None, as_json: bool) -> dict:
    if plot is not None:
        if plot.suffix.lower() != ".png":
            raise FlightsimError(f"--plot {plot}: the plot is written as PNG; name it *.png")
        from flightsim.cli.common import check_output

        check_output(plot, "--plot")
    if thesis and (settings or config is not None):
        given = "--config" if config is not None else "--set"
        raise FlightsimError(f"{given}: --thesis runs the thesis's own loop (App. B ClassicalPI.m); it takes no "
                             "--config or --set")
    from flightsim.design import root_locus as D

    if thesis:
        loop = D.thesis_loop()
        cfg = None
    else:
        from cueing.presets import load_config

        cfg = load_config(config or "final", settings)
        if not cfg.heave.feedback:
            raise FlightsimError(f"configuration '{cfg.name}': heave.algorithm = {cfg.heave.algorithm} has no "
                                 "acceleration feedback to design (use AF1 or AF2)")
        loop = D.config_loop(cfg)
    d = D.design(loop, zeta, pi_zero)
    result = _result(d, cfg)
    if cfg is not None:
        result["plant_poles_p"] = D.plant_poles(cfg, result["config_gains"]["kp_p"])
    if plot is not None:
        from maneuvers.atomic import AtomicFile

        with AtomicFile(plot) as f:
            D.plot(d, f.file, f"design: {loop.source}", config_units=cfg is not None)
    if as_json:
        typer.echo(json.dumps(result, indent=2, allow_nan=True))
    else:
        _print(result)
        if plot is not None:
            typer.echo(f"wrote {plot}")
    return result


def _tf_dict(sys) -> dict:
    from flightsim.design.root_locus import tf_coeffs

    num, den = tf_coeffs(sys)
    return {"num": [float(c / den[0]) for c in num], "den": [float(c / den[0]) for c in den]}


def _result(d, cfg) -> dict:
    from flightsim.design.root_locus import pole_table

    r = {
        "source": d.loop.source,
        "plant_model": d.loop.plant_model,
        "plant_tf": {"num": [float(c) for c in d.loop.plant_tf[0]], "den": [float(c) for c in d.loop.plant_tf[1]]},
        "normalisation": d.loop.normalisation,
        "final_value": d.loop.final_value,
        "open_loop_raw": _tf_dict(d.loop.raw),
        "open_loop_reduced": _tf_dict(d.loop.reduced),
        "open_loop": _tf_dict(d.loop.normalised),
        "zeta": d.zeta,
        "pi_zero": d.pi_zero,
        "kp_p": d.kp_p,
        "kp_pi": d.kp_pi,
        "ki_pi": d.ki_pi,
        "closed_loop_dc": d.closed_loop_dc,
        "closed_loop_dc_pi": d.closed_loop_dc_pi,
        "poles_p": pole_table(d.closed_p),
        "poles_pi": pole_table(d.closed_pi),
        "gains_at_zeta_p": d.crossings_p,
        "gains_at_zeta_pi": d.crossings_pi,
        "config_gains": None if cfg is None else d.config_gains(),
    }
    if cfg is not None:
        r["config"] = cfg.name
    return r


def _print(r: dict) -> None:
    from flightsim.design.sysid import polynomial_text

    def poles(rows):
        return ", ".join(f"{p['re']:.4g}" + (f" ± {p['im']:.4g}j (zeta {p['zeta']:.3f})" if p["im"] > 0 else "")
                         for p in rows)

    ol = r["open_loop"]
    pt = r["plant_tf"]
    lines = [f"design for {r['source']}",
             f"plant model: {r['plant_model']}:",
             "   H(s) = (" + polynomial_text(pt["num"]) + ") / (" + polynomial_text(pt["den"]) + ")   "
             "[accelerometer V per pitch command V]",
             f"normalisation: {r['normalisation']}; final value {r['final_value']:.6g}",
             "open loop L(s) = (" + polynomial_text(ol["num"]) + ") / (" + polynomial_text(ol["den"]) + ")",
             f"P  (zeta {r['zeta']:g}): K_p = {r['kp_p']:.4g}; closed-loop DC {r['closed_loop_dc']:.4f}",
             f"   closed-loop poles: {poles(r['poles_p'])}",
             f"PI (zero {r['pi_zero']:g}): K_p = {r['kp_pi']:.4g}, K_i = {r['ki_pi']:.4g}; closed-loop DC "
             f"{r['closed_loop_dc_pi']:.4f}",
             f"   closed-loop poles: {poles(r['poles_pi'])}"]
    g = r["config_gains"]
    if r["final_value"] < 0.0:
        lines.append("note: the final value is negative: the configuration's loop has the positive-feedback sense, "
                     "so its gains would be negative (check limits.pitch_v_per_deg and the plant's sign)")
    if g is not None:
        lines.append(f"as configuration '{r['config']}' gains: P heave.kp = {g['kp_p']:.4g}; "
                     f"PI heave.kp = {g['kp_pi']:.4g}, heave.ki_per_s = {g['ki_pi']:.4g}")
        slow = [p for p in r["plant_poles_p"] if p["wn_rad_s"] < SLOW_POLE_RAD_S]
        lines.append(f"the plant's own full model in the loop at P heave.kp = {g['kp_p']:.4g}: closed-loop poles "
                     f"below {SLOW_POLE_RAD_S:g} rad/s {poles(slow) or 'none'}")
    typer.echo("\n".join(lines))


def register(app: typer.Typer) -> None:
    """Add ``design``."""
    app.command("design", epilog=DESIGN_EPILOG)(design_cmd)
