"""History files: bit-for-bit round trips, the MCAP layout, every bad input, atomic writes."""

import json
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer

from maneuvers import FrameTable, HistoryError, level_flight, read_history, write_frames
from maneuvers import io as mio

HEADER = "t_s,ax_fps2,ay_fps2,az_fps2,p_dps,qbar_psf\n"


def _row(t, az=-32.174):
    return f"{t!r},0,0,{az!r},0,134\n"


def _csv(tmp_path, text, name="h.csv"):
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return path


def _err(path, **kw) -> HistoryError:
    with pytest.raises(HistoryError) as info:
        read_history(path, **kw)
    return info.value


def _awkward_table(n=240):
    """Every column group, values that are hard to print: subnormals, -0.0, huge, 0.1+0.2."""
    rng = np.random.default_rng(7)
    base = level_flight(n / 60.0)
    special = np.array([5e-324, -0.0, 1.7976931348623157e308, 0.1 + 0.2, np.pi, -1e-310])
    odd = rng.normal(size=n) * 10.0 ** rng.integers(-20, 20, size=n)
    odd[: special.size] = special
    cols = {
        "kp": rng.normal(size=n),
        "theta_cmd_deg": odd,
        "accel_meas_v": rng.normal(size=n),
        "az_cab_fps2": -32.174 + rng.normal(size=n),
        "azhf_fps2": rng.normal(size=n) / 3.0,
    }
    return base.with_columns(cols)


def _bits(table):
    return {n: a.tobytes() for n, a in table.items()}


def test_csv_round_trip_is_bit_for_bit(tmp_path):
    table = _awkward_table()
    write_frames(tmp_path / "a.csv", table)
    back = read_history(tmp_path / "a.csv")
    assert back.names == table.names
    assert _bits(back) == _bits(table)
    assert back.metadata == {}  # CSV carries columns only
    assert (tmp_path / "a.csv").read_text().splitlines()[0] == ",".join(table.names)


def test_mcap_round_trip_is_bit_for_bit_with_metadata_and_order(tmp_path):
    table = _awkward_table()
    table.metadata.update({"config": {"toml": "[cueing]\nalgorithm = \"af1\"\n"}, "run": {"seed": "3"}})
    write_frames(tmp_path / "a.mcap", table)
    back = read_history(tmp_path / "a.mcap")
    assert back.equals(table)
    assert back.names == table.names  # internals interleaved with other groups keep their place


def test_mcap_layout_channels_schemas_and_log_times(tmp_path):
    table = _awkward_table(30)
    write_frames(tmp_path / "a.mcap", table)
    with open(tmp_path / "a.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == {"/aircraft/pilot_station", "/plant/feedback", "/cueing/command", "/plant/truth",
                                 "/cueing/internal"}
        want = {"/aircraft/pilot_station": ["t_s", "ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf"],
                "/plant/feedback": ["t_s", "accel_meas_v"], "/cueing/command": ["t_s", "theta_cmd_deg"],
                "/plant/truth": ["t_s", "az_cab_fps2"], "/cueing/internal": ["t_s", "kp", "azhf_fps2"]}
        for topic, ch in channels.items():
            assert ch.message_encoding == "json"
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "jsonschema"
            body = json.loads(schema.data)
            assert list(body["properties"]) == want[topic] and body["required"] == want[topic]
            assert all(p["type"] == "number" for p in body["properties"].values())
        seen = {topic: 0 for topic in channels}
        t = table["t_s"]
        for _, ch, msg in reader.iter_messages():
            k = seen[ch.topic]
            data = json.loads(msg.data)
            assert list(data) == want[ch.topic]
            assert data["t_s"] == t[k] and msg.log_time == round(t[k] * 1e9)
            seen[ch.topic] += 1
        assert set(seen.values()) == {30}
        names = {m.name for m in reader.iter_metadata()}
        assert mio.TABLE_RECORD in names


