"""``flightsim replay`` and ``flightsim presets``.

Imports at the top are the standard library and typer only: ``--help`` and
``presets`` must start fast; numpy, numba and the rest load inside the commands.
Replay streams: the history is validated, then read, run and written chunk by
chunk (constant memory); every output goes to a temporary that is moved into
place only once all of them are complete.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from flightsim.cli.common import check_output, check_overrides, make_folders, remove_if_empty
from flightsim.errors import FlightsimError
from flightsim.inputs import load_configs, open_named_history

SUFFIXES = (".csv", ".mcap")
SCAN_BAR_BYTES = 8 << 20  # histories larger than this show a bar while they are checked
PLANTS = "rigid-beam, identified, lti, or none"  # flightsim.replay.PLANT_CHOICES (a test checks), kept here for a fast --help


def parse_mangen(spec: str):
    """``CHANNEL=KIND:name=value:...`` replaces a channel, ``CHANNEL+=KIND:...`` adds to it
    (CASTLE's MANGEN overwriting a variable); list values are comma-separated."""
    from maneuvers.frames import INPUT_COLUMNS
    from maneuvers.generators import Override, parse_signal

    head, sep, rest = spec.partition("=")
    if not sep or not head.strip() or not rest.strip():
        raise FlightsimError(f"--mangen {spec!r}: write CHANNEL=KIND:name=value:... or CHANNEL+=KIND:...")
    mode = "add" if head.endswith("+") else "replace"
    channel = head.rstrip("+").strip()
    if channel not in INPUT_COLUMNS[1:]:
        raise FlightsimError(f"--mangen {spec!r}: channel must be one of {', '.join(INPUT_COLUMNS[1:])}")
    kind, *items = rest.split(":")
    params: dict[str, str] = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise FlightsimError(f"--mangen {spec!r}: parameter {item!r} is not name=value")
        params[name.strip()] = value
    return Override(channel, parse_signal(kind, params), mode)


def _out_paths(out: Path, names: list[str], fmt: str) -> list[Path]:
    if len(names) == 1 and out.suffix.lower() in SUFFIXES:
        return [out]
    if out.suffix and out.suffix.lower() not in SUFFIXES and not out.is_dir():
        raise FlightsimError(f"--out {out}: a file must end in .csv or .mcap; a folder takes one file per configuration")
    if out.suffix.lower() in SUFFIXES:
        raise FlightsimError(f"--out {out}: with {len(names)} configurations --out must be a folder, not a file")
    if out.exists() and not out.is_dir():
        raise FlightsimError(f"--out {out}: exists and is not a folder")
    return [out / (n.replace("/", "_") + "." + fmt) for n in names]


def _progress(enabled: bool, total: int, label: str):
    """A rich progress bar on stderr (a terminal only), advanced by the returned callable."""
    if not enabled:
        return contextlib.nullcontext(lambda k: None)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    @contextlib.contextmanager
    def bar():
        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                      TimeRemainingColumn(), console=Console(stderr=True), transient=True) as prog:
            task = prog.add_task(label, total=total)
            yield lambda done: prog.update(task, completed=done)

    return bar()


REPLAY_EPILOG = """\b
Examples:
  flightsim replay fc1 --out replay.csv --plot replay.png
  flightsim replay fc2 -c fc2/af1-3 -c fc2/cw-4 -c final --out runs/ --format mcap
  flightsim replay fc1 --mangen az_fps2+=doublet:amplitude=3:width_s=0.5:start_s=10
  flightsim replay fc1 -c final --set schedule.kp_lo=3 --quiet
"""


