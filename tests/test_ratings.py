"""Ratings: the thesis's scale and questionnaire asked on standard input (bad answers asked again),
stored in the recording's metadata without touching its data, gathered by `flightsim ratings` into
the table the validation reads; `flightsim experiment` flies a plan in its seeded order, blind."""

import csv
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flightsim.errors import FlightsimError
from flightsim.ratings.ask import ask, rating, yes_no
from flightsim.ratings.scale import ATTRIBUTES, NOT_ASKED, QUESTIONS, RECORD
from flightsim.ratings.store import COLUMNS, add_records, metadata

ROOT = Path(__file__).resolve().parents[1]
# Table 5.7's AF1-1 row at FC I (smoothness .. overall) and a Table 5.8-like set of answers
AF1_1 = {"smoothness": "1", "sense": "1", "amplitude": "2", "phase_lag": "1", "discomfort": "1",
         "disorientation": "1", "overall": "1"}
GOOD = ["1", "1", "2", "1", "1", "1", "1", "yes", "yes", "no", "yes, it helped", "yes", "yes"]


def _cli(*args, stdin="", cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "flightsim.cli", *map(str, args)], input=stdin, capture_output=True,
                          text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A 4 s flight of the thesis preset fc1/af1-1 on fc1, recorded."""
    from cueing.presets import load_config
    from flightsim.fly.loop import Flight
    from flightsim.fly.record import fly_recorded
    from flightsim.fly.scenario import load_scenario

    path = tmp_path_factory.mktemp("rated") / "af1.mcap"
    flight = Flight(load_scenario("fc1", {"duration_s": 4.0}), [load_config("fc1/af1-1", [])])
    _, written = fly_recorded(flight, [path])
    return written[0]


def test_the_scale_and_questionnaire_are_the_validations_seven_and_the_thesiss_seven():
    from flightsim.fidelity.report import RATING_COLUMNS
    from flightsim.sweep.validation import ATTRIBUTES as VALIDATED

    keys = [a.key for a in ATTRIBUTES]
    assert len(keys) == 7 and set(keys) == set(VALIDATED)
    assert {f"pilot_{k}" for k in keys} == set(RATING_COLUMNS)
    assert len(QUESTIONS) == 7 and [q.yes_no for q in QUESTIONS] == [True] * 6 + [False]
    assert set(COLUMNS) >= {"preset", "condition", "status", *RATING_COLUMNS}


@pytest.mark.parametrize("text, want", [("3", 3), (" 5\n", 5), ("1", 1), ("0", None), ("6", None), ("2.5", None),
                                        ("x", None), ("", None), ("-1", None)])
def test_a_rating_is_a_whole_number_from_1_to_5(text, want):
    assert rating(text) == want


@pytest.mark.parametrize("text, want", [("y", "yes"), ("No", "no"), ("yes, it helped", "yes, it helped"),
                                        ("no - a bit late", "no, a bit late"), ("yessir", None), ("maybe", None),
                                        ("", None)])
def test_a_yes_no_answer_starts_with_yes_or_no(text, want):
    assert yes_no(text) == want


def test_bad_answers_are_asked_again_and_question_7_follows_a_no():
    lines = iter(["0\n", "1\n", "x\n", "1\n", "2\n", "1\n", "1\n", "1\n", "3\n",
                  "yes\n", "perhaps\n", "y\n", "n\n", "y\n", "y\n", "no\n", "\n", "more amplitude\n"])
    said = []
    out = ask(lambda: next(lines), said.append)
    assert [out[a.key] for a in ATTRIBUTES] == ["1", "1", "2", "1", "1", "1", "3"]
    assert [out[q.key] for q in QUESTIONS] == ["yes", "yes", "no", "yes", "yes", "no", "more amplitude"]
    assert sum("not an answer" in s for s in said) == 4        # 0, x, perhaps, the empty line


def test_question_7_is_not_asked_after_a_yes():
    lines = iter(s + "\n" for s in GOOD)
    out = ask(lambda: next(lines), lambda s: None)
    assert out["q6"] == "yes" and out["q7"] == NOT_ASKED


def test_the_input_ending_early_is_an_error_naming_where():
    lines = iter(["1\n", "2\n", ""])
    with pytest.raises(FlightsimError, match="ended at Amplitude; nothing was stored"):
        ask(lambda: next(lines), lambda s: None)


def _data_section(path: Path) -> bytes:
    raw = path.read_bytes()
    import struct

    return raw[:struct.unpack_from("<Q", raw, len(raw) - 8 - 29 + 9)[0] - 13]


def test_rate_on_stdin_lands_in_the_metadata_and_keeps_the_flight(flown, tmp_path):
    from mcap.reader import make_reader

    from maneuvers.io import read_history

    path = tmp_path / "r.mcap"
    shutil.copy(flown, path)
    before = read_history(flown)
    stdin = "\n".join(["7", *GOOD[:3], "maybe", *GOOD[3:]]) + "\n"
    r = _cli("rate", path, stdin=stdin)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("not an answer") == 2
    rec = metadata(path)[RECORD]
    assert {k: rec[k] for k in AF1_1} == AF1_1
    assert [rec[q.key] for q in QUESTIONS] == GOOD[7:] + [NOT_ASKED]
    # the data section is the original's byte for byte; the file reads back whole, CRCs checked
    assert _data_section(flown) == path.read_bytes()[:len(_data_section(flown))]
    with open(path, "rb") as f:
        n = sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages())
    with open(flown, "rb") as f:
        assert n == sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages())
    after = read_history(path)
    assert after.names == before.names and all((after[c] == before[c]).all() for c in before.names)
    # rated again: the newer record is the one read
    again = "\n".join(["2", *GOOD[1:]]) + "\n"
    assert _cli("rate", path, stdin=again).returncode == 0
    assert metadata(path)[RECORD]["smoothness"] == "2"


def test_input_ending_early_leaves_the_recording_untouched(flown, tmp_path):
    path = tmp_path / "r.mcap"
    shutil.copy(flown, path)
    r = _cli("rate", path, stdin="1\n1\n")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == "flightsim: error: ratings: the input ended at Amplitude; nothing " \
                                                "was stored"
    assert path.read_bytes() == flown.read_bytes()


def test_a_rewrite_that_fails_keeps_the_original_and_leaves_no_temporary(flown, tmp_path, monkeypatch):
    import maneuvers.io.mcap as m

    path = tmp_path / "r.mcap"
    shutil.copy(flown, path)

    def half(raw, stream, records):
        stream.write(raw[:1000])
        raise KeyboardInterrupt          # as Ctrl-C in the middle of the rewrite

    monkeypatch.setattr(m, "append_metadata", half)
    with pytest.raises(KeyboardInterrupt):
        add_records(path, {RECORD: AF1_1})
    assert path.read_bytes() == flown.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]


def test_rate_refuses_what_is_not_a_flight_recording(tmp_path):
    csv_file = tmp_path / "x.mcap"
    csv_file.write_text("t_s,az_fps2\n0,1\n")
    r = _cli("rate", csv_file, stdin="\n".join(GOOD) + "\n")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a valid MCAP recording" in r.stderr


def test_ratings_gathers_the_table_the_validation_reads(flown, tmp_path):
    from flightsim.sweep.validation import _rated_means

    shutil.copy(flown, tmp_path / "a.mcap")
    shutil.copy(flown, tmp_path / "unrated.mcap")
    add_records(tmp_path / "a.mcap", {RECORD: {**AF1_1, **{q.key: "yes" for q in QUESTIONS}}})
    r = _cli("ratings", tmp_path)
    assert r.returncode == 0, r.stderr
    assert "1 of 2 flight recordings rated" in r.stdout
    with open(tmp_path / "ratings.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and tuple(rows[0]) == COLUMNS
    row = rows[0]
    assert (row["preset"], row["condition"], row["status"], row["recording"]) == ("fc1/af1-1", "I", "ok", "a.mcap")
    # the validation's own reader takes the row as it takes the thesis's
    means = _rated_means(rows, ["corr_az"])
    assert means["I"]["fc1/af1-1"]["ratings"] == {k: float(v) for k, v in AF1_1.items()}


def test_ratings_of_a_folder_without_ratings_is_an_error(flown, tmp_path):
    shutil.copy(flown, tmp_path / "a.mcap")
    r = _cli("ratings", tmp_path)
    assert r.returncode == 2 and "no rated recording among its 1 flight recordings" in r.stderr


PLAN = """configs = ["fc1/cw-1", "fc1/af1-1"]
scenario = "fc1"
order_seed = {seed}
duration_s = 4.0
"""


def test_experiment_flies_the_plan_in_its_seeded_order_blind_and_rated(tmp_path):
    from flightsim.cli.experiment import flight_order

    configs = ["fc1/cw-1", "fc1/af1-1"]
    seed = next(s for s in range(50) if flight_order(2, s) == [1, 0])     # an order that is not the plan's
    plan = tmp_path / "session.toml"
    plan.write_text(PLAN.format(seed=seed))
    stdin = "\n".join(GOOD + ["2", *GOOD[1:6], "3", *GOOD[7:12], "no", "the first felt better"]) + "\n"
    r = _cli("experiment", plan, "--quiet", stdin=stdin, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "configuration 1 of 2" in r.stderr and "configuration 2 of 2" in r.stderr
    assert not any(c in r.stderr + r.stdout for c in configs + ["cw-1", "af1-1", "CW", "AF1"])   # blind
    out = tmp_path / "session"
    assert sorted(p.name for p in out.iterdir()) == ["flight-01.mcap", "flight-02.mcap"]
    meta = [metadata(out / f"flight-0{i}.mcap") for i in (1, 2)]
    assert [m["config"]["name"] for m in meta] == [configs[i] for i in flight_order(2, seed)]
    assert [m["experiment"]["flight"] for m in meta] == ["1", "2"] and meta[1]["experiment"]["of"] == "2"
    assert meta[0][RECORD]["overall"] == "1" and meta[1][RECORD]["overall"] == "3"
    assert meta[1][RECORD]["q7"] == "the first felt better"
    r = _cli("ratings", out, "--quiet")
    with open(out / "ratings.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(x["preset"], x["pilot_overall"], x["flight"]) for x in rows] == [
        ("fc1/af1-1", "1", "1 of 2"), ("fc1/cw-1", "3", "2 of 2")]


@pytest.mark.parametrize("text, message", [
    ('configs = ["final"]\ncolour = 1\n', "colour: unknown key"),
    ('configs = "final"\n', "configs: must be a list of strings"),
    ('configs = []\n', "configs: empty"),
    ('scenario = "fc1"\n', "configs: missing"),
    ('configs = ["final"]\norder_seed = -1\n', "order_seed: must be zero or positive"),
    ('configs = ["final"]\nrealtime = 1\n', "realtime: must be true or false"),
    ('configs = ["final", "nope"]\n', "configs[1] 'nope': "),
    ('configs = ["final"]\nduration_s = -2.0\n', "duration_s: must lie in (0, 36000] s"),
    ('configs = ["final"\n', "not valid TOML"),
    ('configs = ["final"]\npilot = "robot"\n', "pilot: must be one of scripted, stick, keys, got 'robot'"),
    ('configs = ["final"]\nstick_config = "s.toml"\n', "stick_config: sets up pilot = \"stick\""),
])
def test_a_bad_plan_is_one_line_naming_the_file_and_key(tmp_path, text, message):
    plan = tmp_path / "p.toml"
    plan.write_text(text)
    r = _cli("experiment", plan, stdin="")
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and f"{plan}: " in r.stderr and message in r.stderr, r.stderr
    assert not (tmp_path / "p").exists()


def test_fly_rate_asks_after_the_flight_and_stores_in_its_recording(tmp_path):
    out = tmp_path / "f.mcap"
    r = _cli("fly", "fc1", "--duration", "4", "--no-plot", "--quiet", "--json", "--out", out, "--rate",
             stdin="\n".join(GOOD) + "\n")
    assert r.returncode == 0, r.stderr
    assert r.stdout.lstrip().startswith("{")        # the summary's JSON on stdout, the questions on stderr
    assert {k: metadata(out)[RECORD][k] for k in AF1_1} == AF1_1


def test_fly_rate_refuses_several_configurations(tmp_path):
    r = _cli("fly", "fc1", "-c", "final", "-c", "fc1/cw-1", "--rate", "--out", tmp_path)
    assert r.returncode == 2 and "--rate: the pilot rates one configuration a flight" in r.stderr


def test_an_experiment_with_pilot_keys_is_flown_by_the_person_at_the_wall_clock(tmp_path):
    """pilot = "keys": the session's flight has the person's hands (no key pressed: the stick centred, the
    throttle at the trim, where the scripted pilot would move them) and runs in real time."""
    plan = tmp_path / "person.toml"
    plan.write_text('configs = ["fc1/af1-1"]\nduration_s = 5.0\npilot = "keys"\n')
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy", "XDG_CONFIG_HOME": str(tmp_path)}
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "flightsim.cli", "experiment", str(plan), "--quiet"],
                       input="\n".join(GOOD) + "\n", capture_output=True, text=True, cwd=tmp_path, timeout=300, env=env)
    assert r.returncode == 0, r.stderr
    assert time.monotonic() - t0 > 5.0                         # the wall clock's pace
    import json

    from mcap.reader import make_reader

    with open(tmp_path / "person" / "flight-01.mcap", "rb") as f:
        ctl = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/pilot/controls"])]
    after = [c for c in ctl if c["t_s"] > 3.5]               # past the settle, the hands are the person's
    assert len(after) > 60 and all(c["pitch_stick"] == 0.0 and c["roll_stick"] == 0.0 for c in after)
    assert len({c["throttle"] for c in after}) == 1
    assert metadata(tmp_path / "person" / "flight-01.mcap")[RECORD]["overall"] == "1"