def test_mcap_writes_only_channels_with_columns(tmp_path):
    write_frames(tmp_path / "l.mcap", level_flight(1.0))
    with open(tmp_path / "l.mcap", "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert topics == {"/aircraft/pilot_station"}
    assert read_history(tmp_path / "l.mcap").equals(level_flight(1.0))


def test_mcap_extra_topics_are_written_and_ignored_by_the_reader(tmp_path):
    table = level_flight(2.0)
    n = table.n_frames
    extra = {"/formation/error": {"dx_ft": np.linspace(-5.0, 5.0, n), "dz_ft": np.full(n, 0.25)}}
    write_frames(tmp_path / "x.mcap", table, extra_topics=extra)
    assert read_history(tmp_path / "x.mcap").equals(table)
    with open(tmp_path / "x.mcap", "rb") as f:
        msgs = [json.loads(m.data) for _, ch, m in make_reader(f).iter_messages(topics=["/formation/error"])]
    assert [m["t_s"] for m in msgs] == table["t_s"].tolist()
    assert [m["dx_ft"] for m in msgs] == extra["/formation/error"]["dx_ft"].tolist()
    with pytest.raises(HistoryError, match="one of the frame table's"):
        write_frames(tmp_path / "y.mcap", table, extra_topics={"/plant/truth": {"a": np.zeros(n)}})
    with pytest.raises(HistoryError, match="dz_ft is missing or has 3 frames"):
        write_frames(tmp_path / "y.mcap", table, extra_topics={"/e": {"dz_ft": np.zeros(3)}})
    assert not (tmp_path / "y.mcap").exists()


def test_mcap_of_the_earlier_topic_names_still_reads(tmp_path):
    # files written before the flight recordings used /inputs, /feedback, /commands, /truth, /internals
    from mcap.well_known import MessageEncoding, SchemaEncoding
    from mcap.writer import Writer

    with open(tmp_path / "old.mcap", "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("s", SchemaEncoding.JSONSchema, b"{}")
        chans = {t: w.register_channel(t, MessageEncoding.JSON, sid) for t in ("/inputs", "/truth")}
        for k in range(3):
            t = 0.5 * k
            w.add_message(chans["/inputs"], log_time=int(t * 1e9), publish_time=int(t * 1e9), data=json.dumps(
                {"t_s": t, "ax_fps2": 0.0, "ay_fps2": 0.0, "az_fps2": -32.174, "p_dps": 0.0, "qbar_psf": 134.0}).encode())
            w.add_message(chans["/truth"], log_time=int(t * 1e9), publish_time=int(t * 1e9),
                          data=json.dumps({"t_s": t, "az_cab_fps2": -32.0 - k}).encode())
        w.finish()
    h = read_history(tmp_path / "old.mcap")
    assert h["az_cab_fps2"].tolist() == [-32.0, -33.0, -34.0] and h["qbar_psf"].tolist() == [134.0] * 3


def test_require_and_extra_columns(tmp_path):
    path = _csv(tmp_path, "t_s,kp\n0,1\n0.5,2\n")
    table = read_history(path, require=("kp",))
    assert table.names == ("t_s", "kp") and table.dt_s == 0.5
    err = _err(path)
    assert "'ax_fps2'" in str(err) and "'qbar_psf'" in str(err) and "the file has: t_s, kp" in str(err)


def test_bom_crlf_blank_lines_and_tiny_jitter_are_accepted(tmp_path):
    rows = "".join(_row(k / 60 * (1 + 1e-9 * (k % 2))) for k in range(5))
    path = _csv(tmp_path, ("\ufeff" + HEADER + rows + "\n\n").replace("\n", "\r\n").encode())
    assert read_history(path).n_frames == 5


# --- bad input, CSV -------------------------------------------------------------

def test_missing_file(tmp_path):
    err = _err(tmp_path / "nope.csv")
    assert "file not found" in str(err) and err.path.endswith("nope.csv")


@pytest.mark.parametrize("text", ["", "  \n\n"])
def test_empty_file(tmp_path, text):
    assert "empty" in str(_err(_csv(tmp_path, text)))


def test_header_only(tmp_path):
    assert "no data rows" in str(_err(_csv(tmp_path, HEADER)))


def test_single_frame(tmp_path):
    assert "at least two" in str(_err(_csv(tmp_path, HEADER + _row(0.0))))


def test_missing_required_column_is_named(tmp_path):
    err = _err(_csv(tmp_path, "t_s,ax_fps2,ay_fps2,p_dps,qbar_psf\n0,0,0,0,134\n1,0,0,0,134\n"))
    assert "missing required column 'az_fps2'" in str(err)


def test_duplicate_column(tmp_path):
    err = _err(_csv(tmp_path, "t_s,az_fps2,az_fps2\n0,1,1\n1,1,1\n"))
    assert err.column == "az_fps2" and err.row == 1 and "duplicate" in err.message and "2 and 3" in err.message


def test_empty_header_cell(tmp_path):
    assert "header cell 2 is empty" in str(_err(_csv(tmp_path, "t_s,,x\n0,1,1\n")))


def test_non_numeric_cell_names_line_and_column(tmp_path):
    text = HEADER + _row(0.0) + "\n" + "0.0166,0,0,abc,0,134\n"  # blank line 3: the bad row is line 4
    err = _err(_csv(tmp_path, text))
    assert (err.row, err.column) == (4, "az_fps2") and "'abc'" in err.message
    err = _err(_csv(tmp_path, HEADER + _row(0.0) + "0.5,0,,1,0,134\n"))
    assert (err.row, err.column, err.message) == (3, "ay_fps2", "empty cell")


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "NaN", "1e999"])
def test_non_finite_value_is_an_error(tmp_path, bad):
    err = _err(_csv(tmp_path, HEADER + _row(0.0) + _row(0.5) + f"1.0,0,0,{bad},0,134\n"))
    assert (err.row, err.column) == (4, "az_fps2") and "non-finite" in err.message


