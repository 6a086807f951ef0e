"""Motion-cueing core: classical washout and acceleration feedback (Gutridge),
the motion-base plant, gain scheduling and the safety envelope.

Imports numpy, scipy and numba only. The frame kernels are compiled by numba
and cached on disk; numba checks a cached kernel against its own source file
only, not against the kernels it inlines from other files, so the cache lives
in a folder keyed by a hash of this package's sources
(``$XDG_CACHE_HOME/flightsim/numba/<hash>``, default ``~/.cache/...``): any
edit in ``cueing`` (but its kernel-free ``HOST_ONLY`` subpackages) starts a
fresh cache instead of running stale code.
The serial drivers compiled at install (``cueing.aot``) carry the same hash
and are used only while it matches.

When a new folder is made, folders of older sources are removed, except the
``KEEP_CACHES`` most recently used and any used in the last ``KEEP_RECENT_S``
seconds (other checkouts or installs running now). A folder is removed by
renaming it first, so a process using it sees it whole or not at all (and
then compiles afresh).
"""

import functools
import hashlib
import os
import shutil
import sys
import time
from pathlib import Path

KEEP_CACHES = 3
KEEP_RECENT_S = 3600.0
HOST_ONLY = ("mpc",)
"""Subpackages without numba kernels (host algorithms, ``cueing.systems.HostAlgorithm``): left out of
the digest, so that tuning one does not recompile every kernel. A kernel there would need its removal."""


@functools.cache
def source_digest() -> str:
    """sha256 (hex) of every ``cueing`` source file but ``HOST_ONLY``'s: keys the numba cache and the
    compiled drivers."""
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        if path.relative_to(root).parts[0] not in HOST_ONLY:
            digest.update(path.read_bytes())
    return digest.hexdigest()


def _numba_cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "flightsim" / "numba" / source_digest()[:16]


def remove_stale_caches(current: Path, now: float | None = None) -> list[Path]:
    """Remove the cache folders beside ``current`` that are old and not among the most recently used."""
    now = time.time() if now is None else now
    try:
        folders = [p for p in current.parent.iterdir() if p.is_dir() and p != current and not p.name.startswith(".")]
        folders.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return []
    removed = []
    for p in folders[max(KEEP_CACHES - 1, 0):]:
        try:
            if now - p.stat().st_mtime < KEEP_RECENT_S:
                continue
            trash = p.with_name(f".removing-{p.name}-{os.getpid()}")
            p.rename(trash)
        except OSError:  # gone already, or another process is removing it
            continue
        shutil.rmtree(trash, ignore_errors=True)
        removed.append(p)
    return removed


def _use_cache_dir(folder: Path, clean: bool) -> None:
    try:
        if folder.is_dir():
            os.utime(folder)  # marks it used, for the clean-up above
        else:
            folder.mkdir(parents=True, exist_ok=True)
            if clean:
                remove_stale_caches(folder)
    except OSError:  # a read-only home: numba then caches nothing, and says so
        pass
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:  # imported before us: make it see the folder
        from numba.core import config as _config

        _config.reload_config()


# numba checks only the compiled function's own file, not the layout constants it folds in: the cache is
# kept per source version, also below a NUMBA_CACHE_DIR of the user's (never cleaned: the folder is theirs)
USER_CACHE_PREFIX = "flightsim-"


def _choose_cache_dir() -> None:
    given = os.environ.get("NUMBA_CACHE_DIR")
    default = _numba_cache_dir()
    if not given or Path(given).parent == default.parent:  # none, or ours of a source version (a parent's)
        _use_cache_dir(default, clean=True)
    elif Path(given).name != f"{USER_CACHE_PREFIX}{source_digest()[:16]}":  # the user's, not yet keyed
        _use_cache_dir(Path(given) / f"{USER_CACHE_PREFIX}{source_digest()[:16]}", clean=False)


_choose_cache_dir()
