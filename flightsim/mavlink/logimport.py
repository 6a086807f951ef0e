"""A MAVLink flight log (``.tlog``, ArduPilot dataflash ``.bin``) as a frame table.

Read through pymavlink: a tlog record by record (an 8-byte time, then one
packet that pymavlink's ``MAVLink.decode`` decodes and checks by its CRC; a
record that fails is skipped by resynchronising on the next start-of-frame
byte), a dataflash log by its ``DFReader`` (which decodes the log's own FMT
records). pymavlink's own messages (Python prints, and its C indexer's writes
to file descriptors 1 and 2) are discarded: what was skipped is counted here.
Then, per frame of an even grid at ``rate_hz``:

- specific force at the pilot station, body axes x fwd, y right, z down (a
  level IMU at rest reads a_z = -g): the IMU's moved by the lever arm r (pilot
  station minus IMU, ft, body axes) of a rigid body,
  ``a_P = a_IMU + w' x r + w x (w x r)``, with w the IMU's gyro rates and w'
  their time derivative (central differences on the log's own samples);
- roll rate ``p_dps`` = the gyro's x rate;
- dynamic pressure from the indicated airspeed with the sea-level density,
  ``qbar = rho_0 V_IAS^2 / 2``. This is the definition of equivalent airspeed,
  and a pitot-static airspeed is exactly the measured pitot pressure expressed
  as a speed at rho_0 (IAS = EAS below Mach 0.3; above it the compressibility
  correction is a few per cent at Mach 0.6): no altitude and no temperature
  enter. The alternative, TAS with the ISA density at the logged altitude,
  needs a TAS the log rarely has (VFR_HUD and ARSP log IAS / EAS) and adds the
  ISA model's error (density off by 3-4 % per 10 K of non-standard day).

Sources, first found is used: tlog IMU HIGHRES_IMU (m/s^2, rad/s), SCALED_IMU
(mG, mrad/s), RAW_IMU (counts times ``raw_imu_scale``; ArduPilot sends it in
SCALED_IMU's mG and mrad/s, hence the default 1e-3 g and 1e-3 rad/s per
count); airspeed VFR_HUD.airspeed; altitude GLOBAL_POSITION_INT.alt (else
VFR_HUD.alt); attitude ATTITUDE. dataflash IMU (instance 0), ATT, ARSP
(instance 0), GPS.Alt (else BARO.Alt). Times: a tlog's own receive stamps
(the one clock every message has: VFR_HUD carries no time of its own), a
dataflash log's TimeUS.

Repairs, counted per kind and stream (:class:`Repairs`, one line per kind in
:attr:`Imported.repairs`) and bounded:

- bytes that are not whole messages (a corrupt byte fails the CRC, a cut-off
  last message) are skipped, at most ``MAX_SKIPPED_FRAC`` of the file;
- samples that are non-finite or outside the cueing inputs' plausibility
  envelope (``cueing.constants``), and samples whose time is more than
  ``BACKSTEP_MAX_S`` off both the time the ``NEIGHBOURS`` samples before give
  and the time those after give (a corrupt stamp: a tlog's time is outside the
  packet's CRC, a dataflash log has none), are dropped, together at most
  ``MAX_BAD_FRAC`` of a stream;
- a step back in time of at most ``BACKSTEP_MAX_S`` (log clock jitter) is put
  back in order; samples with equal times keep the later; a larger step back
  (a clock reset, a reboot, logs joined) is an error;
- a gap (an interval over ``GAP_FACTOR`` times the stream's median) up to
  ``max_gap_s`` is bridged by linear interpolation and reported; a longer one
  is an error.

The grid runs over the span every required stream covers; signals are
linearly interpolated onto it (yaw unwrapped first).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cueing.constants import ACCEL_MAX_FPS2, QBAR_MAX_PSF, ROLL_RATE_MAX_DPS
from flightsim.mavlink import G0_MPS2, M_PER_FT, MPS_PER_KT
from maneuvers.errors import HistoryError
from maneuvers.frames import INPUT_COLUMNS, FrameTable

FT_PER_M = 1.0 / M_PER_FT
RHO0_SLUG_FT3 = 0.0023769              # ISA sea-level density, slug/ft^3 (1.225 kg/m^3)
V_MAX_FPS = math.sqrt(2.0 * QBAR_MAX_PSF / RHO0_SLUG_FT3)   # the q-bar bound as an airspeed
RATE_MAX_RAD_S = math.radians(ROLL_RATE_MAX_DPS)            # every gyro axis

MAX_SKIPPED_FRAC = 0.10   # of the file's bytes that may be skipped as broken messages
MAX_BAD_FRAC = 0.01       # of a stream's samples that may be dropped (implausible values or times)
BACKSTEP_MAX_S = 0.1      # a step back in time up to this is reordered; a time this far off its neighbours' is dropped
NEIGHBOURS = 4            # samples on each side whose median predicts a sample's time
GAP_FACTOR = 3.0          # an interval over this many median intervals is a gap
MAX_GAP_S = 1.0           # default longest gap bridged
RAW_IMU_SCALE = (1e-3, 1e-3)   # RAW_IMU counts: g per count, rad/s per count (ArduPilot: mG, mrad/s)

EXTRA_COLUMNS = ("q_dps", "r_dps", "phi_deg", "theta_deg", "psi_deg", "ias_kt", "alt_ft")
KT_PER_FPS = M_PER_FT / MPS_PER_KT
IMPORT_RECORD = "mavlink_import"
"""MCAP metadata record describing the import (sources, lever arm, repairs)."""


@dataclass
class Stream:
    """One signal group of the log: sample times (s) and values (samples, channels), SI units."""

    source: str
    t: np.ndarray
    v: np.ndarray


REPAIRS = {   # kind of repair: what its count counts
    "bytes": "bytes skipped that are not whole messages (corrupt, or cut off at the end)",
    "values": "samples dropped as non-finite or beyond the cueing inputs' envelope",
    "times": f"samples dropped whose time is over {BACKSTEP_MAX_S:g} s off the time their {NEIGHBOURS} neighbours "
             f"on either side give (a corrupt time stamp)",
    "order": f"samples out of time order by at most {BACKSTEP_MAX_S:g} s (clock jitter) put back in order",
    "repeats": "samples with a repeated time dropped (the later kept)",
    "gaps": "gaps bridged by linear interpolation",
}


@dataclass
class Repairs:
    """What the import repaired: per kind (:data:`REPAIRS`), per stream (``""``: the file), a count."""

    counts: dict[str, dict[str, int]] = field(default_factory=dict)
    details: dict[str, list[str]] = field(default_factory=dict)

    def add(self, kind: str, source: str, n: int, detail: str = "") -> None:
        per = self.counts.setdefault(kind, {})
        per[source] = per.get(source, 0) + n
        if detail:
            self.details.setdefault(kind, []).append(detail)

    def total(self, kind: str) -> int:
        return sum(self.counts.get(kind, {}).values())

    def lines(self) -> list[str]:
        """One line per kind of repair made: its count, what it is, per stream."""
        out = []
        for kind, words in REPAIRS.items():
            per = self.counts.get(kind)
            if not per:
                continue
            where = self.details.get(kind) or [f"{src} {n}" for src, n in per.items() if src]
            out.append(f"{words}: {self.total(kind)}" + (f" ({', '.join(where)})" if where else ""))
        return out


@dataclass
class Imported:
    """The frame table of a log and what was done to get it (``repairs``: one line per kind)."""

    table: FrameTable
    sources: dict[str, str]
    repairs: list[str] = field(default_factory=list)
    gaps: list[tuple[str, float, float]] = field(default_factory=list)   # (stream, from, to) in t_s
    counts: dict[str, dict[str, int]] = field(default_factory=dict)     # Repairs.counts


# ---------------------------------------------------------------- reading

@contextlib.contextmanager
def _silenced():
    """pymavlink's own chatter (its Python prints and its C indexer's writes to fds 1 and 2) discarded:
    the import reports what it skipped itself."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


