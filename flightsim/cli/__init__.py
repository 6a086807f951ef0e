"""The ``flightsim`` command line: the app (:mod:`.app`), one module per command, and what
the commands share (:mod:`.common`). Importing this package loads the standard library only."""

from flightsim.cli.app import main

__all__ = ["main"]
