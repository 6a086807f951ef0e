"""The aircraft model ships in the wheel and in the editable install, and
flightsim finds it in both without the user setting any path; both installs
carry the serial frame drivers compiled at install (cueing._aot_drivers)."""

import os
import subprocess
import sys
import zipfile
from importlib.metadata import version
from pathlib import Path

import pytest

import aircraft

REPO = Path(__file__).resolve().parents[1]
F18_DIR = REPO / "aircraft" / "f18"

# A child process that must resolve f18 on its own, from wherever `aircraft` lives.
PROBE = """
import sys, aircraft
from flightsim.aero.fdm import FDM, find_aircraft
src = find_aircraft("f18")
assert src.origin == "flightsim", src
assert str(src.xml_path).startswith(str(aircraft.ROOT)), (src, aircraft.ROOT)
f = FDM("f18")
print(aircraft.ROOT, f.n_engines)
"""

needs_f18 = pytest.mark.skipif(not (F18_DIR / "f18.xml").is_file(),
                               reason=f"f18 model file missing ({F18_DIR / 'f18.xml'})")


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("JSBSIM")}
    env.pop("PYTHONPATH", None)
    env.update(extra)
    return env


def _model_files() -> set[str]:
    """The aircraft data files in the source tree, as wheel paths."""
    return {p.relative_to(REPO).as_posix() for p in F18_DIR.rglob("*")
            if p.is_file() and p.suffix in (".xml", ".md")}


def _setuptools_new_enough() -> bool:
    # pyproject's SPDX `license = "..."` string needs setuptools >= 77 to build
    # without an isolated build environment.
    try:
        return int(version("setuptools").split(".")[0]) >= 77
    except Exception:
        return False


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(REPO)]
    if _setuptools_new_enough():
        cmd.insert(5, "--no-build-isolation")
    # the editable install compiled the drivers from these sources: the wheel copies them (setup.py checks
    # their digest; test_editable_install_built_the_compiled_drivers checks that an install compiles them)
    env = dict(os.environ, FLIGHTSIM_AOT_REUSE="1")
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    (whl,) = out.glob("flightsim-*.whl")
    return whl


@needs_f18
def test_wheel_contains_the_model(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "aircraft/f18/f18.xml" in names
    missing = _model_files() - names
    assert not missing, f"not in the wheel: {sorted(missing)}"
    assert any(n.startswith("aircraft/f18/") and "ngine" in n for n in names), "no engine file"


@needs_f18
def test_installed_wheel_finds_the_model(wheel, tmp_path):
    # Unpacking a pure-Python wheel is installing it; run from elsewhere, with
    # the unpacked copy first on the path, so the editable checkout is not used.
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    res = subprocess.run([sys.executable, "-c", PROBE], cwd=run_dir, capture_output=True,
                         text=True, timeout=120, env=_clean_env(PYTHONPATH=str(site)))
    assert res.returncode == 0, res.stderr
    assert res.stdout.split()[0] == str(site / "aircraft")


@needs_f18
def test_editable_install_finds_the_model(tmp_path):
    # The test environment is the editable install: aircraft resolves to the checkout.
    assert Path(aircraft.ROOT) == REPO / "aircraft"
    assert (Path(aircraft.ROOT) / "f18" / "f18.xml").is_file()
    res = subprocess.run([sys.executable, "-c", PROBE], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120, env=_clean_env())
    assert res.returncode == 0, res.stderr
    root, n_engines = res.stdout.split()
    assert root == str(REPO / "aircraft") and int(n_engines) == 2


@needs_f18
def test_checkout_is_a_jsbsim_root(tmp_path):
    # JSBSim's own convention ROOT/aircraft/NAME/NAME.xml: the checkout itself is a root,
    # for the Python API and for the JSBSim command line, with no flightsim code involved.
    code = "import jsbsim; f = jsbsim.FGFDMExec('.'); assert f.load_model('f18'); print(f['metrics/Sw-sqft'])"
    res = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                         timeout=120, env=_clean_env())
    assert res.returncode == 0, res.stderr[-2000:]
    assert float(res.stdout.split()[-1]) == 400.0
    exe = Path(sys.executable).with_name("jsbsim")
    if not exe.is_file():
        pytest.skip("the jsbsim wheel's command line is not installed next to this interpreter")
    res = subprocess.run([str(exe), "--root=.", "--aircraft=f18", "--initfile=fc1", "--end=1",
                          f"--outputpath={tmp_path}"], cwd=REPO, capture_output=True,
                         timeout=120, env=_clean_env())
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert b"JSBSim Execution beginning" in res.stdout


AOT_PROBE = """
import sys, cueing, cueing.aot as aot
print(aot.status(), cueing.__file__)
print(sorted({m.split(".")[0] for m in sys.modules} & {"numba", "llvmlite", "scipy"}) or "-")
"""


def test_wheel_carries_the_compiled_drivers_and_uses_them(wheel, tmp_path):
    names = zipfile.ZipFile(wheel).namelist()
    assert [n for n in names if n.startswith("cueing/_aot_drivers") and n.endswith(".so")], names
    assert not [n for n in names if n.endswith((".c", ".o"))]  # the build's intermediates stay out
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    res = subprocess.run([sys.executable, "-c", AOT_PROBE], cwd=tmp_path, capture_output=True, text=True,
                         timeout=120, env=_clean_env(PYTHONPATH=str(site)))
    assert res.returncode == 0, res.stderr
    status, heavy = res.stdout.splitlines()
    assert status.split() == ["compiled", str(site / "cueing" / "__init__.py")]
    assert heavy == "-"  # checking loads neither numba nor scipy


def test_editable_install_built_the_compiled_drivers():
    # the editable install puts the extension in the checkout (git ignores it)
    assert list((REPO / "cueing").glob("_aot_drivers*.so")), "pip install -e . builds cueing/_aot_drivers"
    res = subprocess.run(["git", "check-ignore", "-q", next((REPO / "cueing").glob("_aot_drivers*.so"))], cwd=REPO)
    assert res.returncode in (0, 128)  # ignored (128: not a git checkout)
