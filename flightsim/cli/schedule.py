"""``flightsim schedule``: a q-bar gain schedule as a configuration fragment (thesis Section 5.5.2)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

SCHEDULE_EPILOG = """\b
Examples:
  flightsim schedule --anchor 134:2.5 --anchor 411:0.6 --plot schedule.png
  flightsim schedule --anchor 134:fc1.json --anchor 411:fc2.json --out sched.toml
  flightsim replay fc1 --config sched.toml
"""


def schedule_cmd(
    anchor: Annotated[Optional[list[str]], typer.Option(
        metavar="QBAR:GAIN", show_default="134:2.5 and 411:0.6 (the thesis's)",
        help="Anchor point (psf : gain); twice. GAIN may be a `flightsim design --json` file.")] = None,
    gain: Annotated[str, typer.Option(metavar="kp|sc2", help="Scheduled gain: kp (AF) or sc2 (CW).")] = "kp",
    design_gain: Annotated[str, typer.Option(
        metavar="p|pi", help="Which designed K_p an anchor's .json supplies: the P or the PI design.")] = "p",
    exact: Annotated[bool, typer.Option(
        "--exact", help="The exact line (default: the listing's rounded 1.484/0.484-style constants).")] = False,
    base: Annotated[Optional[str], typer.Option(metavar="PRESET", help="Write `base = PRESET` into the file.")]
        = None,
    out: Annotated[Optional[Path], typer.Option(metavar="FILE.toml", help="Write the configuration file.")] = None,
    plot: Annotated[Optional[Path], typer.Option(metavar="FILE.png", help="Plot the schedule (Fig. 5.27).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the schedule as JSON.")] = False,
) -> None:
    """Build the thesis's gain schedule from two anchors; print or write it as a configuration (--config)."""
    run_schedule(anchor, gain, design_gain, exact, base, out, plot, as_json)


def run_schedule(anchors: list[str] | None, gain: str, design_gain: str, exact: bool, base: str | None,
                 out: Path | None, plot: Path | None, as_json: bool) -> dict:
    """The ``schedule`` command; no anchors: the thesis's (the defaults of ``cueing.config.ScheduleConfig``)."""
    from flightsim.cli.common import check_output
    from flightsim.design.schedule import Schedule, parse_anchor

    if anchors is None:
        from cueing.config import ScheduleConfig

        d = ScheduleConfig()
        lo, hi = (d.kp_lo, d.kp_hi) if gain == "kp" else (d.sc2_lo, d.sc2_hi)
        anchors = [f"{d.qbar_lo_psf!r}:{lo!r}", f"{d.qbar_hi_psf!r}:{hi!r}"]

    if base is not None:
        from cueing.presets import preset_names

        if base not in preset_names():
            raise FlightsimError(f"--base {base!r}: not a preset (a configuration file's base is a preset name; "
                                 "see flightsim presets)")
    if design_gain not in ("p", "pi"):
        raise FlightsimError(f"--design-gain {design_gain!r}: choose p or pi")
    if len(anchors) != 2:
        raise FlightsimError(f"--anchor: the core's schedule is one line through two anchors; got {len(anchors)}")
    if out is not None and out.suffix.lower() != ".toml":
        raise FlightsimError(f"--out {out}: the schedule is written as a configuration; name it *.toml")
    if plot is not None and plot.suffix.lower() != ".png":
        raise FlightsimError(f"--plot {plot}: the plot is written as PNG; name it *.png")
    for path, what in ((out, "--out"), (plot, "--plot")):
        if path is not None:
            check_output(path, what)
    (q1, g1), (q2, g2) = sorted(parse_anchor(a, design_gain) for a in anchors)
    sch = Schedule(q1, g1, q2, g2, gain, not exact)
    _check_sign(sch, anchors)
    text = sch.toml(base)
    # the file must load as a configuration: validate it before anything is written
    _validate(text, base)
    from maneuvers.atomic import AtomicFile

    if plot is not None:
        from flightsim.design.schedule import plot as draw

        with AtomicFile(plot) as f:
            draw(sch, f.file)
    if out is not None:
        with AtomicFile(out) as f:
            f.write(text.encode())
    a, b = sch.coefficients()
    result = {"schedule": sch.mapping(), "coefficients": {"a": a, "b": b},
              "zero_crossing_psf": sch.zero_crossing_psf(), "toml": text}
    if as_json:
        typer.echo(json.dumps(result, indent=2))
    else:
        if out is None:  # the configuration on stdout; written to --out, it is not repeated
            typer.echo(text, nl=False)
        for path in (out, plot):
            if path is not None:
                typer.echo(f"wrote {path}")
    return result


def _check_sign(sch, anchors: list[str]) -> None:
    """Refuse a rising schedule whose line, continued below its lower anchor, is negative at a q-bar the core
    takes (from ``cueing.constants.QBAR_MIN_PSF``): a negative gain feeds back with the wrong sign."""
    from cueing.constants import QBAR_MIN_PSF

    if sch(QBAR_MIN_PSF) < -1e-9 * max(sch.gain_lo, sch.gain_hi):
        raise FlightsimError(
            f"--anchor {' --anchor '.join(anchors)}: the gain rises with q-bar, and the line the core continues "
            f"below {sch.qbar_lo_psf:g} psf reaches 0 at {sch.zero_crossing_psf():.4g} psf and is negative below "
            f"it (feedback of the wrong sign), inside the q-bar the core takes (from {QBAR_MIN_PSF:g} psf); "
            "give the lower q-bar the higher gain, as the thesis's 134:2.5 and 411:0.6")


def _validate(text: str, base: str | None) -> None:
    import tomllib

    from cueing.config import CueingConfig
    from cueing.presets import config_mapping
    from cueing.typedconfig import from_mapping, merge

    data = tomllib.loads(text)
    data.pop("base", None)
    if base is not None:
        data = merge(config_mapping(base), data)
    from_mapping(CueingConfig, data, source="schedule")


def register(app: typer.Typer) -> None:
    """Add ``schedule``."""
    app.command("schedule", epilog=SCHEDULE_EPILOG)(schedule_cmd)
