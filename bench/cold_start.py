"""The first run after the install (issue 19, item 1): wall time of the README's first two commands
from an empty numba cache.

Runs, each as a fresh process (the ``flightsim`` next to this Python, else
``python -m flightsim.cli``) in a temporary folder whose cache is empty
(``XDG_CACHE_HOME`` a new folder, ``NUMBA_CACHE_DIR`` unset), one after the other
as a new user types them:

* ``flightsim fly fc1 --no-plot`` (target: within 30 s on a 2-core machine);
* ``flightsim sweep thesis --out <tmp> --quiet`` (target: within 60 s).

What the install built is used as installed (``cueing.aot.status()`` is
printed: ``compiled`` is the drivers compiled at install). Each command's stderr is
printed after its time, and the machine's load (``os.getloadavg``) before and after:
other load only ever adds time. The last two lines are ``cold_fly_s=<s>`` and
``cold_sweep_s=<s>``.

    python bench/cold_start.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _command(args: list[str]) -> list[str]:
    exe = Path(sys.executable).with_name("flightsim")  # the installed entry point, else the same code by -m
    in_tree = "PYTHONPATH" in os.environ  # a checkout on the path: its own code, not the installed one
    return [str(exe), *args] if exe.is_file() and not in_tree else [sys.executable, "-m", "flightsim.cli", *args]


def _load() -> str:
    return "load %.2f %.2f %.2f" % os.getloadavg()


def timed(args: list[str], cwd: Path, env: dict) -> float:
    """Wall seconds of ``flightsim ARGS``; its stderr is printed, a failure stops the benchmark."""
    print(f"$ flightsim {' '.join(args)}   ({_load()})", flush=True)
    t0 = time.perf_counter()
    run = subprocess.run(_command(args), cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    for line in run.stderr.splitlines()[-6:]:
        print(f"    stderr: {line}")
    if run.returncode != 0:
        sys.exit(f"cold_start: flightsim {' '.join(args)} exited {run.returncode}")
    print(f"    {wall:.1f} s wall   ({_load()})", flush=True)
    return wall


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="flightsim-cold-") as tmp:
        cwd = Path(tmp)
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["XDG_CACHE_HOME"] = str(cwd / "cache")
        route = subprocess.run([sys.executable, "-c", "import cueing.aot as a; print(a.status())"],
                               env=env, capture_output=True, text=True)
        print(f"frame drivers compiled at install: {route.stdout.strip() or route.stderr.strip()}")
        fly_s = timed(["fly", "fc1", "--no-plot"], cwd, env)
        sweep_s = timed(["sweep", "thesis", "--out", str(cwd / "thesis"), "--quiet"], cwd, env)
    print(f"cold_fly_s={fly_s:.1f}")
    print(f"cold_sweep_s={sweep_s:.1f}")


if __name__ == "__main__":
    main()