_MARKERS = (0xFD, 0xFE)          # MAVLink 2 and 1 start-of-frame bytes


def _tlog_messages(path: Path):
    """A telemetry log's messages (each with its record's receive time as ``_timestamp``, s) and the bytes
    they account for. A tlog is records of an 8-byte big-endian microsecond time and one MAVLink packet;
    pymavlink decodes each packet and checks its CRC. A record that fails (a corrupt byte, a cut-off end, an
    unknown message id) is skipped by resynchronising on the next start-of-frame byte whose record decodes."""
    from pymavlink.dialects.v20 import ardupilotmega

    data = path.read_bytes()
    mav = ardupilotmega.MAVLink(None)
    msgs, used, at, n = [], 0, 0, len(data)
    while at + 8 + 8 <= n:
        marker, plen = data[at + 8], data[at + 9]
        if marker == 0xFD:
            size = 12 + plen + (13 if data[at + 10] & ardupilotmega.MAVLINK_IFLAG_SIGNED else 0)
        elif marker == 0xFE:
            size = 8 + plen
        else:
            size = 0
        m = None
        if size and at + 8 + size <= n:
            try:
                m = mav.decode(bytearray(data[at + 8:at + 8 + size]))
            except Exception:  # noqa: BLE001  pymavlink's MAVError, or struct errors of a mangled header
                m = None
            if isinstance(m, ardupilotmega.MAVLink_unknown):
                m = None            # an id outside the dialect: no CRC to check it by
        if m is None:           # resynchronise: the next start-of-frame byte, 8 bytes into a record
            nxt = [k for k in (data.find(bytes((c,)), at + 9) for c in _MARKERS) if k >= 0]
            at = min(nxt) - 8 if nxt else n
            continue
        m._timestamp = struct.unpack_from(">Q", data, at)[0] * 1e-6
        msgs.append(m)
        used += 8 + size
        at += 8 + size
    return msgs, used


