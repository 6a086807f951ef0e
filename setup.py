"""Build step beyond pyproject.toml: the serial frame drivers compiled ahead of time.

``cueing.aot_build`` compiles ``cueing.batch``'s serial drivers with numba.pycc
into the extension ``cueing._aot_drivers`` (wheel and editable installs alike;
an editable install puts it in the checkout). If that fails (no C compiler; a
numba without numba.pycc, which is pending deprecation: caught at import) the
install goes on without it and says so in one line: every run then uses the
JIT (``cueing.aot.status()`` says which route runs).

``FLIGHTSIM_AOT_REUSE=1``: a wheel built beside an editable install (the test
suite's wheel) copies the checkout's compiled module when it reports the digest
of these very sources (``source_digest()``) instead of compiling it again
(minutes on a busy machine). Off by default: a release wheel is compiled in its
own build environment, against that environment's numpy.
"""

import importlib.util
import os
import shutil
import sys
from pathlib import Path

from setuptools import setup

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # the flat layout: cueing sits here

try:
    from cueing.aot_build import extension

    AOT = extension()  # also replaces setuptools' build_ext with numba.pycc's, which compiles the drivers
except ImportError as exc:  # numba, or its numba.pycc (pending deprecation), missing: a pure-Python install
    AOT = None
    print(f"flightsim: the frame drivers are not compiled at install ({exc}); every run uses numba's JIT "
          "(the first run of each command compiles, a minute or more)", file=sys.stderr)

from setuptools.command.build_ext import build_ext  # noqa: E402  (numba.pycc's class when patched in just above)


class optional_aot_build_ext(build_ext):
    """numba.pycc's build_ext; a failure to compile the drivers is a warning, not a failed install."""

    def build_extension(self, ext):
        if os.environ.get("FLIGHTSIM_AOT_REUSE") == "1" and self._copy_current(ext):
            return
        try:
            super().build_extension(ext)
        except Exception as exc:  # compiler missing, typing error, pycc gone: the JIT still runs everything
            self.warn(f"flightsim: {ext.name} not built ({type(exc).__name__}: {exc}); "
                      "every run will use numba's JIT (slower start)")

    def _copy_current(self, ext) -> bool:
        """Copy the checkout's module when it reports the digest of these sources; False if there is none."""
        import cueing
        from cueing.aot_build import digest_int

        target = Path(self.get_ext_fullpath(ext.name))
        built = Path(__file__).resolve().parent / "cueing" / target.name
        if not built.is_file() or built == target.resolve():
            return False
        try:
            spec = importlib.util.spec_from_file_location(ext.name, built)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            current = module.source_digest() == digest_int(cueing.source_digest())
        except Exception:  # not loadable here (another platform's build): compile
            return False
        if current:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(built, target)
            self.announce(f"flightsim: {ext.name} copied from {built} (compiled from these sources)", level=2)
        return current


if AOT is None:
    setup()
else:
    setup(ext_modules=[AOT], cmdclass={"build_ext": optional_aot_build_ext})
