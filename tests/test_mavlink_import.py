"""flightsim import: MAVLink logs written here with pymavlink, good and broken, into histories."""

from __future__ import annotations

import math
import struct
import sys

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from pymavlink import DFReader  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from flightsim.cli import main  # noqa: E402
from flightsim.mavlink.logimport import import_log  # noqa: E402
from maneuvers.errors import HistoryError  # noqa: E402
from maneuvers.io import read_history  # noqa: E402

G0 = 9.80665
M_PER_FT = 0.3048
T0_EPOCH = 1.7e9
PA_PER_PSF = 47.880259  # 1 lbf/ft^2 in Pa


def qbar_psf_of(ias_mps):
    """Independent reference: 1/2 rho_0 V^2 in SI (rho_0 = 1.225 kg/m^3), then Pa -> psf."""
    return 0.5 * 1.225 * ias_mps**2 / PA_PER_PSF


# ---------------------------------------------------------------- tlog writer

def tlog_messages(duration_s=2.0, imu_hz=50.0, hud_hz=10.0, p_of=lambda t: 0.2, ias_mps=100.0, sysid=1):
    """(time, message) of a level flight rolling at p_of(t) rad/s: HIGHRES_IMU, ATTITUDE, VFR_HUD, GLOBAL_POSITION_INT."""
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    out = []
    for k in range(int(duration_s * imu_hz) + 1):
        t = k / imu_hz
        out.append((t, mav.highres_imu_encode(int(t * 1e6), 0.0, 0.0, -G0, p_of(t), 0.0, 0.0, 0, 0, 0,
                                               1013.0, 0.0, 0.0, 20.0, 0xFFFF)))
        out.append((t, mav.attitude_encode(int(t * 1e3), 0.1, 0.05, 3.0, p_of(t), 0.0, 0.0)))
    for k in range(int(duration_s * hud_hz) + 1):
        t = k / hud_hz
        out.append((t, mav.vfr_hud_encode(ias_mps, ias_mps, 90, 50, 600.0, 0.0)))
        out.append((t, mav.global_position_int_encode(int(t * 1e3), 0, 0, 610000, 600000, 0, 0, 0, 9000)))
    out.sort(key=lambda x: x[0])
    return mav, out


def tlog_bytes(mav, msgs):
    """A tlog: each message packed (by ``mav``, or the sender given as a third item), preceded by its
    8-byte big-endian microsecond time (mavutil's format)."""
    return b"".join(struct.pack(">Q", int(round((T0_EPOCH + x[0]) * 1e6))) + x[1].pack(x[2] if len(x) > 2 else mav)
                    for x in msgs)


def write_tlog(path, **kw):
    mav, msgs = tlog_messages(**kw)
    path.write_bytes(tlog_bytes(mav, msgs))
    return path


# ---------------------------------------------------------------- dataflash writer