def _dataflash_messages(path: Path):
    """A dataflash log's messages (pymavlink's DFReader, its output silenced) and the bytes they account for."""
    from pymavlink import DFReader

    msgs, used = [], 0
    with _silenced():
        try:
            log = DFReader.DFReader_binary(str(path), zero_time_base=False)
        except Exception:  # noqa: BLE001  DFReader raises bare exceptions on foreign or mangled files
            raise HistoryError(path, "not a dataflash log, or badly damaged: its format (FMT) records "
                                     "cannot be read") from None
        try:
            while True:
                try:
                    m = log.recv_msg()
                except Exception:  # noqa: BLE001  a record DFReader cannot decode: counted as skipped bytes
                    continue
                if m is None:
                    break
                if m.get_type() == "BAD_DATA":
                    continue
                used += m.fmt.len
                msgs.append(m)
        finally:
            with contextlib.suppress(Exception):
                log.close()
    return msgs, used


def _pick(msgs, kind, instance=None):
    out = [m for m in msgs if m.get_type() == kind]
    if out and instance is not None and instance in out[0].get_fieldnames():
        out = [m for m in out if getattr(m, instance) in (0, None)]
    return out


def _stream(source, msgs, t_of, cols, scale=1.0):
    t = np.array([t_of(m) for m in msgs], dtype=np.float64)
    v = np.array([[float(getattr(m, c)) for c in cols] for m in msgs], dtype=np.float64).reshape(len(msgs), len(cols))
    return Stream(source, t, v * scale)