def test_ragged_row(tmp_path):
    err = _err(_csv(tmp_path, HEADER + _row(0.0) + "0.5,0,0,-32.174,0\n"))
    assert err.row == 3 and "5 cells" in err.message and "6 columns" in err.message


@pytest.mark.parametrize("t2", [0.5, 0.25])
def test_time_not_strictly_increasing_names_first_bad_row(tmp_path, t2):
    text = HEADER + _row(0.0) + _row(0.5) + _row(t2) + _row(0.2)
    err = _err(_csv(tmp_path, text))
    assert (err.row, err.column) == (4, "t_s") and "strictly increase" in err.message


def test_non_uniform_frame_time_names_the_row(tmp_path):
    times = [0.0, 0.1, 0.2, 0.3, 0.5, 0.6, 0.7]  # one frame missing before line 6
    err = _err(_csv(tmp_path, HEADER + "".join(_row(t) for t in times)))
    assert (err.row, err.column) == (6, "t_s") and "evenly spaced" in err.message


@pytest.mark.parametrize("blob", [bytes(range(256)) * 4, b"\xff\xfe\x80\x81 t_s,az"])
def test_binary_garbage_csv(tmp_path, blob):
    err = _err(_csv(tmp_path, blob))
    assert "binary" in err.message


def test_unsupported_suffix_and_folder(tmp_path):
    assert "use .csv or .mcap" in str(_err(_csv(tmp_path, HEADER, name="h.txt")))
    (tmp_path / "d.csv").mkdir()
    assert "folder" in str(_err(tmp_path / "d.csv"))


# --- bad input, MCAP ------------------------------------------------------------

