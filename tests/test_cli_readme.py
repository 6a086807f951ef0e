"""The README's "Using it" commands run as written, after the block that makes their placeholder files."""

from __future__ import annotations

import re
import shlex
from pathlib import Path


from flightsim.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks() -> list[list[str]]:
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Using it"):text.index("## Benchmarks")]
    return [[ln for ln in block.splitlines() if ln.strip()] for block in re.findall(r"```bash\n(.*?)```", section, re.S)]


def _run(line: str, capsys) -> None:
    words = shlex.split(line, comments=True)
    assert words[0] == "flightsim", line
    target = None
    if ">" in words:
        words, target = words[:words.index(">")], words[words.index(">") + 1]
    capsys.readouterr()
    assert main(words[1:]) == 0, (line, capsys.readouterr().err)
    if target:
        Path(target).write_text(capsys.readouterr().out)


def test_readme_examples_run_after_making_their_placeholders(tmp_path, monkeypatch, capsys):
    usage, placeholders = _blocks()[:2]
    monkeypatch.chdir(tmp_path)
    for line in placeholders:
        _run(line, capsys)
    for line in usage:
        if line.startswith("flightsim trim"):  # JSBSim trim: tests/test_trim.py
            continue
        _run(line, capsys)
    for made in ("fc2.json", "runs/final.mcap", "runs/fc1_cw-1.mcap", "from_flight.csv",
                 "runs/final.csv", "fc2.png", "out.mcap", "cmds.csv", "chirp.csv", "omct/omct.csv", "omct/omct.png",
                 "best.toml", "mpc.png", "mpc.toml"):
        assert (tmp_path / made).is_file(), made