def read_streams(path: Path, repairs: Repairs, raw_imu_scale=RAW_IMU_SCALE) -> tuple[dict[str, Stream], set[str]]:
    """The log's streams ``imu`` (ax ay az m/s^2, p q r rad/s), ``att`` (roll pitch yaw rad),
    ``ias`` (m/s), ``alt`` (m), as found, and the message types seen; the bytes skipped go to ``repairs``."""
    size = os.path.getsize(path)
    if size == 0:
        raise HistoryError(path, "file is empty")
    msgs, used = (_tlog_messages if path.suffix.lower() == ".tlog" else _dataflash_messages)(path)
    seen = {m.get_type() for m in msgs}
    skipped = size - used
    if skipped > 0:
        if skipped > MAX_SKIPPED_FRAC * size:
            raise HistoryError(path, f"{skipped} of {size} bytes are not whole MAVLink messages: not a "
                                     f"{'telemetry' if path.suffix.lower() == '.tlog' else 'dataflash'} log, or badly damaged")
        repairs.add("bytes", "", skipped)
    streams: dict[str, Stream] = {}
    if path.suffix.lower() == ".tlog":
        sysids = [m.get_srcSystem() for m in msgs if m.get_type() in ("HIGHRES_IMU", "SCALED_IMU", "RAW_IMU")]
        if sysids:   # a ground station's log holds its own and other systems' messages: keep the vehicle's
            vehicle = max(set(sysids), key=sysids.count)
            msgs = [m for m in msgs if m.get_srcSystem() == vehicle]
        stamp = lambda m: m._timestamp  # noqa: E731
        g_ms2 = G0_MPS2
        for kind, acc, gyro in (("HIGHRES_IMU", 1.0, 1.0), ("SCALED_IMU", 1e-3 * g_ms2, 1e-3),
                                ("RAW_IMU", raw_imu_scale[0] * g_ms2, raw_imu_scale[1])):
            sel = _pick(msgs, kind, "id")
            if sel:
                s = _stream(kind, sel, stamp, ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro"))
                s.v[:, :3] *= acc
                s.v[:, 3:] *= gyro
                streams["imu"] = s
                break
        if sel := _pick(msgs, "ATTITUDE"):
            streams["att"] = _stream("ATTITUDE", sel, stamp, ("roll", "pitch", "yaw"))
        hud = _pick(msgs, "VFR_HUD")
        if hud:
            streams["ias"] = _stream("VFR_HUD.airspeed", hud, stamp, ("airspeed",))
        if sel := _pick(msgs, "GLOBAL_POSITION_INT"):
            streams["alt"] = _stream("GLOBAL_POSITION_INT.alt", sel, stamp, ("alt",), 1e-3)
        elif hud:
            streams["alt"] = _stream("VFR_HUD.alt", hud, stamp, ("alt",))
    else:
        stamp = lambda m: m.TimeUS * 1e-6  # noqa: E731
        if sel := _pick(msgs, "IMU", "I"):
            streams["imu"] = _stream("IMU", sel, stamp, ("AccX", "AccY", "AccZ", "GyrX", "GyrY", "GyrZ"))
        if sel := _pick(msgs, "ATT"):
            streams["att"] = _stream("ATT", sel, stamp, ("Roll", "Pitch", "Yaw"), math.pi / 180.0)
        if sel := _pick(msgs, "ARSP", "I"):
            streams["ias"] = _stream("ARSP.Airspeed", sel, stamp, ("Airspeed",))
        if sel := _pick(msgs, "GPS", "I"):
            streams["alt"] = _stream("GPS.Alt", sel, stamp, ("Alt",))
        elif sel := _pick(msgs, "BARO", "I"):
            streams["alt"] = _stream("BARO.Alt", sel, stamp, ("Alt",))
    return streams, seen


# ---------------------------------------------------------------- repairs

_LIMITS = {   # per stream: |value| bound of each channel (SI)
    "imu": [ACCEL_MAX_FPS2 / FT_PER_M] * 3 + [RATE_MAX_RAD_S] * 3,
    "att": [2.0 * math.pi] * 3,
    "ias": [V_MAX_FPS / FT_PER_M],
    "alt": [30000.0],
}


def _time_outliers(t: np.ndarray) -> np.ndarray:
    """Samples whose time is more than ``BACKSTEP_MAX_S`` off both the time the median of the
    ``NEIGHBOURS`` samples before predicts and the time the median of those after predicts (each
    median moved by its distance in median intervals): a corrupt stamp fits neither side, while the
    samples on either side of a gap or a clock reset each fit theirs. At the ends one side is missing
    and the other decides."""
    k, n = NEIGHBOURS, len(t)
    if n < 3:
        return np.zeros(n, dtype=bool)
    step = float(np.median(np.abs(np.diff(t))))
    ahead = (k + 1) / 2.0 * step                    # a window's median sits this far from its sample
    before = np.lib.stride_tricks.sliding_window_view(np.concatenate((np.full(k, -np.inf), t[:-1])), k)
    after = np.lib.stride_tricks.sliding_window_view(np.concatenate((t[1:], np.full(k, np.inf))), k)
    med = lambda w: np.sort(w, axis=1)[:, (k - 1) // 2:k // 2 + 1].mean(axis=1)  # noqa: E731
    with np.errstate(invalid="ignore"):
        off_before = np.abs(t - (med(before) + ahead))
        off_after = np.abs(t - (med(after) - ahead))
    return (off_before > BACKSTEP_MAX_S) & (off_after > BACKSTEP_MAX_S)


def _clean(path: Path, name: str, s: Stream, repairs: Repairs) -> Stream:
    """Drop implausible values and times, put small steps back in order, refuse large ones (see module doc)."""
    lim = np.array(_LIMITS[name])
    ok = np.isfinite(s.t) & np.all(np.isfinite(s.v) & (np.abs(s.v) <= lim), axis=1)
    if name == "ias":
        ok &= s.v[:, 0] >= 0.0
    n_values = int((~ok).sum())
    late = _time_outliers(s.t[ok])
    n_times = int(late.sum())
    if n_values + n_times > MAX_BAD_FRAC * len(s.t):
        raise HistoryError(path, f"{s.source}: {n_values} of {len(s.t)} samples are non-finite or implausible and "
                                 f"{n_times} have implausible times (more than {MAX_BAD_FRAC:.0%} together): "
                                 f"the log is damaged")
    if n_values:
        repairs.add("values", s.source, n_values)
    if n_times:
        repairs.add("times", s.source, n_times)
    if n_values or n_times:
        keep = np.flatnonzero(ok)[~late]
        s = Stream(s.source, s.t[keep], s.v[keep])
    dt = np.diff(s.t)
    back = np.flatnonzero(dt < 0.0)
    if back.size:
        worst = int(back[np.argmin(dt[back])])
        if -dt[worst] > BACKSTEP_MAX_S:
            raise HistoryError(path, f"{s.source}: time goes back by {-dt[worst]:.3f} s at sample {worst + 2} "
                                     f"(t = {s.t[worst + 1] - s.t[0]:.3f} s into the stream): a clock reset, a reboot "
                                     f"or joined logs; cut the log there")
        order = np.argsort(s.t, kind="stable")
        s = Stream(s.source, s.t[order], s.v[order])
        repairs.add("order", s.source, int(back.size))
    same = np.flatnonzero(np.diff(s.t) == 0.0)
    if same.size:
        keep = np.ones(len(s.t), dtype=bool)
        keep[same] = False   # of equal times keep the later
        s = Stream(s.source, s.t[keep], s.v[keep])
        repairs.add("repeats", s.source, int(same.size))
    if len(s.t) < 2:
        raise HistoryError(path, f"{s.source}: fewer than two usable samples")
    return s


def _gaps(path: Path, s: Stream, max_gap_s: float, t0: float) -> list[tuple[str, float, float]]:
    dt = np.diff(s.t)
    limit = GAP_FACTOR * float(np.median(dt))
    out = []
    for i in np.flatnonzero(dt > limit):
        a, b = float(s.t[i]), float(s.t[i + 1])
        if b - a > max_gap_s:
            raise HistoryError(path, f"{s.source}: no samples for {b - a:.3f} s (t_s {a - t0:.3f} to {b - t0:.3f}), "
                                     f"longer than --max-gap-s {max_gap_s:g}; raise it to bridge the gap by linear "
                                     f"interpolation, or cut the log")
        out.append((s.source, a - t0, b - t0))
    return out


# ---------------------------------------------------------------- the frame table

def pilot_station(t: np.ndarray, acc: np.ndarray, w: np.ndarray, r_ft) -> np.ndarray:
    """Specific force at the pilot station (ft/s^2, (samples, 3)) from the IMU's, samples at ``t``.

    a_P = a_IMU + w' x r + w x (w x r): rigid-body transport (gravity is the same
    at both points, so specific force moves like acceleration); ``acc`` ft/s^2,
    ``w`` rad/s, ``r_ft`` the pilot station relative to the IMU in body axes;
    w' by second-order central differences on the (uneven) sample times.
    """
    r = np.asarray(r_ft, dtype=np.float64)
    if not r.any():
        return acc.copy()
    wdot = np.gradient(w, t, axis=0)
    return acc + np.cross(wdot, r) + np.cross(w, np.cross(w, r))


def import_log(path: str | os.PathLike, rate_hz: float = 60.0, lever_arm_ft=(0.0, 0.0, 0.0),
               max_gap_s: float = MAX_GAP_S, qbar_psf: float | None = None,
               raw_imu_scale=RAW_IMU_SCALE) -> Imported:
    """The frame table of a ``.tlog`` / ``.bin`` log at ``rate_hz`` (see the module doc).

    ``qbar_psf``: a constant dynamic pressure for a log without airspeed (a
    multicopter's), else the airspeed is required. Errors are
    :class:`HistoryError` naming the file.
    """
    path = Path(path)
    if path.suffix.lower() not in (".tlog", ".bin"):
        raise HistoryError(path, f"unsupported log type '{path.suffix or '(none)'}'; use a .tlog or a dataflash .bin")
    if not path.exists():
        raise HistoryError(path, "file not found")
    if path.is_dir():
        raise HistoryError(path, "is a folder, not a log")
    repairs = Repairs()
    streams, seen = read_streams(path, repairs, raw_imu_scale)
    found = ", ".join(sorted(seen)) or "no messages"
    if "imu" not in streams:
        want = "HIGHRES_IMU, SCALED_IMU or RAW_IMU" if path.suffix.lower() == ".tlog" else "IMU"
        raise HistoryError(path, f"no accelerometer and gyro data: the log has no {want} message (it has: {found})")
    if "ias" not in streams and qbar_psf is None:
        want = "VFR_HUD" if path.suffix.lower() == ".tlog" else "ARSP"
        raise HistoryError(path, f"no airspeed for the dynamic pressure: the log has no {want} message (it has: {found}); "
                                 f"give a constant with --qbar-psf")
    streams = {k: _clean(path, k, s, repairs) for k, s in streams.items()}
    required = [k for k in ("imu", "ias") if k in streams]
    t0 = max(streams[k].t[0] for k in required)
    t1 = min(streams[k].t[-1] for k in required)
    n = int(math.floor((t1 - t0) * rate_hz + 1e-9)) + 1
    if n < 2:
        raise HistoryError(path, f"the IMU and airspeed streams overlap for {max(t1 - t0, 0.0):.3f} s: "
                                 f"less than two frames at {rate_hz:g} Hz")
    gaps = []
    for k in required:
        gaps += _gaps(path, streams[k], max_gap_s, t0)
    grid = t0 + np.arange(n) / rate_hz
    imu = streams["imu"]
    acc = pilot_station(imu.t, imu.v[:, :3] * FT_PER_M, imu.v[:, 3:], lever_arm_ft)
    interp = lambda s, col: np.interp(grid, s.t, col)  # noqa: E731
    cols = {"t_s": np.arange(n) / rate_hz}
    for j, name in enumerate(("ax_fps2", "ay_fps2", "az_fps2")):
        cols[name] = interp(imu, acc[:, j])
    cols["p_dps"] = np.degrees(interp(imu, imu.v[:, 3]))
    if "ias" in streams:
        v_fps = interp(streams["ias"], streams["ias"].v[:, 0]) * FT_PER_M
        cols["qbar_psf"] = 0.5 * RHO0_SLUG_FT3 * v_fps * v_fps
    else:
        cols["qbar_psf"] = np.full(n, float(qbar_psf))
    cols["q_dps"] = np.degrees(interp(imu, imu.v[:, 4]))
    cols["r_dps"] = np.degrees(interp(imu, imu.v[:, 5]))
    if "att" in streams:
        att = streams["att"]
        cols["phi_deg"] = np.degrees(interp(att, att.v[:, 0]))
        cols["theta_deg"] = np.degrees(interp(att, att.v[:, 1]))
        cols["psi_deg"] = np.degrees(np.mod(interp(att, np.unwrap(att.v[:, 2])), 2.0 * math.pi))
    if "ias" in streams:
        cols["ias_kt"] = v_fps * KT_PER_FPS
    if "alt" in streams:
        cols["alt_ft"] = interp(streams["alt"], streams["alt"].v[:, 0]) * FT_PER_M
    sources = {"imu": imu.source, "qbar": (f"{streams['ias'].source}, as IAS with sea-level density"
                                           if "ias" in streams else f"constant {qbar_psf:g} psf (--qbar-psf)")}
    for k in ("att", "alt"):
        if k in streams:
            sources[k] = streams[k].source
    for s, a, b in gaps:
        repairs.add("gaps", s, 1, f"{s} {b - a:.3f} s at t_s {a:.3f}")
    meta = {IMPORT_RECORD: {"log": path.name, "rate_hz": repr(float(rate_hz)),
                            "lever_arm_ft": ",".join(repr(float(x)) for x in lever_arm_ft),
                            "log_start_s": repr(float(t0)), "sources": json.dumps(sources),
                            "repairs": json.dumps(repairs.lines())}}
    table = FrameTable(cols, meta)
    assert table.names[:len(INPUT_COLUMNS)] == INPUT_COLUMNS
    check_plausible(path, table)
    return Imported(table, sources, repairs.lines(), gaps, repairs.counts)


def check_plausible(path: Path, table: FrameTable) -> None:
    """The pilot-station signals after the lever arm stay inside the cueing inputs' envelope."""
    for name, bound in (("ax_fps2", ACCEL_MAX_FPS2), ("ay_fps2", ACCEL_MAX_FPS2), ("az_fps2", ACCEL_MAX_FPS2),
                        ("qbar_psf", QBAR_MAX_PSF)):
        col = table[name]
        worst = int(np.argmax(np.abs(col)))
        if abs(col[worst]) > bound:
            raise HistoryError(path, f"{name} = {col[worst]:.1f} at the pilot station is beyond the plausible "
                                     f"{bound:g} (is the lever arm in feet?)", row=worst + 1, column=name)

