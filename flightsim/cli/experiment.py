"""``flightsim experiment PLAN.toml``: a rating session as the thesis ran it (Section 5.3.3): the
plan's configurations flown in a seeded random order, blind to the pilot (who is told only
"configuration 3 of 6"), each recorded and rated straight after its flight.

The plan (every key but ``configs`` optional)::

    configs = ["final", "fc1/af1-1", "fc1/cw-1"]   # presets or configuration TOML files
    scenario = "fc1"          # a built-in scenario or a scenario TOML file
    order_seed = 7            # seeds the order of the configurations
    duration_s = 120.0        # flight time of each (default: the scenario's)
    seed = 1                  # turbulence, remnant and noise of every flight (default: the scenario's)
    set = ["heave.tau_il_s=0.5"]   # settings for every configuration
    realtime = false          # pace the flights to the wall clock

Flight i of the session is recorded as ``OUT/flight-NN.mcap`` (NN = i, so the names say nothing of
the configuration), its ratings and its ``experiment`` record (``plan``, ``flight``, ``of``,
``order_seed``) in its metadata; ``flightsim ratings OUT`` unblinds the session.
"""

from __future__ import annotations

import random
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError


@dataclass
class Plan:
    configs: list[str]
    scenario: str = "fc1"
    order_seed: int = 0
    duration_s: float | None = None
    seed: int | None = None
    set: list[str] = field(default_factory=list)
    realtime: bool = False
    pilot: str = "scripted"  # who flies (fly --pilot): a person with "stick" or "keys", at the wall clock's pace
    stick_config: str | None = None  # --pilot stick's settings file (fly --stick-config), beside the plan


_TYPES = {"configs": list, "scenario": str, "order_seed": int, "duration_s": (int, float), "seed": int, "set": list,
          "realtime": bool, "pilot": str, "stick_config": str}


def read_plan(path: Path) -> Plan:
    """The plan at ``path``, checked key by key (one-line errors naming the file and the key)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise FlightsimError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise FlightsimError(f"{path}: not a text file") from None
    for key, value in data.items():
        kind = _TYPES.get(key)
        if kind is None:
            raise FlightsimError(f"{path}: {key}: unknown key (known: {', '.join(_TYPES)})")
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)) or \
                (key == "duration_s" and isinstance(value, bool)):
            want = {list: "a list of strings", str: "a string", int: "a whole number", bool: "true or false"}.get(
                kind, "a number")
            raise FlightsimError(f"{path}: {key}: must be {want}, got {value!r}")
        if kind is list and not all(isinstance(v, str) and v for v in value):
            raise FlightsimError(f"{path}: {key}: must be a list of non-empty strings, got {value!r}")
    if "configs" not in data:
        raise FlightsimError(f"{path}: configs: missing (a list of presets or configuration files to fly)")
    if not data["configs"]:
        raise FlightsimError(f"{path}: configs: empty; give at least one configuration")
    for key in ("order_seed", "seed"):
        if data.get(key, 0) < 0:
            raise FlightsimError(f"{path}: {key}: must be zero or positive, got {data[key]}")
    if "duration_s" in data:
        data["duration_s"] = float(data["duration_s"])
    from flightsim.pilot.session import PILOTS

    if data.get("pilot", "scripted") not in PILOTS:
        raise FlightsimError(f"{path}: pilot: must be one of {', '.join(PILOTS)}, got {data['pilot']!r}")
    if "stick_config" in data and data.get("pilot") != "stick":
        raise FlightsimError(f"{path}: stick_config: sets up pilot = \"stick\"; give that too")
    plan = Plan(**data)
    # configuration files are named relative to the plan
    plan.configs = [_beside(path, c) if c.endswith(".toml") else c for c in plan.configs]
    if plan.scenario.endswith(".toml"):
        plan.scenario = _beside(path, plan.scenario)
    if plan.stick_config is not None:
        plan.stick_config = _beside(path, plan.stick_config)
    return plan


def _beside(plan: Path, name: str) -> str:
    p = Path(name)
    return str(p if p.is_absolute() else plan.parent / p)


def flight_order(n: int, seed: int) -> list[int]:
    """The session's order of ``n`` configurations (their indexes in the plan), shuffled by ``seed``."""
    return random.Random(seed).sample(range(n), n)


