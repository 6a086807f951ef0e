"""The closed-loop flight: JSBSim receiver and tanker -> scripted pilot -> pilot
station -> MANGEN -> cueing core -> motion-base plant -> feedback, every frame.

Frame k of the cueing rate (t_k = k dt): read both aircraft at t_k, compute the
formation errors, let the pilot move stick and throttle, take the pilot-station
specific force, roll rate and dynamic pressure, then advance the receiver
fdm_hz/cueing_hz JSBSim steps and take the tanker's states of its steps due by
t_k+1 (it flies ahead in a process of its own where the system forks, ``flightsim.fly.tanker.ahead``).

The cueing core and its plant (which feed back on each other every frame) run
through ``cueing.aot.run_closed_loop_chunk``, the row code a replay runs (the
drivers compiled at install, else numba's JIT: the same bits), so
replaying the recorded pilot-station inputs reproduces the cueing outputs
exactly. Nothing flows back from the motion base to the aircraft (the scripted
pilot feels no motion), so the core runs once per ``cue_every`` frames over
the frames gathered since: every frame under ``--realtime`` (a simulator's
commands leave in their own frame), once per block otherwise; the kernel is
chunk-invariant, the outputs are bit-identical either way.

Frames are gathered in blocks of ``BLOCK_FRAMES`` preallocated rows; each full
block (and the last, partial one, however the flight ends) goes to the block
observers: the recording (written as the flight runs, ``flightsim.fly.record``)
and the :class:`FlightRecord` (what the summary and plots need, bounded memory).

The flight stops early, keeping what it recorded, when the receiver's state is
not finite, it touches the ground, departs controlled flight (alpha beyond
25 deg or below -10 deg, bank beyond 90 deg, airspeed below 100 KTAS), runs out
of fuel, or the formation is lost (see ``Formation``).
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass
from functools import partial

import numpy as np

from cueing.aot import closed_loop_state, run_closed_loop_chunk
from cueing.config import CueingConfig
from cueing.constants import G_FPS2
from cueing.core import compile_params
from cueing.config import THESIS_ALGORITHM
from cueing.host import HostGroup, host_loop
from cueing.systems import Algorithm, HostAlgorithm, algorithm_of
from cueing.layout import COMMANDS, INTERNALS, METRIC_NAMES, N_METRICS, N_OUTPUTS, N_STATE, OUTPUT_NAMES
from cueing.plant import N_OUT as N_PLANT_OUT
from cueing.plant import build_plant
from flightsim.interrupts import held
from flightsim.errors import FlightsimError
from flightsim.aero.fdm import FDM, KTS_TO_FPS
from flightsim.fly.frame import FUEL_RESERVE_LBS, frame, work_buffer
from flightsim.fly._rows import (CAPTURE, DEPARTED, DT, ERR, FE_DX_FT, FE_DY_FT, FE_DZ_FT, FE_IN_FORMATION, GROUND,
                                 H0, INSIDE, LAT0, LON0, LOST, LOST_FORMATION, N_FS, N_GEO, N_HAND, N_ROW, N_X,
                                 NO_FUEL, NO_RENDEZVOUS, NOT_FINITE, OFF_X, OFF_Y, OFF_Z, PC_PITCH_STICK, PHI, R_M,
                                 R_N_COS, RENDEZVOUS_MAX, SETTLE, STICK_P, STICK_R, THR, THR_TRIM, W_FS, W_X)
from flightsim.fly.geometry import LocalFrame
from flightsim.fly.guidance import FormationPilot
from flightsim.fly.rows import RECEIVER_READS, ROW_SLICES, TANKER_READS, TOPIC_FIELDS, X_NAMES
from flightsim.fly.scenario import Scenario, frames
from flightsim.fly.tanker import Tanker, TankerStopped, ahead
from flightsim.fidelity.metrics import LimitCounter, Limits
from maneuvers.frames import FEEDBACK_COLUMNS, INPUT_COLUMNS, TRUTH_COLUMNS
from maneuvers.generators import Override, parse_signal

TURB_TYPE = {"none": 0, "milspec": 3, "tustin": 4}
PILOT_STATION = INPUT_COLUMNS[1:]
# the row's topics, declared in flightsim.fly.rows
AIRCRAFT_STATE = TOPIC_FIELDS["/aircraft/state"]
TANKER_STATE = TOPIC_FIELDS["/tanker/state"]
FORMATION_ERROR = TOPIC_FIELDS["/formation/error"]
PILOT_CONTROLS = TOPIC_FIELDS["/pilot/controls"]
# the cueing outputs split the way the recording's topics are (the commands come first)
COMMAND = COMMANDS
INTERNAL = INTERNALS
PLANT_FEEDBACK = FEEDBACK_COLUMNS
PLANT_TRUTH = TRUTH_COLUMNS
BLOCK_FRAMES = 120
"""Frames per block (2 s at 60 Hz): the unit of cueing runs and of recording writes (one MCAP chunk
each); small so that the last block, written after the flight ends, is quickly written."""
KEEP_FRAMES = 2 ** 15
"""Frames the FlightRecord keeps for plots (9 min at 60 Hz); longer flights keep every 2nd, 4th, ... frame."""

_AZ, _QBAR = PILOT_STATION.index("az_fps2"), PILOT_STATION.index("qbar_psf")
_HELD = OUTPUT_NAMES.index("input_held")


def _why(status: int, x: np.ndarray, fs: np.ndarray, t_s: float) -> str:
    """The one-line reason of a frame status of ``frame_step``."""
    at = f"at t = {t_s:.2f} s"
    if status == NOT_FINITE:
        return f"receiver state is not finite {at}"
    if status == GROUND:
        return f"receiver reached the ground {at}"
    if status == DEPARTED:
        v = dict(zip(X_NAMES, x.tolist()))
        return (f"receiver departed controlled flight {at} (alpha {v['alpha_deg']:.1f} deg, "
                f"bank {math.degrees(x[PHI]):.1f} deg, {v['vt_fps'] / KTS_TO_FPS:.0f} KTAS)")
    if status == NO_FUEL:
        return f"receiver out of fuel {at} ({dict(zip(X_NAMES, x.tolist()))['fuel_lbs']:.0f} lb left)"
    if status == LOST_FORMATION:
        return f"formation lost {at} ({fs[ERR]:.0f} ft from the formation point)"
    assert status == NO_RENDEZVOUS
    return f"rendezvous failed {at} ({fs[ERR]:.0f} ft from the formation point)"


class FlightStopped(FlightsimError):
    """The flight ended early (divergence); the record up to here is valid."""


@dataclass
class Block:
    """Frames ``k0 .. k0 + m - 1`` of the flight: every topic's values, per frame."""

    k0: int
    t_s: np.ndarray            # (m,)
    station: np.ndarray        # (m, 5) what the cueing core received (after MANGEN)
    rows: np.ndarray           # (m, N_ROW) aircraft, tanker, formation error, controls (ROW_SLICES)
    cueing: np.ndarray         # (configs, m, N_OUTPUTS)
    plant: np.ndarray          # (configs, m, N_PLANT_OUT)

    def topic(self, name: str, config: int = 0) -> dict[str, np.ndarray]:
        """One topic's columns, ``t_s`` first."""
        return _topic(name, self.t_s, self.station, self.rows, self.cueing[config], self.plant[config])


