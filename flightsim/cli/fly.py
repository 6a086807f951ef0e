"""``flightsim fly``: the scripted formation task, closed loop, recorded to MCAP."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.errors import FlightsimError

EXIT_STOPPED = 1          # the flight diverged: the recording holds what ran


def fly_cmd(
    scenario: Annotated[str, typer.Argument(help="Built-in scenario (fc1, fc2) or a scenario TOML file.")] = "fc1",
    config: Annotated[Optional[list[str]], typer.Option(
        "--config", "-c", help="Cueing preset or TOML file (default: the scenario's, final); repeat to fly several "
                               "in lockstep on the same flight.")] = None,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", "-s", help="Override a cueing setting, e.g. heave.tau_il_s=0.5.")] = None,
    plant: Annotated[Optional[str], typer.Option(
        help="Plant model: rigid-beam, identified or lti (default: the configuration's).")] = None,
    seed: Annotated[Optional[int], typer.Option(help="Seed of turbulence, pilot remnant and sensor noise "
                                                     "(default: the scenario's).")] = None,
    duration: Annotated[Optional[float], typer.Option(help="Flight time in s (default: the scenario's, 120).")] = None,
    out: Annotated[Optional[Path], typer.Option(
        "--out", "-o", help="Recording (.mcap); a folder with several configurations. [default: SCENARIO.mcap]")] = None,
    plot: Annotated[Optional[Path], typer.Option(help="Folder for the plots. [default: SCENARIO-plots]")] = None,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="Write no plots.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    realtime: Annotated[bool, typer.Option(help="Pace the loop to the wall clock; report overruns and jitter.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    mavlink: Annotated[Optional[str], typer.Option(
        metavar="udpout:HOST:PORT", help="Stream the flight as a MAVLink vehicle (and the base as a component) "
                                         "to a ground station.")] = None,
    mavlink_rate_hz: Annotated[float, typer.Option(metavar="R", help="Telemetry rate.")] = 10.0,
    platform: Annotated[Optional[str], typer.Option(
        metavar="udpout:HOST:PORT", help="Fly on a networked motion base ('flightsim platform') in place of the "
                                         "in-process plant.")] = None,
    platform_timeout_s: Annotated[float, typer.Option(
        metavar="S", help="No feedback from the networked base for this long: the link is lost and the commands "
                          "fade to neutral.")] = 0.5,
    platform_wait_s: Annotated[Optional[float], typer.Option(
        metavar="S", help="Longest a frame waits for the networked base's sample before riding through on the "
                          "plant model's prediction. [default: 0.1; under --realtime half a frame]")] = None,
    key_file: Annotated[Optional[str], typer.Option(
        metavar="PATH", help="Sign the --platform link with this key (the base's; mode 0600); its "
                             "signing floor is kept beside it in PATH.client-floor.")] = None,
    # a person in the loop (flightsim.pilot)
    pilot: Annotated[str, typer.Option(
        help="Who flies: scripted, stick (a game controller; implies --realtime) or keys (the keyboard, in the "
             "director window).")] = "scripted",
    stick_config: Annotated[Optional[Path], typer.Option(
        metavar="PATH", help="--pilot stick's axes, dead bands, inversion ('flightsim calibrate' writes it). "
                             "[default: ~/.config/flightsim/stick.toml if there, else built-in]")] = None,
    director: Annotated[Optional[bool], typer.Option(
        "--director/--no-director", help="The flight-director window. [default: on for a person]")] = None,
    visual: Annotated[Optional[str], typer.Option(
        metavar="fgfs:udpout:HOST:PORT", help="The out-the-window view: JSBSim's FlightGear native-FDM output "
                                              "to FlightGear at HOST:PORT (the tanker to PORT + 1).")] = None,
    live: Annotated[bool, typer.Option("--live", help="Serve the flight live to Foxglove (WebSocket; the live "
                                                      "extra).")] = False,
    live_host: Annotated[str, typer.Option(metavar="HOST", help="--live: the address to listen on.")] = "127.0.0.1",
    live_port: Annotated[int, typer.Option(metavar="PORT", help="--live: the port (0: any free one).")] = 8765,
    rate: Annotated[bool, typer.Option("--rate", help="After the flight, ask the pilot's ratings (the thesis's "
                                                      "scale and questionnaire) and store them in the recording.")]
    = False,
) -> None:
    """Fly the thesis's tanker-formation task (Section 5.3.2) with the cueing core and motion base in the loop."""
    if mavlink is not None or platform is not None:
        from flightsim.mavlink import require_pymavlink

        require_pymavlink("--mavlink" if platform is None else "--platform")
        from flightsim.mavlink.platform import check_url

        if mavlink is not None:
            check_url(mavlink, ("udpout",), "--mavlink")
        if platform is not None:
            check_url(platform, ("udpout",), "--platform")
            if config is not None and len(config) > 1:
                raise FlightsimError("--platform: one networked base flies one configuration, not several")
    if rate and config is not None and len(config) > 1:
        raise FlightsimError("--rate: the pilot rates one configuration a flight, not several")
    if key_file is not None and platform is None:
        raise FlightsimError("--key-file: signs the --platform link; give --platform too")
    if platform_wait_s is not None and not 0 <= platform_wait_s <= 10:
        raise FlightsimError(f"--platform-wait-s: must be from 0 to 10 s, got {platform_wait_s:g}")
    platform_key = platform_floor = None
    if key_file is not None:
        from flightsim.mavlink.link import FloorFile, floor_path, read_key

        platform_key = read_key(key_file)
        platform_floor = FloorFile(floor_path(key_file, "client"))
    from cueing.errors import ConfigError
    from cueing.presets import load_config
    from flightsim.fly.scenario import load_scenario
    from flightsim.replay import PLANT_CHOICES, with_plant

    overrides: dict = {}
    if seed is not None:
        if seed < 0:
            raise FlightsimError(f"--seed: must be zero or positive, got {seed}")
        overrides["seed"] = seed
    if duration is not None:
        overrides["duration_s"] = duration
    try:
        sc = load_scenario(scenario, overrides)
    except ConfigError as exc:
        if duration is None or exc.field != "duration_s":
            raise
        raise FlightsimError(f"--duration {duration:g}: {exc.message}") from None
    if plant is not None and plant not in PLANT_CHOICES[:-1]:
        raise FlightsimError(f"--plant: unknown plant {plant!r} (choose from {', '.join(PLANT_CHOICES[:-1])})")
    specs = config or [sc.cueing.config]
    sets = list(sc.cueing.set) + list(set_ or [])
    from flightsim.inputs import check_scheduled_settings

    cfgs = [with_plant(load_config(s, sets), plant or sc.cueing.plant or None, None) for s in specs]
    for cfg in cfgs:
        check_scheduled_settings(cfg, sets)
    names = [c.name for c in cfgs]
    if len(set(names)) != len(names):
        raise FlightsimError(f"--config: names repeat ({', '.join(names)}); each configuration needs its own name")
    out = out if out is not None else Path(f"{sc.name}.mcap")
    paths = _out_paths(out, names)
    plot_dir = None if no_plot else (plot if plot is not None else Path(f"{sc.name}-plots"))
    from flightsim.cli.common import check_output

    check_output(out, "--out", folder=out.suffix.lower() != ".mcap")
    if plot_dir is not None:
        check_output(plot_dir, "--plot", folder=True)

    from flightsim.interrupts import Stopped
    from flightsim.fly.loop import Flight
    from flightsim.pilot.session import PilotSession

    session = PilotSession(pilot, stick_config, director, visual)    # --pilot, --director, --visual
    realtime = realtime or session.realtime
    try:
        flight = Flight(sc, cfgs, visual=session.visual)
    except BaseException:
        session.close()
        raise
    if not sc.tanker.refuel and sc.duration_s > (endurance := flight.endurance_s()):
        raise FlightsimError(f"duration_s: {sc.duration_s:g} s is beyond the receiver's fuel (it lasts at most "
                             f"{endurance:.0f} s, at its trimmed fuel flow); set [tanker] refuel = true or fly shorter")
    platform_link = {"timeout_s": platform_timeout_s, "wait_s": platform_wait_s, "key": platform_key,
                     "floor": platform_floor}
    try:
        links, hooks = _links(flight, mavlink, mavlink_rate_hz, platform, platform_link, realtime)
    except BaseException:
        session.close()
        raise
    try:
        hooks["hands"] = session.make_hands(flight)
        if live:
            links["live"] = _live_view(flight, live_host, live_port, realtime, hooks)
        rec, written = _fly(flight, paths, realtime, quiet or as_json, (KeyboardInterrupt, Stopped), **hooks)
    finally:
        session.close()
        for link in links.values():
            link.close()
    from flightsim.fly.summary import summarize
    summary = summarize(rec, sc.formation.capture_ft)
    if "telemetry" in links:
        tel = links["telemetry"]
        summary["telemetry"] = {"url": mavlink, "rate_hz": tel.rate_hz, "frames_sent": tel.sent}
    if "platform" in links:
        summary["platform"] = {"url": platform, **links["platform"].report.as_dict(flight.dt_s)}
    if (hands := session.report()) is not None:
        summary["pilot"] = hands
    if "live" in links:
        view = links["live"]
        summary["live"] = {"url": f"ws://{live_host}:{view.port}", "blocks_published": view.published,
                           "blocks_dropped": view.dropped}
    if realtime:
        summary["realtime"] = {"overruns": rec.overruns, "jitter_ms_rms": rec.jitter_ms}
    if flight.host is not None and "platform" not in links:  # a host algorithm's solves (the MPC's QPs)
        for row, inst in zip(summary["cueing"], flight.host.instances):
            row["solve_overruns"], row["solve_failures"] = inst.overruns, inst.failures
    summary["wall_s"] = rec.wall_s
    plots = []
    if plot_dir is not None and rec.n > 1 and rec.interrupt is None:   # an interrupted flight draws no plots
        from flightsim.fly.plots import flight_plots
        try:
            plot_dir.mkdir(exist_ok=True)
            plots = flight_plots(rec, plot_dir, f"{sc.name}: {sc.description or sc.name}", sc.formation.capture_ft)
        except OSError as exc:
            raise FlightsimError(f"--plot {plot_dir}: cannot write: {exc.strerror or exc} (the recording is kept: "
                                 f"{', '.join(map(str, written)) or 'none'})") from None
    summary["files"] = [str(p) for p in written + plots]
    if as_json:
        typer.echo(json.dumps(summary, indent=2, allow_nan=True))
    else:
        _print_summary(summary)
    if rec.interrupt is not None:
        raise rec.interrupt                    # the CLI reports the signal (exit 128 + N)
    if rate and written:
        from flightsim.cli.rate import rate_recording

        rate_recording(written[0])
    if rec.stopped:
        print(f"flightsim: flight stopped: {rec.stopped}; the recording holds the {rec.n} frames flown", file=sys.stderr)
        raise typer.Exit(EXIT_STOPPED)


