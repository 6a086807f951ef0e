"""The ``flightsim`` command line (typer).

Start-up is kept light: this module imports only the standard library, so
that :func:`main` can set up signal handling and the BLAS thread count before
anything heavy loads; typer, the sub-commands and their libraries (numpy,
numba, scipy, matplotlib, MCAP) are imported inside, each only by the command
that needs it.

Every user-fixable error becomes one line on stderr and exit code 2; Ctrl-C
(SIGINT) is one line and exit 130, SIGTERM one line and 143, at any moment
(imports included). Every command checks each output it will write
(:func:`check_output`) and its arguments before its work starts. Output files
are written under temporary names and moved into place only when complete, so
an interrupted run leaves no partial file and no temporary (see
:mod:`maneuvers.atomic`); an error names the output, never its temporary.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

EXIT_USER_ERROR = 2
EXIT_SIGNAL_BASE = 128  # shell convention: 128 + signal number


class Stopped(BaseException):
    """SIGINT or SIGTERM, raised in the main thread so every cleanup runs.

    A ``BaseException`` but not ``KeyboardInterrupt``: click turns the latter
    into "Aborted!" and exit 1, and no library's ``except Exception`` swallows it.
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_deferred: list[int] = []  # signals received while outputs are moved into place
_deferring = False
_received: list[int] = []  # the signal that stops this run, kept after its Stopped is raised


def _on_signal(signum, frame):
    # one exception per run: further signals while cleaning up are ignored
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _received.append(signum)
    if _deferring:
        _deferred.append(signum)
        return
    raise Stopped(signum)


def stop_received() -> int | None:
    """The signal that stops this run, if one came: a loop over independent pieces of work checks it,
    since the ``Stopped`` raised may land in code that turns it into an ordinary error
    (a C extension calling back into Python), which the piece then records as its failure."""
    return _received[0] if _received else None


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT/SIGTERM until the block ends (the outputs of a run are moved into place all together).

    A flag, not a signal mask: the mask of the main thread does not cover
    numba's worker threads, which would take the signal instead.
    """
    global _deferring
    _deferring = True
    try:
        yield
    finally:
        _deferring = False
    if _deferred:
        raise Stopped(_deferred.pop())


def check_output(path, option: str, folder: bool = False, parents: bool = False) -> None:
    """Refuse, before any work, an output that cannot be written there: a ``FlightsimError`` naming
    ``option`` and the user's ``path``.

    A file (``folder=False``) must not be a folder; a folder must be one if it exists. The folder that
    will take the new entry (the file's own, or the nearest existing one with ``parents``, where missing
    folders are made) must exist and accept a file: tried for real, by creating and removing the
    output's own temporary (:class:`maneuvers.atomic.AtomicFile`), since ``os.access`` passes root
    everywhere, even in /sys, which takes no new file.
    """
    from pathlib import Path

    from flightsim.errors import FlightsimError
    from maneuvers.atomic import AtomicFile

    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise FlightsimError(f"{option} {path}: exists and is not a folder")
    elif path.is_dir():
        raise FlightsimError(f"{option} {path}: is a folder; give a file name")
    entry = path / "flightsim-write-check" if path.is_dir() else path
    while parents and not entry.parent.exists() and entry.parent != entry.parent.parent:
        entry = entry.parent
    if not entry.parent.is_dir():
        raise FlightsimError(f"{option} {path}: folder {entry.parent} does not exist")
    try:
        AtomicFile(entry).discard()
    except OSError as exc:
        raise FlightsimError(f"{option} {path}: folder {entry.parent} is not writable "
                             f"({exc.strerror or exc})") from None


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
    except Stopped as exc:  # the instant between the handlers' set-up or tear-down and the run's own try
        _say("interrupted" if exc.signum == signal.SIGINT else "terminated")
        return EXIT_SIGNAL_BASE + exc.signum


def _main(argv: list[str] | None) -> int:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # small matrices: threading costs far more than it gains
    handlers = {}
    _received.clear()
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            old = signal.getsignal(sig)
            if old is not signal.SIG_IGN:  # keep an inherited "ignore" (nohup, &)
                handlers[sig] = old  # noted first: a signal at once still finds it put back
                try:
                    signal.signal(sig, _on_signal)
                except ValueError:  # not the main thread: leave signals alone
                    del handlers[sig]
                    break
        return _run(argv)
    except (Stopped, KeyboardInterrupt) as exc:
        from maneuvers.atomic import discard_open

        discard_open()  # a temporary the signal caught before its writer's try
        signum = exc.signum if isinstance(exc, Stopped) else signal.SIGINT
        _say("interrupted" if signum == signal.SIGINT else "terminated")
        return EXIT_SIGNAL_BASE + signum
    except BrokenPipeError:  # e.g. `flightsim presets | head -3`
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return EXIT_SIGNAL_BASE + signal.SIGPIPE
    finally:
        _received.clear()  # a library call after this run (in the same process) is not stopped by its signal
        for sig, old in handlers.items():
            # the program's own run (argv from the command line) ends with the process: a signal from here on,
            # while the interpreter shuts down (seconds after a sweep), finds every output complete, and is
            # ignored rather than killing the process with Python's traceback and status 130 or 143
            signal.signal(sig, signal.SIG_IGN if argv is None else old)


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

    from flightsim import (cli_design, cli_fly, cli_import, cli_maneuver, cli_omct, cli_platform, cli_replay,
                           cli_schedule, cli_sweep, cli_sysid, cli_trim, cli_tune)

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
    for mod in (cli_fly, cli_replay, cli_maneuver, cli_trim, cli_omct, cli_tune, cli_sweep, cli_sysid, cli_design,
                cli_schedule, cli_import, cli_platform):
        mod.register(app)
    return app


if __name__ == "__main__":
    # run the importable module, not this __main__ copy: its Stopped is the class commands catch
    from flightsim import cli

    sys.exit(cli.main())
