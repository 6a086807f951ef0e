"""``flightsim trim``: trim an aircraft at one condition, or sweep the envelope."""

from __future__ import annotations

import json
from typing import Optional

import typer

from flightsim.errors import FlightsimError

SWEEP_KTAS = tuple(range(150, 501, 50))
SWEEP_ALT_FT = tuple(range(0, 25001, 5000))

# (field, label, format) of the human-readable table, in order.
_ROWS = (
    ("alpha_deg", "alpha [deg]", "{:.3f}"),
    ("theta_deg", "theta [deg]", "{:.3f}"),
    ("stab_deg", "stabilator [deg]", "{:.3f}"),
    ("pitch_trim_norm", "pitch trim [-1..1]", "{:.4f}"),
    ("throttle_norm", "throttle [0..1]", "{:.4f}"),
    ("thrust_lbs", "thrust [lbf]", "{:.0f}"),
    ("mil_thrust_lbs", "military thrust here [lbf]", "{:.0f}"),
    ("qbar_psf", "qbar [psf]", "{:.2f}"),
    ("mach", "Mach", "{:.4f}"),
    ("kcas", "KCAS", "{:.1f}"),
    ("ax_fps2", "a-pilot-x [ft/s^2]", "{:+.3f}"),
    ("ay_fps2", "a-pilot-y [ft/s^2]", "{:+.3f}"),
    ("az_fps2", "a-pilot-z [ft/s^2]", "{:+.3f}"),
)


def sweep(aircraft: str, ktas_list=SWEEP_KTAS, alt_list_ft=SWEEP_ALT_FT,
          gamma_deg: float = 0.0) -> list[dict]:
    """Trim over a grid; one dict per point with ``trimmed`` and either the
    trim result's fields or the ``reason`` it cannot trim."""
    from flightsim.aero.fdm import FDM

    fdm = FDM(aircraft)
    out = []
    for alt in alt_list_ft:
        for ktas in ktas_list:
            try:
                res = fdm.trim(float(ktas), float(alt), gamma_deg)
                out.append({"trimmed": True, **res.to_dict()})
            except FlightsimError as exc:
                out.append({"trimmed": False, "aircraft": aircraft, "ktas": float(ktas),
                            "alt_ft": float(alt), "reason": str(exc)})
    return out


def _print_one(res, console) -> None:
    from rich.markup import escape
    from rich.table import Table

    t = Table(title=f"{res.aircraft} trimmed at {res.ktas:g} KTAS / {res.alt_ft:g} ft"
                    + (f" / gamma {res.gamma_deg:g} deg" if res.gamma_deg else ""))
    t.add_column("quantity")
    t.add_column("value", justify="right")
    d = res.to_dict()
    for key, label, fmt in _ROWS:
        t.add_row(escape(label), fmt.format(d[key]))
    console.print(t)


def _print_sweep(points: list[dict], console) -> None:
    from rich.markup import escape
    from rich.table import Table

    ktas = sorted({p["ktas"] for p in points})
    alts = sorted({p["alt_ft"] for p in points})
    grid = {(p["ktas"], p["alt_ft"]): p for p in points}
    t = Table(title=escape(f"{points[0]['aircraft']}: trim alpha [deg] (x = cannot trim)"))
    t.add_column(escape("alt [ft] \\ KTAS"))
    for k in ktas:
        t.add_column(f"{k:g}", justify="right")
    for a in alts:
        row = [f"{a:g}"]
        for k in ktas:
            p = grid[(k, a)]
            row.append(f"{p['alpha_deg']:.1f}" if p["trimmed"] else "x")
        t.add_row(*row)
    console.print(t)
    fails = [p for p in points if not p["trimmed"]]
    ok = len(points) - len(fails)
    console.print(f"{ok} of {len(points)} conditions trim.")
    for p in fails:
        console.print("  " + escape(p["reason"]), soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add ``trim`` to the app."""

    @app.command("trim")
    def trim_cmd(
        aircraft: str = typer.Option("f18", "--aircraft", help="flightsim or JSBSim aircraft name"),
        ktas: Optional[float] = typer.Option(None, "--ktas", help="true airspeed (kt)"),
        alt_ft: Optional[float] = typer.Option(None, "--alt-ft", help="altitude above sea level (ft)"),
        gamma_deg: float = typer.Option(0.0, "--gamma-deg", help="flight-path angle (deg)"),
        as_json: bool = typer.Option(False, "--json", help="machine-readable output"),
        do_sweep: bool = typer.Option(False, "--sweep",
                                      help="trim over 150-500 KTAS x 0-25,000 ft and report where it cannot"),
    ) -> None:
        """Trim in steady wings-level flight (JSBSim's trim) and print the state."""
        from rich.console import Console

        console = Console(highlight=False, soft_wrap=True)  # a path or setting stays on one line
        if do_sweep:
            if ktas is not None or alt_ft is not None:
                raise FlightsimError("--sweep takes no --ktas/--alt-ft (it covers the envelope grid)")
            points = sweep(aircraft, gamma_deg=gamma_deg)
            if as_json:
                print(json.dumps(points, indent=1))
            else:
                _print_sweep(points, console)
            return
        if ktas is None or alt_ft is None:
            raise FlightsimError("trim needs --ktas and --alt-ft (or --sweep)")
        from flightsim.aero.fdm import FDM

        res = FDM(aircraft).trim(ktas, alt_ft, gamma_deg)
        if as_json:
            print(json.dumps(res.to_dict(), indent=1))
        else:
            _print_one(res, console)
