"""Configuration as TOML text (cueing's typed configs, written with tomli-w)."""

from __future__ import annotations

import tomli_w

from cueing.config import THESIS_ALGORITHM, CueingConfig
from cueing.typedconfig import to_mapping


def to_toml(cfg: CueingConfig) -> str:
    """The fully resolved configuration as TOML; ``load_config`` reads it back. The thesis core's
    configurations are written without ``algorithm`` and the ``mpc`` section (as before either
    existed: their recordings and results stay byte-identical)."""
    data = to_mapping(cfg)
    if cfg.algorithm == THESIS_ALGORITHM:
        del data["algorithm"], data["mpc"]
    return tomli_w.dumps(data)