def _topic(name, t_s, station, rows, cue, plant) -> dict[str, np.ndarray]:
    if name == "/aircraft/pilot_station":
        fields, arr = PILOT_STATION, station
    elif name in ROW_SLICES:
        fields, arr = TOPIC_FIELDS[name], rows[:, ROW_SLICES[name]]
    else:
        fields, arr = {"/cueing/command": (COMMAND, cue[:, :len(COMMAND)]),
                       "/cueing/internal": (INTERNAL, cue[:, len(COMMAND):]),
                       "/plant/feedback": (PLANT_FEEDBACK, plant[:, :len(PLANT_FEEDBACK)]),
                       "/plant/truth": (PLANT_TRUTH, plant[:, len(PLANT_FEEDBACK):])}[name]
    cols = {"t_s": t_s}
    cols.update({c: arr[:, i] for i, c in enumerate(fields)})
    return cols


class FlightRecord:
    """What a flight leaves for its summary and plots, in bounded memory, fed block by block.

    ``n`` frames were flown. :meth:`topic` gives the kept frames: all of them up to
    ``KEEP_FRAMES``, beyond that every ``stride``-th (the stride doubles as the flight
    grows). Exact over the whole flight: the metrics of the cueing core, the frames
    held per configuration and those with any axis at a command clamp or the cab at
    a travel stop (as ``flightsim.fidelity.metrics.limit_time_frac`` counts them), the capture
    time, the a_z moments and range; over the last ``window_s``: every frame of the
    formation error, a_z, pitch stick and q-bar.
    """

    def __init__(self, configs: list[CueingConfig], dt_s: float, window_s: float, metrics: np.ndarray) -> None:
        nc = len(configs)
        self.configs = configs
        self.dt_s = dt_s
        self.metrics = metrics
        self.n = 0
        self.stopped = ""              # why the flight ended early, "" if it ran to the end
        self.overruns = 0              # --realtime: frames that finished after their deadline
        self.jitter_ms = 0.0           # --realtime: RMS lateness of frame starts
        self.wall_s = 0.0
        self.interrupt: BaseException | None = None   # the interrupt that ended the flight, re-raised by the CLI
        self.stride = 1
        self._kept = 0
        self._t = np.empty(KEEP_FRAMES)
        self._station = np.empty((KEEP_FRAMES, len(PILOT_STATION)))
        self._rows = np.empty((KEEP_FRAMES, N_ROW))
        self._cue = np.empty((nc, KEEP_FRAMES, N_OUTPUTS))
        self._plant = np.empty((nc, KEEP_FRAMES, N_PLANT_OUT))
        self.held_frames = np.zeros(nc, dtype=np.int64)
        self.limit_frames = np.zeros(nc, dtype=np.int64)   # any axis at a command clamp or a travel stop
        self._at_limit = LimitCounter(Limits.from_configs(configs), nc, OUTPUT_NAMES, PLANT_FEEDBACK + PLANT_TRUTH)
        self.capture_s: float | None = None
        self.az_ref = math.nan             # a_z moments about the first frame's (no cancellation)
        self.az_sums = np.zeros(3)         # frames, sum, sum of squares of a_z - az_ref
        self.az_min, self.az_max = math.inf, -math.inf
        self.window_frames = max(1, int(round(window_s / dt_s)))
        self.tail_names = ("t_s", "dx_ft", "dy_ft", "dz_ft", "in_formation", "az_fps2", "pitch_stick", "qbar_psf")
        self._tail = np.empty((self.window_frames, len(self.tail_names)))   # the last window's frames, a ring

    def add(self, b: Block) -> None:
        m = len(b.t_s)
        self.n = b.k0 + m
        self.held_frames += np.count_nonzero(b.cueing[:, :, _HELD] > 0.5, axis=1)
        self.limit_frames += self._at_limit(b.cueing, b.plant)
        if self.capture_s is None:
            inside = np.flatnonzero(b.rows[:, FE_IN_FORMATION] > 0.5)
            if inside.size:
                self.capture_s = float(b.t_s[inside[0]])
        az = b.station[:, _AZ]
        if b.k0 == 0:
            self.az_ref = float(az[0])
        d = az - self.az_ref
        self.az_sums += (m, d.sum(), (d * d).sum())
        self.az_min, self.az_max = min(self.az_min, float(az.min())), max(self.az_max, float(az.max()))
        # the window's ring: frame k in row k % window_frames
        W = self.window_frames
        k = max(b.k0, self.n - W)
        while k < self.n:                               # at most two runs: up to the ring's end, from its start
            k1 = min(self.n, k - k % W + W)
            i0, i1 = k - b.k0, k1 - b.k0
            r = self._tail[k % W:k % W + i1 - i0]
            r[:, 0] = b.t_s[i0:i1]
            r[:, 1], r[:, 2], r[:, 3] = b.rows[i0:i1, FE_DX_FT], b.rows[i0:i1, FE_DY_FT], b.rows[i0:i1, FE_DZ_FT]
            r[:, 4] = b.rows[i0:i1, FE_IN_FORMATION]
            r[:, 5] = az[i0:i1]
            r[:, 6] = b.rows[i0:i1, PC_PITCH_STICK]
            r[:, 7] = b.station[i0:i1, _QBAR]
            k = k1
        # the kept frames: every stride-th, halved when full
        while True:
            first = -b.k0 % self.stride                 # the block's first frame on the stride
            n_sel = len(range(first, m, self.stride))
            if self._kept + n_sel <= KEEP_FRAMES:
                break
            half = (self._kept + 1) // 2
            for a in (self._t, self._station, self._rows):
                a[:half] = a[:self._kept:2]
            for a in (self._cue, self._plant):
                a[:, :half] = a[:, :self._kept:2]
            self._kept = half
            self.stride *= 2
        j0, j1, sel = self._kept, self._kept + n_sel, slice(first, m, self.stride)
        self._t[j0:j1] = b.t_s[sel]
        self._station[j0:j1] = b.station[sel]
        self._rows[j0:j1] = b.rows[sel]
        self._cue[:, j0:j1] = b.cueing[:, sel]
        self._plant[:, j0:j1] = b.plant[:, sel]
        self._kept = j1

    def topic(self, name: str, config: int = 0) -> dict[str, np.ndarray]:
        """One topic's columns (``t_s`` first) over the kept frames."""
        k = self._kept
        return _topic(name, self._t[:k], self._station[:k], self._rows[:k], self._cue[config, :k],
                      self._plant[config, :k])

    def window(self) -> dict[str, np.ndarray]:
        """Every frame of the last ``window_s`` (or less if fewer were flown): formation error, a_z, stick, q-bar."""
        W, at = self.window_frames, self.n % self.window_frames
        tail = self._tail[:self.n] if self.n < W else np.concatenate([self._tail[at:], self._tail[:at]])
        return {c: tail[:, i] for i, c in enumerate(self.tail_names)}