def _raw_mcap(path, messages_by_topic):
    """An MCAP with JSON messages written verbatim (no checks), for malformed cases."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        for topic, messages in messages_by_topic.items():
            sid = w.register_schema(topic, "jsonschema", b"{}")
            ch = w.register_channel(topic, "json", sid)
            for i, body in enumerate(messages):
                w.add_message(ch, log_time=i, publish_time=i, data=body.encode())
        w.finish()
    return path


def _frames(n, override=None):
    override = override or {}
    out = []
    for i in range(n):
        d = {"t_s": i * 0.5, "ax_fps2": 0.0, "ay_fps2": 0.0, "az_fps2": -32.174, "p_dps": 0.0, "qbar_psf": 134.0}
        d.update(override.get(i, {}))
        out.append(json.dumps(d))
    return out


def test_mcap_garbage_truncated_and_empty(tmp_path):
    (tmp_path / "g.mcap").write_bytes(bytes(range(256)) * 8)
    assert "not a valid MCAP" in str(_err(tmp_path / "g.mcap"))
    write_frames(tmp_path / "ok.mcap", level_flight(10.0))
    raw = (tmp_path / "ok.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(raw[: len(raw) // 2])
    assert "not a valid MCAP" in str(_err(tmp_path / "cut.mcap"))
    (tmp_path / "e.mcap").write_bytes(b"")
    assert "empty" in str(_err(tmp_path / "e.mcap"))


def test_mcap_without_frames(tmp_path):
    path = _raw_mcap(tmp_path / "n.mcap", {"/other": ['{"x": 1}'], "/inputs": []})
    assert "no frames" in str(_err(path))


def test_mcap_non_finite_and_non_numeric_values(tmp_path):
    nan = _frames(4, {2: {"az_fps2": float("nan")}})
    err = _err(_raw_mcap(tmp_path / "a.mcap", {"/inputs": nan}))
    assert (err.row, err.column) == (3, "az_fps2") and "non-finite" in err.message
    text = _frames(4, {1: {"p_dps": "fast"}})
    err = _err(_raw_mcap(tmp_path / "b.mcap", {"/inputs": text}))
    assert (err.row, err.column) == (2, "p_dps") and "not a number" in err.message
    junk = _frames(3) + ["\x00\x01 not json"]
    assert _err(_raw_mcap(tmp_path / "c.mcap", {"/inputs": junk})).row == 4


def test_mcap_ragged_and_mismatched_channels(tmp_path):
    frames = _frames(4)
    frames[2] = json.dumps({k: v for k, v in json.loads(frames[2]).items() if k != "qbar_psf"})
    err = _err(_raw_mcap(tmp_path / "r.mcap", {"/inputs": frames}))
    assert err.row == 3 and "lacks qbar_psf" in err.message
    short = [json.dumps({"t_s": i * 0.5, "kp": 1.0}) for i in range(3)]
    err = _err(_raw_mcap(tmp_path / "m.mcap", {"/inputs": _frames(4), "/internals": short}))
    assert "3 frames" in err.message and "4" in err.message
    dup = [json.dumps({"t_s": i * 0.5, "az_fps2": 1.0}) for i in range(4)]
    err = _err(_raw_mcap(tmp_path / "d.mcap", {"/inputs": _frames(4), "/internals": dup}))
    assert err.column == "az_fps2" and "duplicate" in err.message


def test_mcap_time_checks_use_frame_numbers(tmp_path):
    frames = _frames(5, {3: {"t_s": 1.0}})  # frame 4 repeats frame 3's time
    err = _err(_raw_mcap(tmp_path / "t.mcap", {"/inputs": frames}))
    assert (err.row, err.column) == (4, "t_s")


# --- writing ---------------------------------------------------------------------

def test_write_refuses_non_finite_and_keeps_existing_file(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("precious")
    bad = level_flight(1.0).with_columns({"kp": np.r_[np.zeros(59), np.nan]})
    with pytest.raises(HistoryError) as info:
        write_frames(path, bad)
    assert (info.value.row, info.value.column) == (60, "kp")
    assert path.read_text() == "precious"


def test_write_refuses_uneven_time_and_negative_mcap_time(tmp_path):
    uneven = FrameTable({"t_s": [0.0, 1.0, 3.0]})
    with pytest.raises(HistoryError, match="evenly spaced"):
        write_frames(tmp_path / "u.csv", uneven)
    neg = FrameTable({"t_s": [-1.0, 0.0, 1.0]})
    write_frames(tmp_path / "neg.csv", neg)  # fine in CSV
    with pytest.raises(HistoryError, match="negative"):
        write_frames(tmp_path / "neg.mcap", neg)
    reserved = level_flight(1.0)
    reserved.metadata[mio.TABLE_RECORD] = {"x": "y"}
    with pytest.raises(HistoryError, match="reserved"):
        write_frames(tmp_path / "r.mcap", reserved)


def test_write_to_missing_folder(tmp_path):
    with pytest.raises(HistoryError, match="does not exist"):
        write_frames(tmp_path / "no" / "x.csv", level_flight(1.0))


def test_failed_mcap_write_leaves_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "rec.mcap"
    path.write_bytes(b"old recording")
    calls = {"n": 0}
    original = mio._McapFile.add_chunk

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 1:
            raise RuntimeError("disk pulled out")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(mio.files, "ENCODE_FRAMES", 256)      # 600 frames: three chunks, the second fails
    monkeypatch.setattr(mio._McapFile, "add_chunk", failing)
    with pytest.raises(RuntimeError, match="disk pulled out"):
        write_frames(path, level_flight(10.0))
    assert path.read_bytes() == b"old recording"
    assert os.listdir(tmp_path) == ["rec.mcap"]


def test_failed_replace_is_a_history_error_and_cleans_up(tmp_path, monkeypatch):
    path = tmp_path / "h.csv"
    path.write_text("old")

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(mio.files.os, "replace", refuse)
    with pytest.raises(HistoryError, match="Permission denied"):
        write_frames(path, level_flight(1.0))
    assert path.read_text() == "old" and os.listdir(tmp_path) == ["h.csv"]


def test_overwrite_replaces_completely(tmp_path):
    path = tmp_path / "h.mcap"
    write_frames(path, _awkward_table(600))
    write_frames(path, level_flight(1.0))
    assert read_history(path).equals(level_flight(1.0))


def test_wrong_suffix_and_separator_hints(tmp_path):
    write_frames(tmp_path / "rec.mcap", level_flight(1.0))
    (tmp_path / "rec.csv").write_bytes((tmp_path / "rec.mcap").read_bytes())
    assert "give it the .mcap suffix" in str(_err(tmp_path / "rec.csv"))
    (tmp_path / "text.mcap").write_text(HEADER + _row(0.0) + _row(0.5))
    assert "give it the .csv suffix" in str(_err(tmp_path / "text.mcap"))
    semi = _csv(tmp_path, HEADER.replace(",", ";") + _row(0.0).replace(",", ";") + _row(0.5).replace(",", ";"))
    assert "separated by commas" in str(_err(semi))


def test_write_checks_metadata_changed_after_construction(tmp_path):
    table = level_flight(1.0)
    table.metadata["config"] = {"rate_hz": 60}
    with pytest.raises(HistoryError, match="strings"):
        write_frames(tmp_path / "m.mcap", table)
    assert not (tmp_path / "m.mcap").exists()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=2, max_size=30))
def test_any_finite_floats_round_trip_both_formats(tmp_path, values):
    n = len(values)
    table = FrameTable({"t_s": np.arange(n) / 60.0, "x_fps2": values, "phi_cmd_deg": values[::-1]})
    for suffix in (".csv", ".mcap"):
        path = tmp_path / f"h{suffix}"
        write_frames(path, table)
        assert read_history(path, require=()).equals(table)