def _out_paths(out: Path, names: list[str]) -> list[Path]:
    if out.suffix.lower() == ".mcap":
        if len(names) > 1:
            raise FlightsimError(f"--out {out}: with {len(names)} configurations --out must be a folder")
        if not out.parent.is_dir():
            raise FlightsimError(f"--out {out}: folder {out.parent} does not exist")
        if out.is_dir():
            raise FlightsimError(f"--out {out}: is a folder")
        return [out]
    if out.suffix:
        raise FlightsimError(f"--out {out}: a recording ends in .mcap; a folder takes one per configuration")
    if out.exists() and not out.is_dir():
        raise FlightsimError(f"--out {out}: exists and is not a folder")
    if not out.parent.is_dir():
        raise FlightsimError(f"--out {out}: folder {out.parent} does not exist")
    return [out / (n.replace("/", "_") + ".mcap") for n in names]


def _links(flight, mavlink, rate_hz, platform, platform_link, realtime) -> tuple[dict, dict]:
    """The MAVLink links (``telemetry``, ``platform``: each has ``close()``) and ``Flight.run``'s hooks on them."""
    links: dict = {}
    hooks: dict = {}
    try:
        if mavlink is not None:
            from flightsim.mavlink.telemetry import FlightTelemetry, Telemetry

            links["telemetry"] = Telemetry(mavlink, rate_hz, flight.dt_s)
            hooks["telemetry"] = FlightTelemetry(links["telemetry"], flight.frame)
        if platform is not None:
            from flightsim.mavlink.platform import NetworkedPlant, flown_by

            # under --realtime a frame waits at most half its time for the base's answer
            wait_s = platform_link["wait_s"]
            if wait_s is None:
                wait_s = min(0.05, flight.dt_s / 2) if realtime else 0.1
            base = NetworkedPlant(platform, flight.configs[0], flight.dt_s, wait_s=wait_s,
                                  feedback_timeout_s=platform_link["timeout_s"], key=platform_link["key"],
                                  floor=platform_link["floor"])
            links["platform"] = base
            loop = flown_by(base, flight.P)  # the kernels loaded before the base is asked for anything
            base.connect()
            hooks["plant_step"] = loop.closed_loop_chunk
    except BaseException:
        for link in links.values():
            link.close()
        raise
    return links, hooks


