"""The packages' layering (docs/architecture.md), read from the import statements themselves (ast):
no library module imports the command line, and each package imports only the packages below it."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("flightsim", "cueing", "maneuvers", "aircraft")


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports (at any depth, inside functions too), as dotted names."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def _modules():
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            yield path.relative_to(ROOT), _imports(path)


def _offenders(allowed, forbidden):
    return sorted(f"{rel}: {name}" for rel, names in _modules() if not allowed(rel)
                  for name in names if forbidden(name))


def test_the_scan_sees_imports_inside_functions(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def g():\n    from flightsim.cli.common import check_output\n    import flightsim.cli\n")
    assert _imports(f) >= {"flightsim.cli.common", "flightsim.cli"}


def test_no_library_module_imports_the_cli():
    cli = ROOT / "flightsim" / "cli"
    assert cli.is_dir()
    bad = _offenders(lambda rel: rel.parts[:2] == ("flightsim", "cli"),
                     lambda name: name == "flightsim.cli" or name.startswith("flightsim.cli."))
    assert not bad, "library modules importing the command line:\n" + "\n".join(bad)


LEAF = "cueing.constants"  # the one module every package may import (it imports only math)


@pytest.mark.parametrize("pkg", ["maneuvers", "cueing", "aircraft"])
def test_lower_packages_import_only_the_constants_leaf(pkg):
    """maneuvers, cueing and aircraft import none of the other packages but cueing.constants."""
    def forbidden(name):
        return name.split(".")[0] in PACKAGES and name.split(".")[0] != pkg and \
            not (name == LEAF or name.startswith(LEAF + "."))
    bad = _offenders(lambda rel: rel.parts[0] != pkg, forbidden)
    assert not bad, f"{pkg} imports a package above it:\n" + "\n".join(bad)
