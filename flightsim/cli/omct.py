"""``flightsim omct``: the objective motion cueing test of a configuration and its plant.

Imports the standard library and typer only at start; the core, numpy and
matplotlib load inside the command.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

TESTS_HELP = "heave, roll, surge_pitch, sway_roll"  # flightsim.fidelity.omct.TEST_NAMES (a test checks), kept here for a fast --help
PLANTS = "rigid-beam, identified or lti"

OMCT_EPILOG = """\b
Examples:
  flightsim omct --config final --out omct/
  flightsim omct --config fc1/cw-1 --test heave --json
  flightsim omct --config final --set tilt.enabled=true --plant lti
"""


def run_omct_cmd(config: str, plant: str | None, settings: list[str], tests: list[str], qbar_psf: float | None,
                 out: Path | None, as_json: bool) -> None:
    """The ``omct`` command."""
    from flightsim.fidelity import omct
    from flightsim.inputs import load_configs
    from flightsim.replay import with_plant
    from cueing.plant.config import PLANT_MODELS

    unknown = [t for t in tests if t not in omct.TEST_NAMES]
    if unknown:
        raise FlightsimError(f"--test {unknown[0]!r}: unknown test (choose from {', '.join(omct.TEST_NAMES)})")
    if plant is not None and plant not in PLANT_MODELS:
        raise FlightsimError(f"--plant: unknown plant {plant!r} (the OMCT needs a plant: {', '.join(PLANT_MODELS)})")
    if out is not None:
        from flightsim.cli.common import check_output

        check_output(out, "--out", folder=True, parents=True)
    (cfg,) = load_configs([config], settings)
    if qbar_psf is not None:
        lo, hi = cfg.safety.qbar_min_psf, cfg.safety.qbar_max_psf
        if not lo <= qbar_psf <= hi:  # outside it the core holds q-bar as implausible: no response to test
            raise FlightsimError(f"--qbar {qbar_psf:g}: outside the cueing input envelope, {lo:g} to {hi:g} psf "
                                 "(safety.qbar_min_psf, safety.qbar_max_psf)")
    cfg = with_plant(cfg, plant, None)
    rows = omct.run_omct(cfg, tests or omct.TEST_NAMES, qbar_psf)
    qbar = cfg.schedule.qbar_lo_psf if qbar_psf is None else qbar_psf
    written = []
    if out is not None:
        from maneuvers.atomic import AtomicFile
        from flightsim import interrupts

        from flightsim.cli.common import make_folders, remove_if_empty

        created = make_folders(out)
        files = []
        try:
            files = [AtomicFile(out / "omct.csv"), AtomicFile(out / "omct.png")]
            files[0].write(omct.to_csv(rows).encode())
            omct.bode_plot(rows, files[1].file, title=f"OMCT of {cfg.name} ({cfg.plant.model}, {qbar:g} psf)")
            with interrupts.held():
                written = [f.commit() for f in files]
        finally:
            for f in files:
                f.discard()
            remove_if_empty(created)  # nothing written: no folder left behind
    if as_json:
        print(json.dumps({"config": cfg.name, "plant": cfg.plant.model, "qbar_psf": qbar,
                          "rows": [{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                    for k, v in r.items()} for r in rows]}, indent=1))
        return
    _print_table(cfg, qbar, rows, written)


def _print_table(cfg, qbar: float, rows: list[dict], written: list[Path]) -> None:
    from rich import box
    from rich.console import Console
    from rich.table import Table

    console = Console(highlight=False, soft_wrap=True)  # a path or setting stays on one line
    names = list(dict.fromkeys(r["test"] for r in rows))
    grid = Table(title=f"OMCT of {cfg.name} with the {cfg.plant.model} plant at {qbar:g} psf",
                 caption="gain / phase (deg) per test; gain: the cab's amplitude over the aircraft's, in like units "
                         "(heave, tilt: ft/s² per ft/s²; roll: cab roll angle per aircraft roll angle, deg per deg); "
                         "* = an axis touched a clamp or stop during the fit",
                 box=box.SIMPLE_HEAD)
    grid.add_column("rad/s", justify="right", no_wrap=True, min_width=6)
    for n in names:
        grid.add_column(n, justify="right", no_wrap=True)
    for w in dict.fromkeys(r["omega_rad_s"] for r in rows):
        cells = []
        for n in names:
            r = next(r for r in rows if r["test"] == n and r["omega_rad_s"] == w)
            phase = "—" if math.isnan(r["phase_deg"]) else f"{r['phase_deg']:+.1f}"
            cells.append(f"{r['gain']:.4g} / {phase}{' *' if r['limited'] else ''}")
        grid.add_row(f"{w:.3f}", *cells)
    console.print(grid)
    if not cfg.tilt.enabled and any(n in ("surge_pitch", "sway_roll") for n in names):
        console.print("note: tilt coordination is off in this configuration (tilt.enabled = false): "
                      "its paths have no response; try --set tilt.enabled=true")
    for p in written:
        console.print(f"wrote {p}")


def omct_cmd(
    config: Annotated[str, typer.Option("--config", "-c", metavar="PRESET|FILE.toml",
                                        help="Preset name or TOML file.")] = "final",
    plant: Annotated[Optional[str], typer.Option(metavar="MODEL", show_default="the configuration's own",
                                                 help=f"Plant model: {PLANTS}.")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", "-s", metavar="NAME=VALUE",
                                                      help="Override a setting, e.g. tilt.enabled=true.")] = None,
    test: Annotated[Optional[list[str]], typer.Option(metavar="NAME", show_default="all",
                                                      help=f"Test to run ({TESTS_HELP}); repeatable.")] = None,
    qbar: Annotated[Optional[float], typer.Option("--qbar", metavar="PSF",
                                                  show_default="the schedule's lower breakpoint, 134",
                                                  help="Dynamic pressure the gain schedule runs at.")] = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", metavar="DIR",
                                                help="Folder for omct.csv and the Bode plot omct.png.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the rows as JSON instead of a table.")] = False,
) -> None:
    """Objective motion cueing test: gain and phase of the configuration with its plant at the
    ICAO 9625 OMCT frequencies (0.1 to 15.85 rad/s)."""
    run_omct_cmd(config, plant, set_ or [], test or [], qbar, out, as_json)


def register(app: typer.Typer) -> None:
    """Add ``omct``."""
    app.command("omct", epilog=OMCT_EPILOG)(omct_cmd)