def _live_view(flight, host: str, port: int, realtime: bool, hooks: dict):
    """--live: the flight served to Foxglove (``flightsim.live``), a block observer of the loop; the
    recording and the view stamp messages from the same start."""
    try:
        import foxglove  # noqa: F401
    except ImportError:
        raise FlightsimError("--live needs foxglove-sdk: pip install 'flightsim[live]'") from None
    from flightsim.fly.record import start_ns
    from flightsim.live.server import LiveView

    hooks["start"] = start_ns(flight.sc, realtime)
    view = LiveView(flight, hooks["start"], host, port)
    hooks["observers"] = [view]
    print(f"flightsim: live at ws://{host}:{view.port} (Foxglove: Open connection, Foxglove WebSocket)",
          file=sys.stderr, flush=True)
    return view


def _fly(flight, paths, realtime: bool, quiet: bool, interrupts, **hooks):
    from flightsim.fly.record import fly_recorded

    if quiet:
        return fly_recorded(flight, paths, realtime=realtime, interrupts=interrupts, **hooks)
    if not sys.stderr.isatty():
        print(f"flightsim: flying {flight.sc.name}: {flight.n * flight.dt_s:g} s", file=sys.stderr, flush=True)
        return fly_recorded(flight, paths, realtime=realtime, interrupts=interrupts, **hooks)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("flying {task.description}"), BarColumn(), TextColumn("{task.completed:.0f}/{task.total:.0f} s"),
                  TimeElapsedColumn(), transient=True) as bar:
        task = bar.add_task(flight.sc.name, total=flight.n * flight.dt_s)
        return fly_recorded(flight, paths, progress=lambda k, n: bar.update(task, completed=k * flight.dt_s),
                            realtime=realtime, interrupts=interrupts, **hooks)