FMT = DFReader.DFFormat(0x80, "FMT", 89, "BBnNZ", "Type,Length,Name,Format,Columns")
BIN_FORMATS = {
    "IMU": (0x81, "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"),
    "ATT": (0x82, "Qffffff", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw"),
    "ARSP": (0x83, "QBff", "TimeUS,I,Airspeed,DiffPress"),
    "GPS": (0x84, "QBBLLf", "TimeUS,I,Status,Lat,Lng,Alt"),
}


def bin_bytes(records, formats=BIN_FORMATS):
    """A DataFlash log: an FMT record per type (pymavlink's DFMessage packs both), then the records."""
    fmts, parts = {}, []
    for name, (typ, fmt, cols) in formats.items():
        f = DFReader.DFFormat(typ, name, 0, fmt, cols)
        f.len = 3 + struct.calcsize(f.msg_struct)
        fmts[name] = f
        parts.append(DFReader.DFMessage(FMT, [typ, f.len, name.encode(), fmt.encode(), cols.encode()], False,
                                        None).get_msgbuf())
    parts += [DFReader.DFMessage(fmts[name], list(values), False, None).get_msgbuf() for name, values in records]
    return b"".join(parts)


def bin_records(duration_s=2.0, imu_hz=100.0, p_of=lambda t: 0.2, ias_mps=80.0, alt_m=500.0):
    rec = []
    for k in range(int(duration_s * imu_hz) + 1):
        t = k / imu_hz
        us = int(round(t * 1e6)) + 1_000_000
        rec.append(("IMU", (us, 0, p_of(t), 0.0, 0.0, 0.0, 0.0, -G0)))
        rec.append(("IMU", (us, 1, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0)))   # a second IMU: ignored
        if k % 4 == 0:
            rec.append(("ATT", (us, 0.0, 5.0, 0.0, 2.0, 0.0, 350.0)))
            rec.append(("ARSP", (us, 0, ias_mps, 0.0)))
            rec.append(("GPS", (us, 0, 3, 0, 0, alt_m)))
    return rec


# ---------------------------------------------------------------- good logs

def test_tlog_level_roll_gives_minus_g_roll_rate_and_qbar(tmp_path):
    res = import_log(write_tlog(tmp_path / "f.tlog", ias_mps=100.0), rate_hz=60.0)
    tab = res.table
    assert tab.dt_s == pytest.approx(1 / 60)
    assert np.allclose(tab["az_fps2"], -32.174, atol=1e-3)     # a level IMU at rest reads -g
    assert np.allclose(tab["ax_fps2"], 0.0) and np.allclose(tab["ay_fps2"], 0.0)
    assert np.allclose(tab["p_dps"], math.degrees(0.2), rtol=1e-6)
    assert np.allclose(tab["qbar_psf"], qbar_psf_of(100.0), rtol=1e-4)
    assert np.allclose(tab["alt_ft"], 610.0 / M_PER_FT, rtol=1e-9)
    assert np.allclose(tab["phi_deg"], math.degrees(0.1), rtol=1e-6)
    assert res.sources["imu"] == "HIGHRES_IMU" and res.repairs == [] and res.gaps == []


def test_lever_arm_adds_the_rate_and_rate_derivative_terms(tmp_path):
    """p = alpha t, r = (0, 0, h): w' x r = (0, -alpha h, 0), w x (w x r) = (0, 0, -p^2 h)."""
    alpha, h = 0.5, 4.0
    path = write_tlog(tmp_path / "ramp.tlog", p_of=lambda t: alpha * t, imu_hz=100.0)
    tab = import_log(path, rate_hz=50.0, lever_arm_ft=(0.0, 0.0, h)).table
    p = np.radians(tab["p_dps"])
    inner = slice(2, -2)   # central differences are exact on a ramp; the ends are one-sided
    # the log's float32 rates (7 digits) differenced over 10 ms: 1e-4 of the 2 ft/s^2
    assert np.allclose(tab["ay_fps2"][inner], -alpha * h, rtol=1e-4)
    assert np.allclose(tab["az_fps2"], -G0 / M_PER_FT - p * p * h, rtol=1e-6)
    assert np.allclose(tab["ax_fps2"], 0.0)


def test_centripetal_term_of_a_forward_arm(tmp_path):
    """Constant roll rate only: a station 10 ft ahead feels nothing, 3 ft to the right -p^2 y in y."""
    path = write_tlog(tmp_path / "roll.tlog", p_of=lambda t: 1.0)
    tab = import_log(path, lever_arm_ft=(10.0, 3.0, 0.0)).table
    assert np.allclose(tab["ax_fps2"], 0.0, atol=1e-9)
    assert np.allclose(tab["ay_fps2"], -1.0 * 3.0, rtol=1e-6)


def test_bin_log_reads_imu_instance_zero_and_airspeed(tmp_path):
    path = tmp_path / "f.bin"
    path.write_bytes(bin_bytes(bin_records(ias_mps=80.0)))
    res = import_log(path, rate_hz=60.0)
    tab = res.table
    assert np.allclose(tab["az_fps2"], -32.174, atol=1e-3)
    assert np.allclose(tab["p_dps"], math.degrees(0.2), rtol=1e-6)
    assert np.allclose(tab["qbar_psf"], qbar_psf_of(80.0), rtol=1e-4)
    assert np.allclose(tab["psi_deg"], 350.0, rtol=1e-6)
    assert np.allclose(tab["alt_ft"], 500.0 / M_PER_FT)
    assert res.sources["imu"] == "IMU" and res.repairs == []


def test_scaled_and_raw_imu_units(tmp_path):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    for kind in ("scaled", "raw"):
        msgs = []
        for k in range(101):
            t = k / 50
            if kind == "scaled":   # mG and mrad/s
                m = mav.scaled_imu_encode(int(t * 1e3), 0, 0, -1000, 200, 0, 0, 0, 0, 0)
            else:                  # counts: 2 counts per mG, 4 per mrad/s
                m = mav.raw_imu_encode(int(t * 1e6), 0, 0, -2000, 800, 0, 0, 0, 0, 0)
            msgs.append((t, m))
            if k % 5 == 0:
                msgs.append((t, mav.vfr_hud_encode(50.0, 50.0, 0, 0, 100.0, 0.0)))
        path = tmp_path / f"{kind}.tlog"
        path.write_bytes(tlog_bytes(mav, msgs))
        tab = import_log(path, raw_imu_scale=(0.5e-3, 0.25e-3)).table
        assert np.allclose(tab["az_fps2"], -32.174, atol=1e-3), kind
        assert np.allclose(tab["p_dps"], math.degrees(0.2), rtol=1e-6), kind


def test_ground_station_messages_of_other_systems_are_ignored(tmp_path):
    mav, msgs = tlog_messages()
    gcs_mav, other = tlog_messages(p_of=lambda t: 3.0, sysid=7)
    gcs = [(t, m, gcs_mav) for t, m in other if m.get_type() == "HIGHRES_IMU"][:10]   # fewer: not the vehicle
    path = tmp_path / "gcs.tlog"
    path.write_bytes(tlog_bytes(mav, sorted(msgs + gcs, key=lambda x: x[0])))
    assert np.allclose(import_log(path).table["p_dps"], math.degrees(0.2))


def test_cli_import_then_replay(tmp_path, capsys):
    log = write_tlog(tmp_path / "f.tlog", duration_s=3.0)
    for suffix in (".csv", ".mcap"):
        out = tmp_path / f"h{suffix}"
        assert main(["import", str(log), "--out", str(out), "--rate-hz", "30"]) == 0
        tab = read_history(out)
        assert tab.dt_s == pytest.approx(1 / 30)
        if suffix == ".mcap":
            assert "mavlink_import" in tab.metadata
        assert main(["replay", str(out), "-q", "--out", str(tmp_path / f"r{suffix}")]) == 0
    assert "imported" in capsys.readouterr().out


# ---------------------------------------------------------------- broken logs

def test_truncated_tlog_is_repaired_and_said(tmp_path):
    mav, msgs = tlog_messages()
    raw = tlog_bytes(mav, msgs)
    path = tmp_path / "cut.tlog"
    path.write_bytes(raw[:-17])
    res = import_log(path)
    last = 8 + len(msgs[-1][1].get_msgbuf())   # the cut message is skipped whole
    assert res.counts == {"bytes": {"": last - 17}}
    assert res.repairs == [f"bytes skipped that are not whole messages (corrupt, or cut off at the end): {last - 17}"]


def test_corrupted_bytes_fail_the_crc_and_are_skipped(tmp_path):
    mav, msgs = tlog_messages()
    raw = bytearray(tlog_bytes(mav, msgs))
    for off in (300, 1200, 2500):
        raw[off] ^= 0xA5
    path = tmp_path / "bad.tlog"
    path.write_bytes(bytes(raw))
    res = import_log(path)
    assert any("not whole messages" in r for r in res.repairs)
    assert np.allclose(res.table["az_fps2"], -32.174, atol=1e-3)   # nothing corrupt got through


def test_corrupt_bin_value_is_dropped_within_the_bound(tmp_path):
    rec = bin_records(duration_s=20.0)
    i = next(k for k, (n, v) in enumerate(rec) if n == "IMU" and v[1] == 0 and k > 100)
    rec[i] = ("IMU", rec[i][1][:5] + (float("nan"), 0.0, -G0))
    path = tmp_path / "nan.bin"
    path.write_bytes(bin_bytes(rec))
    res = import_log(path)
    assert res.counts == {"values": {"IMU": 1}}
    assert np.isfinite(res.table["ax_fps2"]).all()


def test_mostly_garbage_is_an_error(tmp_path):
    path = tmp_path / "noise.tlog"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(HistoryError, match="not whole MAVLink messages|no accelerometer"):
        import_log(path)


def test_missing_message_types_are_named(tmp_path):
    mav, msgs = tlog_messages()
    path = tmp_path / "noimu.tlog"
    path.write_bytes(tlog_bytes(mav, [x for x in msgs if x[1].get_type() != "HIGHRES_IMU"]))
    with pytest.raises(HistoryError, match="no HIGHRES_IMU, SCALED_IMU or RAW_IMU.*ATTITUDE"):
        import_log(path)
    path.write_bytes(tlog_bytes(mav, [x for x in msgs if x[1].get_type() != "VFR_HUD"]))
    with pytest.raises(HistoryError, match="no VFR_HUD.*--qbar-psf"):
        import_log(path)
    tab = import_log(path, qbar_psf=120.0).table
    assert np.all(tab["qbar_psf"] == 120.0)


def test_time_going_back_a_little_is_reordered_a_lot_is_an_error(tmp_path):
    mav, msgs = tlog_messages()
    jitter = list(msgs)
    k = next(i for i, (t, m) in enumerate(jitter) if m.get_type() == "HIGHRES_IMU" and t > 1.0)
    t, m = jitter[k]
    jitter[k] = (t - 0.05, m)    # arrives in order but stamped 50 ms early (jitter)
    path = tmp_path / "jitter.tlog"
    path.write_bytes(tlog_bytes(mav, jitter))
    assert import_log(path).counts == {"order": {"HIGHRES_IMU": 1}}
    reset = [(t - 5.0 if t > 1.0 else t, m) for t, m in msgs]   # the clock steps back 5 s
    path.write_bytes(tlog_bytes(mav, reset))
    with pytest.raises(HistoryError, match="time goes back by 4.9"):
        import_log(path)


def test_gap_bridged_and_reported_or_refused(tmp_path):
    mav, msgs = tlog_messages(duration_s=4.0)
    holed = [(t, m) for t, m in msgs if not (m.get_type() == "HIGHRES_IMU" and 1.5 < t < 2.1)]
    path = tmp_path / "gap.tlog"
    path.write_bytes(tlog_bytes(mav, holed))
    res = import_log(path)
    assert len(res.gaps) == 1 and res.gaps[0][0] == "HIGHRES_IMU"
    assert res.gaps[0][2] - res.gaps[0][1] == pytest.approx(0.60, abs=1e-6)
    assert np.allclose(res.table["az_fps2"], -32.174, atol=1e-3)
    with pytest.raises(HistoryError, match="no samples for 0.600 s.*--max-gap-s 0.5"):
        import_log(path, max_gap_s=0.5)


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "x.tlog"
    bad.write_bytes(b"")
    assert main(["import", str(bad), "--out", str(tmp_path / "o.csv")]) == 2
    assert main(["import", str(tmp_path / "f.txt"), "--out", str(tmp_path / "o.csv")]) == 2
    log = write_tlog(tmp_path / "f.tlog")
    assert main(["import", str(log), "--out", str(tmp_path / "o.txt")]) == 2
    assert main(["import", str(log), "--out", str(tmp_path / "o.csv"), "--lever-arm-ft", "1,2"]) == 2
    assert main(["import", str(log), "--out", str(tmp_path / "o.csv"), "--rate-hz", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 5 and all(line.startswith("flightsim: error:") for line in err)
    assert not (tmp_path / "o.csv").exists()


def test_without_pymavlink_the_commands_name_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pymavlink", None)   # import pymavlink now raises ImportError
    assert main(["import", str(tmp_path / "f.tlog"), "--out", str(tmp_path / "o.csv")]) == 2
    assert main(["platform", "--listen", "udpin:127.0.0.1:14600"]) == 2
    assert main(["fly", "--mavlink", "udpout:127.0.0.1:14550"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    hint = "needs pymavlink: pip install 'flightsim[mavlink]' (from a clone of flightsim: pip install -e '.[mavlink]')"
    assert len(err) == 3 and all(line.endswith(hint) for line in err)


# ---------------------------------------------------------------- corrupt time stamps, foreign files, the output

def _stamped(mav, msgs, bad):
    """A tlog whose records ``bad`` (indexes) carry a corrupt time: one high bit of the stamp flipped,
    as one flipped byte of a real log does (the stamp is outside the packet's CRC)."""
    raw = bytearray()
    for i, (t, m) in enumerate(msgs):
        us = int(round((T0_EPOCH + t) * 1e6)) ^ ((1 << 45) if i in bad else 0)
        raw += struct.pack(">Q", us) + m.pack(mav)
    return bytes(raw)


def test_corrupt_time_stamps_are_dropped_counted_and_the_rest_imported(tmp_path):
    mav, msgs = tlog_messages(duration_s=20.0, p_of=lambda t: 0.1 * t)
    kinds = [m.get_type() for _, m in msgs]
    imu = [i for i, k in enumerate(kinds) if k == "HIGHRES_IMU"]
    hud = [i for i, k in enumerate(kinds) if k == "VFR_HUD"]
    bad = {imu[100], imu[101], imu[500], hud[50]}           # two adjacent ones among them
    path = tmp_path / "stamps.tlog"
    path.write_bytes(_stamped(mav, msgs, bad))
    res = import_log(path)
    assert res.counts == {"times": {"HIGHRES_IMU": 3, "VFR_HUD.airspeed": 1}}
    # the same log without those records, written independently: the same frames
    clean = tmp_path / "clean.tlog"
    clean.write_bytes(tlog_bytes(mav, [x for i, x in enumerate(msgs) if i not in bad]))
    want = import_log(clean).table
    for name in ("ax_fps2", "az_fps2", "p_dps", "qbar_psf"):
        assert np.allclose(res.table[name], want[name], rtol=1e-12, atol=1e-12), name


def test_a_time_stamp_set_back_is_dropped_as_one_sample(tmp_path):
    mav, msgs = tlog_messages(duration_s=10.0)
    imu = [i for i, (_, m) in enumerate(msgs) if m.get_type() == "HIGHRES_IMU"]
    raw = bytearray(tlog_bytes(mav, msgs))
    # record imu[200]'s stamp set 3 s early: a lone sample out of line with both neighbours
    at = sum(8 + len(m.pack(mav)) for _, m in msgs[:imu[200]])
    struct.pack_into(">Q", raw, at, struct.unpack_from(">Q", raw, at)[0] - 3_000_000)
    path = tmp_path / "back.tlog"
    path.write_bytes(bytes(raw))
    assert import_log(path).counts == {"times": {"HIGHRES_IMU": 1}}


def test_twenty_flipped_bytes_in_a_long_tlog_import(tmp_path):
    mav, msgs = tlog_messages(duration_s=60.0)
    raw = bytearray(tlog_bytes(mav, msgs))
    rng = np.random.default_rng(2)
    for off in rng.choice(len(raw), 20, replace=False):
        raw[off] ^= 1 << int(rng.integers(8))
    path = tmp_path / "flipped.tlog"
    path.write_bytes(bytes(raw))
    res = import_log(path)
    assert res.counts["bytes"][""] > 0 and sum(res.counts["times"].values()) > 0
    assert res.table["t_s"][-1] > 59.0
    assert np.allclose(res.table["az_fps2"], -32.174, atol=1e-3)    # nothing corrupt got through
    assert np.allclose(res.table["p_dps"], math.degrees(0.2), rtol=1e-6)


def test_too_many_corrupt_time_stamps_are_an_error(tmp_path):
    mav, msgs = tlog_messages(duration_s=10.0)
    imu = [i for i, (_, m) in enumerate(msgs) if m.get_type() == "HIGHRES_IMU"]
    path = tmp_path / "stamps.tlog"
    path.write_bytes(_stamped(mav, msgs, set(imu[10::50])))      # 2 % of the IMU's samples
    with pytest.raises(HistoryError, match="HIGHRES_IMU: 0 of 501 samples .* 10 have implausible times"):
        import_log(path)


def test_an_mcap_named_bin_and_a_shredded_log_are_one_line_each(tmp_path, capfd):
    from maneuvers.frames import FrameTable
    from maneuvers.io import write_frames

    n = 20000
    mcap = write_frames(tmp_path / "h.mcap", FrameTable({"t_s": np.arange(n) / 60.0, **{
        c: np.sin(np.arange(n) * (k + 1)) for k, c in enumerate(("ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf"))}}))
    foreign = tmp_path / "h.bin"
    foreign.write_bytes(mcap.read_bytes())
    rng = np.random.default_rng(0)
    shredded = {}
    for suffix, raw in ((".tlog", tlog_bytes(*tlog_messages(duration_s=20.0))), (".bin", bin_bytes(bin_records()))):
        b = np.frombuffer(raw, dtype=np.uint8).copy()
        at = rng.choice(len(b), len(b) // 5, replace=False)            # a fifth of the bytes
        b[at] ^= rng.integers(1, 256, len(at)).astype(np.uint8)
        shredded[suffix] = tmp_path / f"shred{suffix}"
        shredded[suffix].write_bytes(b.tobytes())
    capfd.readouterr()
    for log in (foreign, shredded[".tlog"], shredded[".bin"]):
        assert main(["import", str(log), "--out", str(tmp_path / "o.csv")]) == 2
        out, err = capfd.readouterr()      # the file descriptors': pymavlink's C indexer writes to fd 2
        assert out == "" and len(err.splitlines()) == 1, err[:500]
        assert err.startswith(f"flightsim: error: {log}: ") and ("not whole MAVLink messages" in err
                                                               or "badly damaged" in err), err
    assert not (tmp_path / "o.csv").exists()


def test_the_output_is_a_summary_line_then_a_line_per_kind_of_repair(tmp_path, capsys):
    mav, msgs = tlog_messages(duration_s=10.0)
    imu = [i for i, (_, m) in enumerate(msgs) if m.get_type() == "HIGHRES_IMU"]
    path = tmp_path / "r.tlog"
    path.write_bytes(_stamped(mav, msgs, {imu[100], imu[300]})[:-5])     # two bad stamps and a cut-off end
    assert main(["import", str(path), "--out", str(tmp_path / "o.csv")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"imported {path}: 601 frames at 60 Hz") and lines[0].endswith("2 kinds of repair:")
    cut = 8 + len(msgs[-1][1].pack(mav)) - 5              # the last record, cut off, is skipped whole
    assert lines[1].startswith("  bytes skipped that are not whole messages") and lines[1].endswith(f": {cut}")
    assert lines[2].startswith("  samples dropped whose time is over 0.1 s off") and lines[2].endswith(": 2 (HIGHRES_IMU 2)")
    assert lines[3] == f"wrote {tmp_path / 'o.csv'}" and len(lines) == 4
