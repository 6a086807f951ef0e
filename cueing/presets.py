"""Named configurations: the thesis's 22 presets and ``final``, and TOML files.

A configuration is named either by a preset (``fc1/af1-1`` ... ``fc2/cw-5``,
``final``) or by the path of a TOML file. A file holds any subset of the
``CueingConfig`` sections over the listing defaults, optionally on top of a
preset given as ``base = "fc2/af1-3"``. ``--set name=value`` overrides apply
last. Every value is validated and errors name the field and its source.
"""

from __future__ import annotations

import tomllib
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

from cueing.config import CueingConfig
from cueing.errors import ConfigError
from cueing.typedconfig import assignments_to_mapping, from_mapping, merge, read_toml

PRESET_FILES = ("thesis.toml", "mpc.toml")  # the thesis's 22 and final; the model-predictive ones
# the --set overrides that turn the project's default deviations off: the listing's frame exactly
# (cueing-frame-spec "Deviations"; tests/test_core_reference.py proves it to 1e-12)
LISTING_EXACT = ("options.reference=listing", "options.neutral_return_rad_s=0", "limits.envelope=listing")
MODIFIED_SUFFIX = "+set"  # the name of a configuration changed by --set overrides: "final+set"


@lru_cache(maxsize=None)
def _preset_file(name: str) -> dict[str, dict[str, Any]]:
    return tomllib.loads(resources.files("cueing").joinpath("presets", name).read_text(encoding="utf-8"))


@lru_cache(maxsize=1)
def _presets() -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for name in PRESET_FILES:
        out.update(_preset_file(name))
    return out


def preset_names() -> list[str]:
    """All preset names: the thesis's in the order of its tables, ``final``, then the MPC ones."""
    return list(_presets())


def thesis_preset_names() -> list[str]:
    """The thesis's 22 presets and ``final`` (``PRESET_FILES[0]``), in the order of its tables."""
    return list(_preset_file(PRESET_FILES[0]))


def preset_rating(name: str) -> int | None:
    """The pilot's overall rating of a thesis preset (Tables 5.7, 5.9), if any."""
    return _presets().get(name, {}).get("rating")


def _preset_mapping(name: str, source: str) -> dict[str, Any]:
    table = _presets().get(name)
    if table is None:
        known = ", ".join(preset_names())
        raise ConfigError("config", f"unknown preset {name!r} (known: {known}; or give a .toml file)", source)
    data = {k: v for k, v in table.items() if k != "rating"}
    data["name"] = name
    return data


def _file_mapping(path: Path) -> dict[str, Any]:
    src = str(path)
    data = read_toml(path, "config")
    base = data.pop("base", None)
    if base is not None:
        if not isinstance(base, str):
            raise ConfigError("base", f"expected a preset name, got {base!r}", src)
        inherited = _preset_mapping(base, src)
        del inherited["name"]  # a file is its own configuration: named by the file, not its base
        data = merge(inherited, data)
    data.setdefault("name", path.stem)
    return data


def config_mapping(spec: str) -> dict[str, Any]:
    """The raw settings a preset name or TOML path stands for (not yet validated)."""
    if spec.endswith(".toml") or "\\" in spec or (spec not in _presets() and Path(spec).exists()):
        return _file_mapping(Path(spec))
    return _preset_mapping(spec, "configuration")


def load_config(spec: str = "final", overrides: Iterable[str] = ()) -> CueingConfig:
    """Resolve a preset name or TOML file, then ``name=value`` overrides."""
    data = config_mapping(spec)
    source = spec
    overrides = list(overrides)
    if overrides:
        data = merge(data, assignments_to_mapping(overrides))
        source = f"{spec} with overrides"
        if "name" not in assignments_to_mapping(overrides):
            data["name"] = f"{data['name']}{MODIFIED_SUFFIX}"
    return from_mapping(CueingConfig, data, source=source)
