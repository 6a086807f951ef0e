"""Ahead-of-time compilation of the serial frame drivers (numba.pycc), run at install.

The exported functions are ``cueing.batch``'s own serial drivers (of chunks,
and of a sweep's recording runs: those the one factory, ``cueing.drivers.make_drivers``,
makes for ``cueing.batch.THESIS_LOOP``), compiled
from the same source the JIT compiles (their ``py_func``, with every kernel
they call inlined or linked in), into the extension module
``cueing._aot_drivers``, which loads with numpy alone. ``cueing.aot`` picks
it for small runs and falls back to the JIT when it is missing or stale.

``source_digest()`` (exported too) returns the hash of the sources it was
compiled from (``cueing.source_digest``), so a stale module is never run.
The code is generated for a generic x86-64 (numba.pycc's default target), so
a built wheel runs on any machine of its platform; the drivers do not use
fast-math, so every frame is bit for bit what the JIT computes (tests check).

numba.pycc is pending deprecation since numba 0.57 ("replacement technology is
being developed") and still ships and works in 0.68; when it goes, the build
step below fails softly (see setup.py) and everything runs on the JIT.

Build by hand: ``python -m cueing.aot_build [OUTPUT_DIR]`` (default: next to this file).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

MODULE = "_aot_drivers"  # cueing._aot_drivers; cueing.aot imports it

_M2 = "float64[:, ::1]"  # the drivers' argument types: C-contiguous float64 (cueing.aot checks)
_M3 = "float64[:, :, ::1]"
_V = "float64[::1]"  # the calling thread's block workspace (cueing.aot.workspace); per-row counts
_I = "int64[::1]"  # workspace offsets (cueing.batch.record_offsets)
SIGNATURES = {
    "open_loop": f"void({_M2}, {_M2}, {_M2}, {_M3}, int64, {_V})",
    "closed_loop": f"void({_M2}, {_M2}, {_M2}, {_M2}, {_M2}, {_M2}, {_M3}, {_M3}, {_M2}, int64, {_V})",
    "closed_loop_record": f"void({_M2}, {_M2}, {_M2}, {_M2}, {_M2}, {_M2}, {_I}, {_M3}, {_I}, {_M3}, {_I}, {_I}, "
                          f"{_M2}, {_M2}, {_V})",
    "source_digest": "int64()",
}


def digest_int(hexdigest: str) -> int:
    """The source hash as the int64 the compiled module returns (first 60 bits)."""
    return int(hexdigest[:15], 16)


def make_cc(output_dir: str | Path | None = None):
    """The ``numba.pycc.CC`` of ``cueing._aot_drivers`` with its exports (imports numba)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending-deprecation notice (see the module docstring)
        from numba.pycc import CC

    import cueing
    import cueing.aot_build as this  # this module by its package name, also when run as __main__
    from cueing import batch, jit

    jit.NOTICE.said = True  # the install's compile is no first run's: the notice stays silent

    cc = CC(MODULE, source_module=this)  # the extension lands in this module's package, cueing
    if output_dir is not None:
        cc.output_dir = str(output_dir)
    digest = digest_int(cueing.source_digest())

    def source_digest():
        return digest

    for name, func in (("open_loop", batch._open_loop_ser.py_func), ("closed_loop", batch._closed_loop_ser.py_func),
                       ("closed_loop_record", batch._closed_loop_record_ser.py_func),
                       ("source_digest", source_digest)):
        cc.export(name, SIGNATURES[name])(func)
    return cc


def extension():
    """The setuptools ``Extension`` that builds ``cueing._aot_drivers`` (for setup.py)."""
    return make_cc().distutils_extension()


def build(output_dir: str | Path | None = None) -> Path:
    """Compile ``cueing._aot_drivers`` into ``output_dir`` (default: the package folder); returns its path."""
    cc = make_cc(output_dir)
    cc.compile()
    return Path(cc.output_dir) / cc.output_file


if __name__ == "__main__":
    print(build(sys.argv[1] if len(sys.argv) > 1 else None))