def experiment_cmd(
    plan_file: Annotated[Path, typer.Argument(metavar="PLAN.toml", help="The session's plan (TOML).")],
    out: Annotated[Optional[Path], typer.Option(
        "--out", "-o", help="Folder of the session's recordings. [default: the plan's name beside it]")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Fly and rate a session: the plan's configurations in a seeded random order, blind to the pilot."""
    from cueing.errors import ConfigError
    from cueing.presets import load_config
    from flightsim.cli.common import check_output
    from flightsim.fly.scenario import load_scenario
    from flightsim.inputs import check_scheduled_settings
    from flightsim.replay import with_plant

    plan = read_plan(plan_file)
    overrides = {k: v for k, v in (("duration_s", plan.duration_s), ("seed", plan.seed)) if v is not None}
    try:
        sc = load_scenario(plan.scenario, overrides)
    except ConfigError as exc:
        raise FlightsimError(f"{plan_file}: {exc.field}: {exc.message}") from None
    sets = list(sc.cueing.set) + plan.set
    cfgs = []
    for i, spec in enumerate(plan.configs):
        try:
            cfg = with_plant(load_config(spec, sets), sc.cueing.plant or None, None)
            check_scheduled_settings(cfg, sets)
        except (ConfigError, FlightsimError) as exc:
            raise FlightsimError(f"{plan_file}: configs[{i}] {spec!r}: {exc}") from None
        cfgs.append(cfg)
    out = out if out is not None else plan_file.with_suffix("")
    check_output(out, "--out", folder=True)
    n = len(cfgs)
    paths = [out / f"flight-{i + 1:02d}.mcap" for i in range(n)]
    if out.is_dir() and (old := [p for p in out.glob("flight-*.mcap")]):
        raise FlightsimError(f"--out {out}: holds {old[0].name} of an earlier session; give another folder")
    out.mkdir(exist_ok=True)
    order = flight_order(n, plan.order_seed)
    for i, c in enumerate(order):
        _fly_and_rate(sc, cfgs[c], paths[i], plan, plan_file, i, n, quiet)
    print(f"flightsim: {n} flights flown and rated in {out}; 'flightsim ratings {out}' gathers them",
          file=sys.stderr)


def _fly_and_rate(sc, cfg, path: Path, plan: Plan, plan_file: Path, i: int, n: int, quiet: bool) -> None:
    """Flight i of n: flown (the pilot told only its place), recorded, rated, the ratings stored."""
    from flightsim.cli.fly import _fly
    from flightsim.fly.loop import Flight
    from flightsim.interrupts import Stopped
    from flightsim.pilot.session import PilotSession
    from flightsim.ratings.ask import ask
    from flightsim.ratings.scale import RECORD
    from flightsim.ratings.store import EXPERIMENT, add_records, rated

    print(f"flightsim: configuration {i + 1} of {n}", file=sys.stderr, flush=True)
    stick = Path(plan.stick_config) if plan.stick_config else None
    session = PilotSession(plan.pilot, stick, None, None)  # a person flies with the director window
    try:
        flight = Flight(sc, [cfg], visual=session.visual)
        rec, written = _fly(flight, [path], plan.realtime or session.realtime, quiet, (KeyboardInterrupt, Stopped),
                            hands=session.make_hands(flight))
    finally:
        session.close()
    if rec.interrupt is not None:
        raise rec.interrupt
    if not written:
        raise FlightsimError(f"configuration {i + 1} of {n}: the flight left no recording (under two frames)")
    if rec.stopped:
        print(f"flightsim: the flight stopped early ({rec.stopped}); rate what you flew", file=sys.stderr)
    record = rated(ask())
    add_records(written[0], {RECORD: record, EXPERIMENT: {"plan": plan_file.name, "flight": str(i + 1), "of": str(n),
                                                          "order_seed": str(plan.order_seed)}})
    print(f"flightsim: configuration {i + 1} of {n} rated", file=sys.stderr, flush=True)


def register(app: typer.Typer) -> None:
    app.command("experiment")(experiment_cmd)