class _Mangen:
    """MANGEN overrides of the cueing inputs, applied block by block (in order: a replace
    sets the channel and drops what earlier adds gave it, an add adds)."""

    def __init__(self, sc: Scenario) -> None:
        self.items = []
        for i, m in enumerate(sc.mangen):
            if m.channel not in PILOT_STATION:
                raise FlightsimError(f"mangen[{i}].channel: {m.channel!r} is not a cueing input "
                                     f"(one of {', '.join(PILOT_STATION)})")
            sig = parse_signal(m.kind, dict(m.params))
            Override(m.channel, sig, m.mode)          # validates mode
            self.items.append((PILOT_STATION.index(m.channel), m.mode == "replace", sig))

    def apply(self, t_s: np.ndarray, u: np.ndarray) -> None:
        rep: dict[int, np.ndarray] = {}
        add: dict[int, np.ndarray] = {}
        for j, replace, sig in self.items:
            y = sig(t_s)
            if replace:
                rep[j], add[j] = y, np.zeros_like(y)
            else:
                add[j] = add.get(j, 0.0) + y
        for j, y in rep.items():
            u[:, j] = y
        for j, y in add.items():
            u[:, j] += y


def _set_turbulence(f: FDM, sc: Scenario, seed: int) -> None:
    t = sc.turbulence
    f["simulation/randomseed"] = float(seed)
    f["atmosphere/turb-type"] = float(TURB_TYPE[t.model])
    if t.model in ("milspec", "tustin"):
        f["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = t.wind_20ft_kt * KTS_TO_FPS
        f["atmosphere/turbulence/milspec/severity"] = float(t.severity)


class Flight:
    """One scripted formation flight, ready to ``run()``.

    ``configs``: the cueing configurations flown in lockstep on the same flight
    (their plants included); the first is the one the summary reports.
    """

    def __init__(self, sc: Scenario, configs: list[CueingConfig], visual=None) -> None:
        """``visual(fdm)``, if given, sets up the receiver's JSBSim before its trim (``flightsim.aero.visual``)."""
        if not configs:
            raise FlightsimError("no cueing configuration to fly")
        self.sc = sc
        r = sc.rates
        self.dt_s = 1.0 / r.cueing_hz
        self.n_sub = int(round(r.fdm_hz / r.cueing_hz))
        self.n = frames(sc)
        self.mangen = _Mangen(sc)
        # receiver, trimmed at its start; the local frame is centred on it
        rc = sc.receiver
        if rc.heading_deg:
            raise FlightsimError("receiver.heading_deg: only 0 (north) is supported")
        self.rx = FDM(rc.aircraft, r.fdm_hz)
        if visual is not None:
            visual(self.rx)
        self.rx_trim = self.rx.trim(rc.ktas, rc.alt_ft, lat_deg=sc.lat_deg)
        self.n_tanks = 0
        while self.rx.has(f"propulsion/tank[{self.n_tanks}]/contents-lbs"):
            self.n_tanks += 1
        self.frame = LocalFrame(math.radians(sc.lat_deg), math.radians(sc.lon_deg), rc.alt_ft)
        tk = sc.tanker
        lat_t, lon_t, _ = self.frame.geodetic(tk.ahead_ft, tk.right_ft, 0.0)
        self.tk = Tanker(tk.aircraft, tk.ktas, tk.alt_ft, 0.0, math.degrees(lat_t), math.degrees(lon_t), r.tanker_hz)
        self.tk_every = int(round(r.fdm_hz / r.tanker_hz))
        _set_turbulence(self.rx, sc, 2 * sc.seed + 1)
        _set_turbulence(self.tk.fdm, sc, 2 * sc.seed + 2)
        self.pilot = FormationPilot(sc.pilot, self.dt_s, self.n, sc.seed, self.rx_trim.throttle_norm,
                                    self.rx_trim.alpha_deg)
        # cueing core and plants, one row per configuration
        self.configs = configs
        if len({c.algorithm for c in configs}) > 1:
            raise FlightsimError("configurations flown together must share one algorithm (got "
                                 f"{', '.join(sorted({c.algorithm for c in configs}))})")
        # the thesis core is reached without a look-up (cueing.host.host_algorithm), another by its name
        alg = None if configs[0].algorithm == THESIS_ALGORITHM else algorithm_of(configs[0])
        self._chunk = run_closed_loop_chunk  # the kernel algorithm's chunk driver
        if isinstance(alg, Algorithm):
            from cueing.batch import kernel_loop, run_closed_loop_chunk as chunk_of

            self._chunk = partial(chunk_of, loop=kernel_loop(alg))
        make_row = alg.compile_params if isinstance(alg, Algorithm) else compile_params
        self.P = np.stack([make_row(c, self.dt_s) for c in configs])
        plants = [build_plant(c.plant, self.dt_s) for c in configs]
        self.PP = np.stack([p.params for p in plants])
        models = {c.plant.model for c in configs}
        if len(models) > 1:
            raise FlightsimError("configurations flown together must share one plant model "
                                 f"(got {', '.join(sorted(models))})")
        self.S, self.PS, self.Y = closed_loop_state(len(configs), plants[0].initial_state(),
                                                    alg.state.size if isinstance(alg, Algorithm) else N_STATE)
        # a host algorithm (cueing.host: the MPC) flies its configurations through its own group
        self.host = (HostGroup(host_loop(alg), configs, self.dt_s, self.PP, plants[0].initial_state())
                     if isinstance(alg, HostAlgorithm) else None)
        self._warm_up()
        self.tk_ahead = ahead(self.tk, TANKER_READS)

    def _warm_up(self) -> None:
        """Load the compiled cueing and frame kernels now, on scratch state, so the first frame is on time."""
        S, PS, Y = (a.copy() for a in (self.S, self.PS, self.Y))
        nc = len(self.configs)
        if self.host is None:
            self._chunk(self.P, self.PP, S, PS, Y, np.zeros((1, len(PILOT_STATION))), np.zeros((nc, 1, N_OUTPUTS)),
                        np.zeros((nc, 1, N_PLANT_OUT)), np.zeros((nc, N_METRICS)), 0)
        else:
            scratch = HostGroup(self.host.loop, self.configs, self.dt_s, self.PP, PS[0])
            scratch.run(self._trim_inputs()[None, :])
        p = self.pilot
        w, lay, _ = work_buffer([np.zeros(N_X), np.zeros(N_GEO), np.zeros(N_FS), p.g, p.opp, p.ops, p.buf, p.noise,
                                 np.zeros(1), np.zeros((1, len(PILOT_STATION))), np.zeros((1, N_ROW)),
                                 np.zeros(N_HAND)])
        frame(w, lay, 0, 0)

    def _trim_inputs(self) -> np.ndarray:
        """Aircraft inputs of trimmed level flight (a_z = -g), for a host algorithm's warm-up."""
        u = np.zeros(len(PILOT_STATION))
        u[PILOT_STATION.index("az_fps2")] = -G_FPS2
        u[PILOT_STATION.index("qbar_psf")] = self.rx_trim.qbar_psf
        return u

    def _host_step(self, P, PP, S, PS, Y, u, out, fb, metrics, k0) -> None:
        """``run_closed_loop_chunk``'s call for a host algorithm's group (it keeps its own state)."""
        self.host.run(u, out, fb)
        metrics[:] = self.host.metrics

    def endurance_s(self) -> float:
        """Seconds the receiver's fuel lasts at its trimmed fuel flow, down to the reserve: an upper
        bound (manoeuvring burns more). JSBSim's fuel flow needs a step, taken on a scratch copy."""
        rc = self.sc.receiver
        f = FDM(rc.aircraft, self.sc.rates.fdm_hz)
        f.trim(rc.ktas, rc.alt_ft, lat_deg=self.sc.lat_deg)
        f.step(2)
        flow_pps = sum(f[f"propulsion/engine[{i}]/fuel-flow-rate-pps"] for i in range(f.n_engines))
        return (f["propulsion/total-fuel-lbs"] - FUEL_RESERVE_LBS) / flow_pps if flow_pps > 0 else math.inf

    def run(self, observers=(), progress=None, realtime: bool = False,
            interrupts: tuple[type[BaseException], ...] = (KeyboardInterrupt,),
            telemetry=None, plant_step=None, hands=None) -> FlightRecord:
        """Fly the scenario; every block of frames goes to each of ``observers`` (callables
        taking a :class:`Block`), then to the returned record. ``progress(k, n)`` is called
        every second of flight time.

        ``telemetry(t_s, station, row, cueing, plant)``, if given, gets every
        ``telemetry.every``-th frame's values (configuration 0's outputs); ``plant_step``
        replaces ``run_closed_loop_chunk`` (same arguments, one frame a call: a networked
        base). Either makes the core run every frame.

        ``hands`` (a person flying, ``flightsim.pilot``): ``hands.start(hand, rows)`` gets the frame
        kernel's hand slots (``flightsim.fly.rows.HAND``) and the block's rows once, then
        ``hands(k, j)`` runs before each frame's kernel (frame ``k``, row ``j`` of the block).

        An exception of ``interrupts`` (Ctrl-C; the CLI adds its SIGTERM exception) ends the
        flight after the last whole frame: the frames flown go to the observers as for any
        other end, and the record keeps the exception in ``interrupt``."""
        sc, n, nc, dt = self.sc, self.n, len(self.configs), self.dt_s
        rec = FlightRecord(self.configs, dt, 60.0, np.zeros((nc, N_METRICS)))
        sinks = (*observers, rec.add)
        rx, pilot, lf = self.rx, self.pilot, self.frame
        rx_get = [rx.node(p).get_double_value for p in RECEIVER_READS]
        # the receiver's reads, then the tanker's, in the layout of flightsim.fly.frame.X_NAMES
        (g_lat, g_lon, g_h, g_phi, g_th, g_psi, g_alpha, g_beta, g_vt, g_vc, g_mach, g_nz, g_hdot, g_q, g_r, g_vn, g_ve,
         g_hagl, g_fuel, g_ax, g_ay, g_az, g_p, g_qbar, r_time) = rx_get
        node = rx.node
        s_elev = node("fcs/elevator-cmd-norm").set_double_value
        s_ail = node("fcs/aileron-cmd-norm").set_double_value
        s_thr = [node(f"fcs/throttle-cmd-norm[{i}]").set_double_value for i in range(rx.n_engines)]
        rx_run = rx.exec.run
        tanks = [node(f"propulsion/tank[{i}]/contents-lbs") for i in range(self.n_tanks)] if sc.tanker.refuel else []
        refuel = [(tank.set_double_value, tank.get_double_value()) for tank in tanks]
        fm = sc.formation
        geo = np.zeros(N_GEO)
        geo[[LAT0, LON0, H0, R_M, R_N_COS, OFF_X, OFF_Y, OFF_Z, CAPTURE, LOST, RENDEZVOUS_MAX, SETTLE, THR_TRIM,
             DT]] = (
            lf.lat0_rad, lf.lon0_rad, lf.h0_ft, lf.r_m_ft, lf.r_n_cos_ft, -fm.aft_ft, fm.right_ft,
            fm.below_ft, fm.capture_ft, fm.lost_ft, fm.rendezvous_max_ft, round(sc.settle_s / dt),
            self.rx_trim.throttle_norm, dt)
        # the block: preallocated rows the frames fill; the cueing core runs every cue_every frames.
        # Everything the frame kernel touches lives in one flat buffer w (the pilot's state too).
        B = BLOCK_FRAMES
        w, lay, (x, geo, fs, pilot.g, pilot.opp, pilot.ops, pilot.buf, pilot.noise, t_b, U, rows, hand) = work_buffer(
            [np.zeros(N_X), geo, np.zeros(N_FS), pilot.g, pilot.opp, pilot.ops, pilot.buf, pilot.noise, np.zeros(B),
             np.zeros((B, len(PILOT_STATION))), np.zeros((B, N_ROW)), np.zeros(N_HAND)])
        if hands is not None:
            hands.start(hand, rows)
        wv = memoryview(w)                      # the controls read back as floats
        i_sp, i_sr, i_thr, i_inside = (int(lay[W_FS, 0]) + i for i in (STICK_P, STICK_R, THR, INSIDE))
        pack_rx = struct.Struct(f"{len(RECEIVER_READS)}d").pack_into
        at_rx, i_tk = 8 * int(lay[W_X, 0]), int(lay[W_X, 0]) + len(RECEIVER_READS)
        w_tk = wv[i_tk:i_tk + len(TANKER_READS)]
        cue_every = 1 if realtime or telemetry is not None or plant_step is not None else B
        step = self._chunk if plant_step is None else plant_step
        if self.host is not None and plant_step is None:  # (a networked base cues a host algorithm itself)
            step = self._host_step
            for inst in self.host.instances:
                inst.realtime = realtime  # a solve over its budget falls back (cueing.mpc)
        tel_every = telemetry.every if telemetry is not None else 0
        O, F = np.empty((nc, B, N_OUTPUTS)), np.empty((nc, B, N_PLANT_OUT))
        o_c, f_c = np.empty((nc, cue_every, N_OUTPUTS)), np.empty((nc, cue_every, N_PLANT_OUT))
        P, PP, S, PS, Y, M = self.P, self.PP, self.S, self.PS, self.Y, rec.metrics
        mangen = self.mangen if self.mangen.items else None
        k0 = cued = 0                          # first frame of the block, frames of it through the core

        def cue(j: int) -> None:
            """Frames cued..j-1 of the block (MANGEN, then the core and plant); the one place the plant steps."""
            nonlocal cued
            j0 = cued
            if j <= j0:
                return
            u = U[j0:j]
            oc, fc = (o_c, f_c) if j - j0 == cue_every else (np.empty((nc, j - j0, N_OUTPUTS)),
                                                             np.empty((nc, j - j0, N_PLANT_OUT)))
            with held():                # an interrupt after the step would have the last flush redo it
                if mangen is not None:
                    mangen.apply(t_b[j0:j], u)
                step(P, PP, S, PS, Y, u, oc, fc, M, k0 + j0)
                O[:, j0:j], F[:, j0:j] = oc, fc
                cued = j

        def flush(j: int) -> None:
            """The block's first j frames to the observers (each gets it once, however an interrupt falls)."""
            nonlocal k0, cued
            with held():
                cue(j)
                if j:
                    block = Block(k0, t_b[:j], U[:j], rows[:j], O[:, :j], F[:, :j])
                    for sink in sinks:
                        sink(block)
                k0 += j
                cued = 0

        n_sub, tk_every = self.n_sub, self.tk_every
        every = max(1, int(round(1.0 / dt)))
        sub = 0
        w[i_tk:i_tk + len(TANKER_READS)] = self.tk_ahead.first
        tk_next = self.tk_ahead.rows(n * n_sub // tk_every).__next__
        t_wall0 = time.perf_counter()
        late_sq = 0.0
        stopped = ""
        k = j = 0
        try:
            for k in range(n):
                j = k - k0
                if realtime:
                    due = t_wall0 + k * dt
                    now = time.perf_counter()
                    if now < due:
                        time.sleep(due - now)
                        now = time.perf_counter()
                    late = now - due
                    late_sq += late * late
                    if late > dt:
                        # an overrun: count it and re-anchor the schedule (a simulator drops the deficit)
                        rec.overruns += 1
                        t_wall0 += late
                if hands is not None:
                    hands(k, j)
                # --- both aircraft at t_k (the tanker's as of its last step); the frame's checks, pilot and row
                pack_rx(w, at_rx, g_lat(), g_lon(), g_h(), g_phi(), g_th(), g_psi(), g_alpha(), g_beta(), g_vt(),
                        g_vc(), g_mach(), g_nz(), g_hdot(), g_q(), g_r(), g_vn(), g_ve(), g_hagl(), g_fuel(),
                        g_ax(), g_ay(), g_az(), g_p(), g_qbar(), r_time())
                status = frame(w, lay, k, j)
                if status:
                    stopped = _why(status, x, fs, k * dt)
                    break
                s_elev(wv[i_sp])
                s_ail(wv[i_sr])
                thr = wv[i_thr]
                for s in s_thr:
                    s(thr)
                # --- cueing core and plant, every cue_every frames; the block to the observers when full
                if j + 1 - cued == cue_every:
                    cue(j + 1)
                if telemetry is not None and k % tel_every == 0:
                    telemetry(t_b[j], U[j], rows[j], O[0, j], F[0, j])
                if j + 1 == B:
                    flush(B)
                # --- advance to t_k+1
                for _ in range(n_sub):
                    if not rx_run():
                        raise FlightStopped(f"receiver: JSBSim stopped at t = {k * dt:.2f} s")
                    sub += 1
                    if sub % tk_every == 0:
                        w_tk[:] = tk_next()
                if k % every == 0:
                    if wv[i_inside]:
                        for set_lbs, lbs in refuel:     # the boom gives back what the engines burnt
                            set_lbs(lbs)
                    if progress is not None:
                        progress(k, n)
            else:
                k = n
        except (FlightStopped, TankerStopped) as exc:
            stopped = str(exc)
        except interrupts as exc:
            stopped = f"interrupted at t = {k * dt:.2f} s"
            rec.interrupt = exc
        finally:
            self.tk_ahead.close()
            # the frames of the block not yet handed on: whole frames only (before frame k)
            flush(max(0, k - k0))
        rec.n = k0
        rec.stopped = stopped
        rec.wall_s = time.perf_counter() - t_wall0
        if realtime and k:
            rec.jitter_ms = 1000.0 * math.sqrt(late_sq / k)
        if progress is not None:
            progress(k, n)
        return rec


def metric_dict(rec: FlightRecord, i: int = 0) -> dict[str, float]:
    return dict(zip(METRIC_NAMES, rec.metrics[i].tolist()))
