"""The ``flightsim`` command line (typer).

Start-up is kept light: this module imports only the standard library, so
that :func:`main` can set up signal handling and the BLAS thread count before
anything heavy loads; typer, the sub-commands and their libraries (numpy,
numba, scipy, matplotlib, MCAP) are imported inside, each only by the command
that needs it.

Every user-fixable error becomes one line on stderr and exit code 2; Ctrl-C
(SIGINT) is one line and exit 130, SIGTERM one line and 143, at any moment
(imports included; :mod:`flightsim.interrupts`). Every command checks each output it will write
(:func:`flightsim.cli.common.check_output`) and its arguments before its work starts. Output files
are written under temporary names and moved into place only when complete, so
an interrupted run leaves no partial file and no temporary (see
:mod:`maneuvers.atomic`); an error names the output, never its temporary.
"""

from __future__ import annotations

import os
import signal
import sys

from flightsim import interrupts

EXIT_USER_ERROR = 2
EXIT_SIGNAL_BASE = 128  # shell convention: 128 + signal number


def _user_path(filename) -> str:
    """The file an ``OSError`` names, with an output's temporary named as the output itself."""
    from pathlib import Path

    from maneuvers.atomic import TMP_MARK

    p = Path(filename)
    if p.name.startswith(".") and TMP_MARK in p.name:
        return str(p.with_name(p.name[1:p.name.rindex(TMP_MARK)]))
    return str(p)


def _say(message: str) -> None:
    try:
        print(f"flightsim: {message}", file=sys.stderr)
    except (OSError, ValueError):
        pass


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app; user errors are one line and exit 2, signals one line and 128 + N."""
    try:
        return _main(argv)
    except interrupts.Stopped as exc:  # the instant between the handlers' set-up or tear-down and the run's try
        _say("interrupted" if exc.signum == signal.SIGINT else "terminated")
        return EXIT_SIGNAL_BASE + exc.signum


def _main(argv: list[str] | None) -> int:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # small matrices: threading costs far more than it gains
    handlers = {}
    try:
        interrupts.catch(handlers)
        code = _run(argv)
        interrupts.check()
        return code
    except (interrupts.Stopped, KeyboardInterrupt) as exc:
        from maneuvers.atomic import discard_open

        discard_open()  # a temporary the signal caught before its writer's try
        signum = exc.signum if isinstance(exc, interrupts.Stopped) else signal.SIGINT
        _say("interrupted" if signum == signal.SIGINT else "terminated")
        return EXIT_SIGNAL_BASE + signum
    except BrokenPipeError:  # e.g. `flightsim presets | head -3`
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return EXIT_SIGNAL_BASE + signal.SIGPIPE
    finally:
        # the program's own run (argv from the command line) ends with the process: a signal from here on,
        # while the interpreter shuts down (seconds after a sweep), finds every output complete, and is
        # ignored rather than killing the process with Python's traceback and status 130 or 143
        interrupts.release(handlers, ignore=argv is None)


def _run(argv: list[str] | None) -> int:
    from cueing.errors import CueingError
    from flightsim.errors import FlightsimError
    from maneuvers.errors import HistoryError

    app = make_app()
    try:
        app(args=argv, prog_name="flightsim")  # usage errors: typer's own text, exit 2
    except (CueingError, FlightsimError, HistoryError) as exc:
        _say(f"error: {exc}")
        return EXIT_USER_ERROR
    except BrokenPipeError:
        raise
    except OSError as exc:  # a file the user named could not be read or written
        where = f" {_user_path(exc.filename)}:" if exc.filename else ""
        _say(f"error:{where} {exc.strerror or exc}")
        return EXIT_USER_ERROR
    except SystemExit as exc:
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    return 0


def make_app():
    """The typer application with every sub-command registered."""
    import typer

    from flightsim.cli import (calibrate, design, experiment, fly, import_log, maneuver, omct, platform, rate, ratings,
                               replay, schedule, sweep, sysid, trim, tune)

    app = typer.Typer(
        name="flightsim",
        help="Flight-simulator motion cueing: fly the formation task, replay, maneuvers, presets, trim, "
             "identify the motion base, design and schedule the feedback gains.",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,  # click's plain help: rich's help renderer costs 0.2 s to import
        context_settings={"max_content_width": 120},
    )
    for mod in (fly, replay, maneuver, trim, omct, tune, sweep, sysid, design, schedule, import_log, platform,
                calibrate, rate, experiment, ratings):
        mod.register(app)
    return app

