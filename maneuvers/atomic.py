"""Atomic output files: written under a findable temporary name, moved into place when complete.

A file for ``DIR/NAME`` is written as ``DIR/.NAME.flightsim-tmp-PID`` (PID = the
writing process) and ``os.replace``d over ``DIR/NAME`` only once complete, so a
reader never sees a partial file and an existing target stays untouched until
then.  Any exception (including the CLI's signal exceptions) removes the
temporary; a signal that lands between a temporary's creation and its owner's
``try`` is covered by :func:`discard_open`, which the CLI calls when a signal
ends the run.  A process killed outright (SIGKILL, power loss) cannot clean up;
the next writer to the same target removes every temporary of that name whose
process is gone.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

TMP_MARK = ".flightsim-tmp-"
"""Infix of every temporary name: ``.NAME`` + TMP_MARK + PID."""

_open: set[Path] = set()  # this process's temporaries not yet committed or discarded


def temp_path(path: Path, pid: int | None = None) -> Path:
    """The temporary name of ``path`` for process ``pid`` (default: this one)."""
    return path.with_name(f".{path.name}{TMP_MARK}{os.getpid() if pid is None else pid}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def discard_open() -> None:
    """Remove every temporary this process created and has not committed or discarded.

    For the end of a run stopped by a signal: the signal's exception can be raised after a
    temporary is created and before the code that owns it has entered its ``try``."""
    for tmp in list(_open):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _open.discard(tmp)


def remove_stale(path: Path) -> list[Path]:
    """Remove temporaries of ``path`` left by processes that no longer run; return them."""
    prefix = f".{path.name}{TMP_MARK}"
    removed = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(prefix):
            continue
        pid = entry.name[len(prefix):]
        if not pid.isdigit() or (int(pid) != os.getpid() and _alive(int(pid))):
            continue
        with contextlib.suppress(FileNotFoundError):
            os.unlink(entry.path)
            removed.append(Path(entry.path))
    return removed


class AtomicFile:
    """A binary file open under ``temp_path(path)``; ``commit()`` moves it over ``path``.

    ``discard()`` (or any exception inside ``with``) removes the temporary.
    Raises ``OSError`` if the temporary cannot be created.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.tmp = temp_path(self.path)
        remove_stale(self.path)
        self.file = None
        _open.add(self.tmp)
        try:
            fd = os.open(self.tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            self.file = os.fdopen(fd, "wb")
        except BaseException:
            if self.file is None:
                self.tmp.unlink(missing_ok=True)
                _open.discard(self.tmp)
            raise

    def write(self, data: bytes) -> int:
        return self.file.write(data)

    def commit(self) -> Path:
        """Flush, sync and move the temporary over the target."""
        self.file.flush()
        os.fsync(self.file.fileno())
        self.file.close()
        os.replace(self.tmp, self.path)
        _open.discard(self.tmp)
        return self.path

    def discard(self) -> None:
        """Close and remove the temporary (idempotent)."""
        with contextlib.suppress(OSError):
            self.file.close()
        self.tmp.unlink(missing_ok=True)
        _open.discard(self.tmp)

    def __enter__(self) -> AtomicFile:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            try:
                self.commit()
            except BaseException:
                self.discard()
                raise
        else:
            self.discard()