def replay_cmd(
    history: Annotated[str, typer.Argument(metavar="HISTORY", help="History file (.csv/.mcap) or a built-in one: fc1, fc2.")] = "fc1",
    config: Annotated[Optional[list[str]], typer.Option(
        "--config", "-c", metavar="PRESET|FILE.toml", show_default="final",
        help="Preset name or TOML file; repeat to run several in lockstep.")] = None,
    plant: Annotated[Optional[str], typer.Option(
        metavar="MODEL", show_default="each configuration's own: rigid-beam for every preset",
        help=f"Plant model: {PLANTS} (open loop on the history's feedback).")] = None,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", "-s", metavar="NAME=VALUE",
        help="Override a setting, e.g. heave.tau_il_s=0.5 or plant.sensor.noise_v_rms=0.")] = None,
    out: Annotated[Optional[Path], typer.Option(
        "--out", "-o", metavar="PATH", show_default="none: nothing is written",
        help="Output file (.csv/.mcap) for one configuration, a folder for several.")] = None,
    fmt: Annotated[str, typer.Option("--format", metavar="csv|mcap", help="File type inside an --out folder: csv or mcap.")] = "csv",
    plot: Annotated[Optional[Path], typer.Option(metavar="FILE.png", help="Write the thesis comparison plots to this PNG.")] = None,
    seed: Annotated[Optional[int], typer.Option(
        metavar="N", show_default="each configuration's plant.sensor.seed: 0 for every preset",
        help="Seed of the plant's sensor noise.")] = None,
    mangen: Annotated[Optional[list[str]], typer.Option(
        metavar="SPEC", help="Replace an input channel with a generated signal (CHANNEL=KIND:name=value:...) "
                             "or add one to it (CHANNEL+=KIND:...); repeatable. Example below.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Replay a history through one or more configurations (MANGEN time-history input)."""
    run_replay(history, config or ["final"], plant, set_ or [], out, fmt, plot, seed, mangen or [], quiet)


def run_replay(history: str, specs: list[str], plant: str | None, settings: list[str], out: Path | None,
               fmt: str = "csv", plot: Path | None = None, seed: int | None = None, mangen: list[str] = (),
               quiet: bool = True, chunk_frames: int | None = None) -> None:
    """The ``replay`` command (``chunk_frames`` overrides the stream's chunk size, for tests)."""
    if fmt not in ("csv", "mcap"):
        raise FlightsimError(f"--format: expected csv or mcap, got {fmt!r}")
    if plot is not None and plot.suffix.lower() != ".png":
        raise FlightsimError(f"--plot {plot}: the plot is written as PNG; name it *.png")
    if seed is not None and seed < 0:
        raise FlightsimError(f"--seed: must be zero or positive, got {seed}")
    from flightsim.replay import PLANT_CHOICES

    if plant is not None and plant not in PLANT_CHOICES:
        raise FlightsimError(f"--plant: unknown plant {plant!r} (choose from {', '.join(PLANT_CHOICES)})")
    cfgs = load_configs(specs, settings)
    names = [c.name for c in cfgs]
    if len(set(names)) != len(names):
        raise FlightsimError(f"--config: names repeat ({', '.join(names)}); each configuration needs its own name")
    paths = _out_paths(out, names, fmt) if out is not None else []
    if paths:
        check_output(out, "--out", folder=paths[0] != out, parents=paths[0] != out)
    if plot is not None:
        check_output(plot, "--plot")
    overrides = [parse_mangen(m) for m in mangen]

    from maneuvers.generators import apply_overrides
    from maneuvers.io import CHUNK_FRAMES, FrameWriter
    from flightsim import interrupts
    from flightsim.replay import Replay

    chunk_frames = chunk_frames or CHUNK_FRAMES
    show = not quiet and sys.stderr.isatty()
    with contextlib.ExitStack() as stack:
        with _progress(show and _file_size(history) > SCAN_BAR_BYTES, 1, f"checking {history}") as scan:
            stream = stack.enter_context(open_named_history(history, chunk_frames, progress=scan))
        if plant == "none":
            from maneuvers.frames import FEEDBACK_COLUMNS

            missing = [c for c in FEEDBACK_COLUMNS if c not in stream.names]
            if missing:
                raise FlightsimError(f"{history}: --plant none replays logged feedback, but the history has no "
                                     f"{', '.join(missing)} column{'s' if len(missing) > 1 else ''}")
        if overrides:
            check_overrides(stream, overrides, mangen, [c.safety for c in cfgs])
        run = Replay(cfgs, stream.dt_s, stream.names, plant, seed, history, stream.metadata)
        if len(paths) > 1:
            stack.callback(remove_if_empty, make_folders(paths[0].parent))
        writers = []
        for p, meta in zip(paths, run.metadata):
            w = FrameWriter(p, run.columns, meta)
            stack.callback(w.discard)
            writers.append(w)
        traces = plot_file = None
        if plot is not None:
            from flightsim.fidelity.plots import PlotTraces
            from maneuvers.atomic import AtomicFile

            try:
                plot_file = AtomicFile(plot)
            except OSError as exc:
                raise FlightsimError(f"--plot {plot}: cannot write: {exc.strerror or exc}") from None
            stack.callback(plot_file.discard)
            traces = PlotTraces(stream.n_frames, len(cfgs))
        bar = stack.enter_context(_progress(show and stream.n_frames > chunk_frames, stream.n_frames,
                                            f"replay {history}"))
        done = 0
        for chunk in stream.chunks():
            interrupts.check()
            if overrides:
                chunk = apply_overrides(chunk, overrides)
            results = run.run(chunk)
            for w, cols in zip(writers, results):
                w.write(cols)
            if traces is not None:
                traces.add(results)
            done += chunk.n_frames
            bar(done)
        if plot is not None:
            from flightsim.fidelity.plots import comparison_plot

            comparison_plot(traces, [c.heave.sc1 for c in cfgs], names, plot_file.file,
                            title=f"{history}: {', '.join(names)}")
        with interrupts.held():
            for w in writers:
                w.commit()
            if plot_file is not None:
                plot_file.commit()
    _print_summary(history, stream, run, paths, plot)


def _file_size(spec: str) -> int:
    try:
        return os.path.getsize(spec)
    except OSError:
        return 0


def _print_summary(history, stream, run, paths, plot) -> None:
    from rich import box
    from rich.console import Console
    from rich.table import Table

    from flightsim.fidelity.metrics import GAIN_CAPTION

    console = Console(soft_wrap=True)  # a path stays on one line (tables keep their width)
    grid = Table(title=f"replay of {history} ({stream.n_frames} frames at {1.0 / stream.dt_s:.4g} Hz)",
                 caption="θ: commanded pitch (deg); at limit: frames any axis sat at a command clamp or the cab "
                         f"at a travel stop; held, fault: frames; corr_az, gain_az_scaled: {run.cab_source} "
                         f"against aircraft a_z. {GAIN_CAPTION}",
                 box=box.SIMPLE_HEAD)
    for col in ("config", "θ rms", "θ max", "at limit", "held", "fault", "corr_az", "gain_az_scaled"):
        grid.add_column(col, justify="right", no_wrap=True)
    for s in run.summaries():
        grid.add_row(s.name, f"{s.rms_theta_cmd_deg:.2f}", f"{s.max_abs_theta_cmd_deg:.2f}",
                     str(s.frames_at_limit), str(s.frames_held), str(s.frames_fault),
                     f"{s.corr_az:.3f}", f"{s.gain_az_scaled:.3f}")
    console.print(grid)
    if run.replaced:
        shown = ", ".join(run.replaced[:3]) + (", ..." if len(run.replaced) > 3 else "")
        console.print(f"note: {len(run.replaced)} column(s) of the history recomputed by this run ({shown})")
    for p in paths:
        console.print(f"wrote {p}")
    if plot is not None:
        console.print(f"wrote {plot}")
    if not paths and plot is None:
        console.print("nothing written (no --out, no --plot)")


def presets_cmd(
    show: Annotated[Optional[str], typer.Option(help="Print this preset (or TOML file) fully resolved, as TOML.")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", "-s", help="Override a setting before printing.")] = None,
) -> None:
    """List the thesis presets, or print one fully resolved."""
    from cueing.presets import load_config, preset_names, preset_rating

    if show is not None:
        from flightsim.configio import to_toml

        (cfg,) = load_configs([show], set_ or [])
        typer.echo(to_toml(cfg), nl=False)
        return
    # plain columns, not a rich table: this listing is the command line's quick look (rich costs 0.1-0.2 s)
    rows = [(name, "" if preset_rating(name) is None else str(preset_rating(name)), load_config(name).description)
            for name in preset_names()]
    width = max(len(r[0]) for r in rows)
    lines = ["presets (Gutridge Tables 5.1-5.6, the final configuration and the model-predictive ones; rating: "
             "the pilot's overall rating, 1 = excellent, the best, to 5 = extremely poor, Fig. 5.1)", "",
             f"{'name':<{width}}  rating  description"]
    lines += [f"{name:<{width}}  {rating:>6}  {description}" for name, rating, description in rows]
    typer.echo("\n".join(lines))


def register(app: typer.Typer) -> None:
    """Add ``replay`` and ``presets``."""
    app.command("replay", epilog=REPLAY_EPILOG)(replay_cmd)
    app.command("presets")(presets_cmd)
