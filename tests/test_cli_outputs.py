"""Issue 19, item 2: every command checks every output it will write before it starts.

Each command is given an output in a folder that takes no new file, with its work replaced by a
function that fails the test if called: the run must end at once with one line naming the option and
the user's path (never a temporary), exit 2, nothing written.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from flightsim.cli import main
from flightsim.cli.app import _user_path
from flightsim.cli.common import check_output
from flightsim.errors import FlightsimError
from maneuvers.atomic import TMP_MARK, temp_path


def _takes_no_file(folder: Path) -> bool:
    try:
        (folder / "probe").touch()
    except OSError:
        return True
    (folder / "probe").unlink()
    return False


@pytest.fixture
def locked(tmp_path) -> Path:
    """A folder this user cannot create a file in: a read-only one, or /sys (root ignores modes, but
    sysfs takes no new file even from root, while ``os.access`` says it is writable)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    if _takes_no_file(ro):
        yield ro
        ro.chmod(0o700)
        return
    ro.chmod(0o700)
    for cand in (Path("/sys"), Path("/proc")):
        if cand.is_dir() and _takes_no_file(cand):
            yield cand
            return
    pytest.skip("no folder that refuses a new file")


def _forbid(monkeypatch, target: str) -> None:
    module, name = target.rsplit(".", 1)

    def work(*args, **kwargs):
        raise AssertionError(f"{target} ran before the outputs were checked")

    monkeypatch.setattr(f"{module}.{name}", work)


# (command line with {} for the output, option named, the work that must not start)
CASES = [
    (["fly", "fc1", "--out", "{}/f.mcap", "--no-plot"], "--out", "flightsim.fly.loop.Flight"),
    (["fly", "fc1", "-c", "final", "-c", "fc1/af1-1", "--out", "{}/flights", "--no-plot"], "--out",
     "flightsim.fly.loop.Flight"),
    (["fly", "fc1", "--plot", "{}/plots"], "--plot", "flightsim.fly.loop.Flight"),
    (["replay", "fc1", "--out", "{}/r.csv"], "--out", "flightsim.replay.Replay"),
    (["replay", "fc1", "-c", "final", "-c", "fc1/af1-1", "--out", "{}/runs"], "--out", "flightsim.replay.Replay"),
    (["replay", "fc1", "--plot", "{}/r.png"], "--plot", "flightsim.replay.Replay"),
    (["sweep", "thesis", "--out", "{}/sweep"], "--out", "flightsim.sweep.runner.run_sweep"),
    (["tune", "--out", "{}/t.toml"], "--out", "flightsim.design.tune.tune"),
    (["sysid", "--out", "{}/s.toml"], "--out", "flightsim.design.sysid.excite_plant"),
    (["sysid", "--plot", "{}/s.png"], "--plot", "flightsim.design.sysid.excite_plant"),
    (["sysid", "--record", "{}/s.csv"], "--record", "flightsim.design.sysid.excite_plant"),
    (["design", "--plot", "{}/d.png"], "--plot", "flightsim.design.root_locus.design"),
    (["schedule", "--out", "{}/k.toml"], "--out", "flightsim.design.schedule.Schedule"),
    (["schedule", "--plot", "{}/k.png"], "--plot", "flightsim.design.schedule.Schedule"),
    (["omct", "--out", "{}/omct"], "--out", "flightsim.fidelity.omct.run_omct"),
    (["maneuver", "step", "-p", "amplitude=1", "--out", "{}/m.csv"], "--out", "flightsim.cli.maneuver.build"),
    (["import", "no-such.tlog", "--out", "{}/h.csv"], "--out", "flightsim.mavlink.require_pymavlink"),
]


@pytest.mark.parametrize("args, option, work", CASES, ids=[" ".join(c[0][:2]) + " " + c[1] for c in CASES])
def test_an_unwritable_output_stops_the_command_before_its_work(locked, tmp_path, monkeypatch, capsys,
                                                                  args, option, work):
    _forbid(monkeypatch, work)
    monkeypatch.chdir(tmp_path)
    before = sorted(os.listdir(locked))
    argv = [a.format(locked) for a in args]
    user_path = argv[argv.index(option) + 1]
    assert main(argv) == 2
    cap = capsys.readouterr()
    assert "Traceback" not in cap.out + cap.err
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flightsim: error: "), cap.err
    assert f"{option} {user_path}:" in lines[0] and "not writable" in lines[0]
    assert TMP_MARK not in lines[0]
    assert sorted(os.listdir(locked)) == before


def test_the_check_refuses_a_folder_for_a_file_a_file_for_a_folder_and_a_missing_folder(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "f.csv").write_text("")
    with pytest.raises(FlightsimError, match=r"^--out .*/d: is a folder"):
        check_output(tmp_path / "d", "--out")
    with pytest.raises(FlightsimError, match=r"^--out .*/f.csv: exists and is not a folder"):
        check_output(tmp_path / "f.csv", "--out", folder=True)
    with pytest.raises(FlightsimError, match=r"^--plot .*/no/p.png: folder .*/no does not exist"):
        check_output(tmp_path / "no" / "p.png", "--plot")
    # missing folders the command makes are fine where the nearest existing one takes a file ...
    check_output(tmp_path / "a" / "b" / "c", "--out", folder=True, parents=True)
    check_output(tmp_path / "f.csv", "--out")  # ... and so is a file to be replaced
    # ... and the check leaves nothing behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "f.csv"]


def test_an_error_naming_a_temporary_names_the_output():
    target = Path("/somewhere/t.toml")
    assert _user_path(str(temp_path(target, 13069))) == str(target)
    assert _user_path("/somewhere/.hidden.csv") == "/somewhere/.hidden.csv"
