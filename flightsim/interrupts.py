"""SIGINT and SIGTERM: where an interrupt lands in a run, in one place.

A run that catches them (:func:`catch`, the command line's ``main``) turns the
first into :class:`Stopped`, raised in the main thread so every cleanup runs;
further ones are ignored while it cleans up. Work that must not be cut in two
(a step of the plant, a block handed to the recorder, the outputs moved into
place, a row of results) runs inside :func:`held`: an interrupt that comes
meanwhile is delivered when the block ends, never inside it. Helper processes
(the tanker's, the recorder's) :func:`ignore` both: the flight ends them.

:func:`held` is a flag and, where the system has one, the main thread's signal
mask: the mask alone does not cover numba's worker threads (a signal delivered
to one still runs the handler in the main thread), and the flag alone does not
hold Python's own ``KeyboardInterrupt`` of a library caller that did not catch.

A handler's ``Stopped`` can land where Python drops exceptions (a weakref
callback, a ``__del__``: "Exception ignored in ..."); :func:`catch` sets
``sys.unraisablehook`` to keep such a one, and :func:`check` raises it again:
at the start of every outermost :func:`held` (so no output is moved into place
after a lost interrupt) and where the command line's run returns.
"""

from __future__ import annotations

import contextlib
import signal
import sys

INTERRUPTS = (signal.SIGINT, signal.SIGTERM)
_MASKS = hasattr(signal, "pthread_sigmask")  # POSIX; elsewhere the flag alone holds


class Stopped(BaseException):
    """SIGINT or SIGTERM, raised in the main thread so every cleanup runs.

    A ``BaseException`` but not ``KeyboardInterrupt``: click turns the latter
    into "Aborted!" and exit 1, and no library's ``except Exception`` swallows it.
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_deferred: list[int] = []  # signals received inside held()
_depth = 0                 # held() blocks open
_received: list[int] = []  # the signal that stops this run, kept after its Stopped is raised
_lost: list[int] = []      # a Stopped that Python dropped (raised in a weakref callback, a __del__)
_hooks: list = []          # the unraisablehook catch() replaced


def _on_signal(signum, frame):
    # one exception per run: further signals while cleaning up are ignored
    for sig in INTERRUPTS:
        signal.signal(sig, signal.SIG_IGN)
    _received.append(signum)
    if _depth:
        _deferred.append(signum)
        return
    raise Stopped(signum)


def catch(handlers: dict) -> None:
    """Turn SIGINT and SIGTERM into :class:`Stopped` (an inherited "ignore", from nohup or ``&``, is
    kept; outside the main thread nothing changes). ``handlers`` takes each handler replaced, for
    :func:`release`, before it is replaced: a signal at that very instant still finds it put back."""
    _received.clear()
    _lost.clear()
    _hooks.append(sys.unraisablehook)
    sys.unraisablehook = _keep_lost
    for sig in INTERRUPTS:
        old = signal.getsignal(sig)
        if old is not signal.SIG_IGN:
            handlers[sig] = old
            try:
                signal.signal(sig, _on_signal)
            except ValueError:  # not the main thread
                del handlers[sig]
                break


def _keep_lost(unraisable) -> None:
    if isinstance(unraisable.exc_value, Stopped):
        _lost.append(unraisable.exc_value.signum)
    else:
        _hooks[-1](unraisable)


def release(handlers: dict, ignore: bool = False) -> None:
    """Undo :func:`catch`: the handlers back (or, with ``ignore``, both ignored from here on)."""
    _received.clear()  # a library call after this run (in the same process) is not stopped by its signal
    _lost.clear()
    if _hooks:
        sys.unraisablehook = _hooks.pop()
    for sig, old in handlers.items():
        signal.signal(sig, signal.SIG_IGN if ignore else old)


def check() -> None:
    """Raise again the :class:`Stopped` Python dropped, if one was (see the module's docstring)."""
    if _lost:
        raise Stopped(_lost.pop())


def stop_received() -> int | None:
    """The signal that stops this run, if one came: a loop over independent pieces of work checks it,
    since the ``Stopped`` raised may land in code that turns it into an ordinary error
    (a C extension calling back into Python), which the piece then records as its failure."""
    return _received[0] if _received else None


@contextlib.contextmanager
def held():
    """SIGINT and SIGTERM held back inside the block (nested blocks too), delivered at its end."""
    global _depth
    if not _depth:
        check()
    mask = None
    _depth += 1
    try:
        if _MASKS:
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, INTERRUPTS)
        yield
    finally:
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # one pending under the mask is delivered now
        _depth -= 1
    if not _depth and _deferred:
        raise Stopped(_deferred.pop())


@contextlib.contextmanager
def masked():
    """Both signals masked in this thread inside the block (around a fork: the child starts with them
    masked until it :func:`ignore`\\ s them); yields the mask to restore, None without masks."""
    if not _MASKS:
        yield None
        return
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, INTERRUPTS)
    try:
        yield mask
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def ignore(mask=None) -> None:
    """This (helper) process ignores both signals; ``mask``, from :func:`masked`, is then restored."""
    for sig in INTERRUPTS:
        signal.signal(sig, signal.SIG_IGN)
    if mask is not None and _MASKS:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
