"""The inputs a run names: a history (a shipped name or a file) and configurations with their ``--set`` items.

Shared by the commands and the library (sweeps, tuning), so that each resolves
and checks them the same way.
"""

from __future__ import annotations

from pathlib import Path

from flightsim.errors import FlightsimError


def open_named_history(spec: str, chunk_frames: int, progress=None):
    """The history ``spec`` names (a shipped name or a .csv/.mcap file), as a validated stream."""
    from maneuvers import histories
    from maneuvers.io import HistoryStream, open_history

    path = Path(spec)
    if spec in histories.HISTORIES and not path.exists():
        return HistoryStream.from_table(histories.load(spec), chunk_frames, spec)
    if not path.suffix and not path.exists():
        raise FlightsimError(f"history {spec!r}: no such file, and not a built-in history "
                             f"(built-in: {', '.join(histories.HISTORIES)}; or give a .csv or .mcap file)")
    return open_history(path, chunk_frames=chunk_frames, progress=progress)


def check_scheduled_settings(cfg, settings: list[str]) -> None:
    """A ``--set`` of the parameter the gain schedule overwrites every frame is an error naming the schedule's keys.

    With ``schedule.enabled`` the schedule sets KP (AF) or Sc2 (CW) from q-bar
    each frame (thesis Section 5.5.2), so ``heave.kp`` / ``heave.sc2`` would be
    silently ignored.
    """
    if not cfg.schedule.enabled:
        return
    field, keys = ("heave.kp", "kp_lo, kp_hi") if cfg.heave.feedback else ("heave.sc2", "sc2_lo, sc2_hi")
    lo, hi = keys.split(", ")
    for item in settings:
        if item.partition("=")[0].strip() == field:
            raise FlightsimError(
                f"--set {item}: configuration '{cfg.name}' schedules {field} on qbar (schedule.enabled = true), "
                f"so this value would be overwritten every frame; set the schedule's schedule.{lo} / schedule.{hi} "
                f"(the {field.split('.')[1]} at schedule.qbar_lo_psf / schedule.qbar_hi_psf), "
                f"or add --set schedule.enabled=false")


def load_configs(specs: list[str], settings: list[str]):
    """The configurations ``specs`` (preset names or TOML files), each with ``settings`` applied and checked."""
    from cueing.presets import load_config

    cfgs = []
    for spec in specs:
        cfg = load_config(spec, settings)
        check_scheduled_settings(cfg, settings)
        cfgs.append(cfg)
    return cfgs