def _print_summary(s: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console(soft_wrap=True)  # a path stays on one line (tables keep their width)
    f = s["formation"]
    cap = f["capture_time_s"]
    con.print(f"flew {s['duration_s']:.1f} s ({s['frames']} frames) in {s['wall_s']:.2f} s wall; "
              f"in formation from {'never' if cap is None else f'{cap:.1f} s'}")
    t = Table(title=f"formation error over the last {f['window_s']:.0f} s (ft), "
                    f"{f['time_in_formation_frac']:.0%} of it in formation")
    for c in ("axis", "RMS", "max |e|"):
        t.add_column(c, justify="right")
    for c, lab in (("dx_ft", "dx along track"), ("dy_ft", "dy lateral"), ("dz_ft", "dz vertical")):
        t.add_row(lab, f"{f[c]['rms']:.1f}", f"{f[c]['max_abs']:.1f}")
    con.print(t)
    a = s["az_fps2"]
    t = Table(title="pilot-station a_z (ft/s^2, z down)")
    for c in ("", "mean", "std", "min", "max"):
        t.add_column(c, justify="right")
    for k, lab in (("flight", "whole flight"), ("formation_window", f"last {f['window_s']:.0f} s")):
        t.add_row(lab, *(f"{a[k][q]:.2f}" for q in ("mean", "std", "min", "max")))
    con.print(t)
    con.print(f"a_z per unit pitch stick over the last {f['window_s']:.0f} s: {a['az_per_stick_fps2']:.1f} ft/s^2 "
              f"at {a['qbar_psf_mean_window']:.0f} psf")
    from flightsim.fidelity.metrics import GAIN_CAPTION

    t = Table(title="cueing fidelity (cab a_z against aircraft a_z, increments from 1 g)",
              caption=f"{GAIN_CAPTION}; at limit: share of frames; fault, held: frames")
    for c in ("config", "corr_az", "gain_az_scaled", "at limit", "max |θ_cmd| deg", "fault", "held"):
        t.add_column(c, justify="right")
    for c in s["cueing"]:
        t.add_row(c["config"], f"{c['corr_az']:.3f}", f"{c['gain_az_scaled']:.3f}", f"{100 * c['limit_time_frac']:.1f} %",
                  f"{c['max_abs_theta_cmd_deg']:.2f}", str(c["fault_frames"]), str(c["held_frames"]))
    con.print(t)
    if "realtime" in s:
        r = s["realtime"]
        con.print(f"realtime: {r['overruns']} frame overruns, start-time jitter {r['jitter_ms_rms']:.2f} ms RMS")
    for c in s["cueing"]:
        if "solve_overruns" in c:
            con.print(f"{c['config']}: {c['solve_overruns']} solves over their budget, {c['solve_failures']} failed "
                      "(each held the last command; a run of them longer than safety.hold_timeout_s fades)")
    if "pilot" in s:
        p = s["pilot"]
        lost = "" if p["lost_at_s"] is None else f"; lost at {p['lost_at_s']:.2f} s, its last input held"
        con.print(f"pilot: {p['kind']} ({p['device']}){lost}")
    if "live" in s:
        v = s["live"]
        con.print(f"live: {v['blocks_published']} blocks served at {v['url']}, {v['blocks_dropped']} dropped")
    if "telemetry" in s:
        t = s["telemetry"]
        con.print(f"telemetry: {t['frames_sent']} frames to {t['url']} at {t['rate_hz']:g} Hz")
    if "platform" in s:
        b = s["platform"]
        events = "; ".join(f"{e['event']} at {e['t_s']:.2f} s" for e in b["events"]) or "none"
        from flightsim.mavlink.platform import refused_text

        con.print(f"motion base {b['url']} ({'signed' if b['signed'] else 'unsigned'}): "
                  f"{b['frames_without_feedback']} of {b['frames']} frames without feedback ({b['frames_predicted']} "
                  f"ridden through on the plant model), {b['frames_unhealthy']} with the link down; refused: "
                  f"{refused_text(b['refused'])}; link events: {events}")
        for f in b["faults"]:
            con.print(f"fault latched at {f['t_s']:.2f} s: {f['why']}; held {f['duration_s']:.2f} s "
                      f"({f['frames']} frames) to the flight's end")
    for p in s["files"]:
        con.print(f"wrote {p}")


def register(app: typer.Typer) -> None:
    app.command("fly")(fly_cmd)
