"""The JSBSim layer: load an aircraft, trim it, step it, read the pilot station.

One :class:`FDM` wraps one ``jsbsim.FGFDMExec``; any number of them live side
by side in one process (ownship, tanker, ...), each with its own property tree.

Aircraft are looked up by name, first among flightsim's own definitions
(``aircraft.ROOT/<name>/<name>.xml``), then among the aircraft bundled with the
jsbsim package, so ``FDM("f18")`` and ``FDM("f16")`` both work without the
user setting any path.

Signals are read through property nodes resolved once at construction
(``FGPropertyNode.get_double_value``), never by string look-up in the frame
loop. Conventions are JSBSim's and the project's: body axes x forward, y
right, z down; the pilot-station accelerations are specific force
(``accelerations/a-pilot-z-ft_sec2`` is about -g cos(theta) in level flight).
"""

from __future__ import annotations

import math
import threading
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import jsbsim
import numpy as np

import aircraft
from cueing.constants import M_PER_FT, RAD2DEG
from flightsim.errors import FlightsimError

KTS_TO_FPS = 1852.0 / M_PER_FT / 3600.0

JSBSIM_ROOT = Path(jsbsim.get_default_root_dir())

# Trim modes of FGTrim (JSBSim's TrimMode enumeration).
TRIM_FULL = 1

# The latitude at which JSBSim's WGS-84 gravity (less the centrifugal term)
# is closest to the project's g = 32.174 ft/s^2; the default for every IC.
DEFAULT_LAT_DEG = 45.0


# --------------------------------------------------------------------------
# JSBSim's console output: captured, never printed.

class _CaptureLogger(jsbsim.FGLogger):
    """Collects JSBSim's log records (warnings, trim diagnostics) in memory.

    JSBSim's logger is per thread, so one is installed in every thread that
    creates or trims an FDM. Records at WARN and above are kept (the last 50)
    so a trim failure can quote JSBSim's own reason.
    """

    def __init__(self) -> None:
        super().__init__()
        self.records: list[str] = []
        self._level = jsbsim.LogLevel.INFO
        self._parts: list[str] = []

    def set_level(self, level) -> None:
        self._level = level
        self._parts = []

    def file_location(self, filename: str, line: int) -> None:
        pass

    def message(self, message: str) -> None:
        self._parts.append(message)

    def format(self, format) -> None:
        pass

    def flush(self) -> None:
        text = "".join(self._parts).strip()
        self._parts = []
        if text and self._level >= jsbsim.LogLevel.WARN:
            self.records.append(text)
            del self.records[:-50]


_local = threading.local()


def _logger() -> _CaptureLogger:
    log = getattr(_local, "logger", None)
    if log is None:
        log = _CaptureLogger()
        jsbsim.set_logger(log)
        _local.logger = log
    return log


# --------------------------------------------------------------------------
# Finding aircraft.

@dataclass(frozen=True)
class AircraftSource:
    """Where an aircraft definition was found.

    ``aircraft_dir`` is the folder JSBSim gets as its aircraft path (it holds
    ``<name>/<name>.xml``); ``origin`` is ``"flightsim"`` or ``"jsbsim"``.
    """

    name: str
    xml_path: Path
    aircraft_dir: Path
    origin: str


def _search_dirs() -> list[tuple[Path, str]]:
    return [(Path(aircraft.ROOT), "flightsim"), (JSBSIM_ROOT / "aircraft", "jsbsim")]


def known_aircraft() -> list[str]:
    """Names of every aircraft :func:`find_aircraft` can load, ours first."""
    names: list[str] = []
    for folder, _ in _search_dirs():
        if folder.is_dir():
            for sub in sorted(folder.iterdir()):
                if (sub / f"{sub.name}.xml").is_file() and sub.name not in names:
                    names.append(sub.name)
    return names


def find_aircraft(name: str) -> AircraftSource:
    """Resolve an aircraft name to its definition: flightsim's, then JSBSim's.

    Raises FlightsimError naming the folders searched and some known names.
    """
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise FlightsimError(f"aircraft {name!r}: not a valid aircraft name")
    for folder, origin in _search_dirs():
        xml = folder / name / f"{name}.xml"
        if xml.is_file():
            return AircraftSource(name, xml, folder, origin)
    where = ", ".join(str(f) for f, _ in _search_dirs())
    some = ", ".join(known_aircraft()[:12])
    raise FlightsimError(f"unknown aircraft {name!r} (looked in {where}); known: {some}, ...")


def _engine_files(src: AircraftSource) -> list[Path]:
    """The engine definition file of every engine, in engine order.

    Mirrors JSBSim's search: the aircraft folder, its Engines/engines/Engine/
    engine sub-folder, then the bundled engine folder.
    """
    root = ET.parse(src.xml_path).getroot()
    base = src.xml_path.parent
    dirs = [base] + [base / d for d in ("Engines", "engines", "Engine", "engine")]
    dirs.append(JSBSIM_ROOT / "engine")
    files = []
    for el in root.iter("engine"):
        fname = el.get("file")
        if fname is None:
            continue
        for d in dirs:
            p = d / f"{fname}.xml"
            if p.is_file():
                files.append(p)
                break
        else:
            raise FlightsimError(f"aircraft {src.name!r}: engine file {fname!r} not found")
    return files


def _milthrust_lbs(engine_xml: Path) -> float:
    """Sea-level static military thrust of a turbine engine file (0 if none)."""
    el = ET.parse(engine_xml).getroot().find("milthrust")
    if el is None or el.text is None:
        return 0.0
    value = float(el.text)
    unit = (el.get("unit") or "LBS").upper()
    return value * (0.224808943 if unit == "N" else 1.0)


# --------------------------------------------------------------------------
# Trim result.

@dataclass(frozen=True)
class TrimResult:
    """A trimmed (or current) flight state; units in every field name.

    ``stab_deg`` is the pitch control surface (JSBSim ``fcs/elevator-pos-deg``,
    the stabilator on the F/A-18), trailing edge down positive.
    ``mil_thrust_lbs`` is the thrust all engines give at military power at
    this Mach and altitude; ``thrust_lbs <= mil_thrust_lbs`` means the trim
    needs no afterburner. ``ax/ay/az_fps2`` are the pilot-station specific
    forces (body axes, z down).
    """

    aircraft: str
    ktas: float
    kcas: float
    alt_ft: float
    gamma_deg: float
    alpha_deg: float
    theta_deg: float
    stab_deg: float
    pitch_trim_norm: float
    throttle_norm: float
    thrust_lbs: float
    mil_thrust_lbs: float
    qbar_psf: float
    mach: float
    ax_fps2: float
    ay_fps2: float
    az_fps2: float

    def to_dict(self) -> dict:
        return asdict(self)


# --------------------------------------------------------------------------
# The pilot-station reader.

class PilotStation:
    """Reads the cueing core's inputs from one FDM, allocation-free per frame.

    ``read()`` fills and returns the same float64 array each call (copy it
    to keep a frame), in the order of ``FIELDS``: specific force at the pilot station (ft/s^2, body
    axes x fwd / y right / z down), roll rate p (deg/s, from
    ``velocities/p-rad_sec``) and dynamic pressure (psf).
    """

    FIELDS = ("ax_fps2", "ay_fps2", "az_fps2", "p_dps", "qbar_psf")

    def __init__(self, fdm: "FDM") -> None:
        self._ax = fdm.node("accelerations/a-pilot-x-ft_sec2").get_double_value
        self._ay = fdm.node("accelerations/a-pilot-y-ft_sec2").get_double_value
        self._az = fdm.node("accelerations/a-pilot-z-ft_sec2").get_double_value
        self._p = fdm.node("velocities/p-rad_sec").get_double_value
        self._qbar = fdm.node("aero/qbar-psf").get_double_value
        self.values = np.zeros(len(self.FIELDS))

    def read(self) -> np.ndarray:
        v = self.values
        v[0] = self._ax()
        v[1] = self._ay()
        v[2] = self._az()
        v[3] = self._p() * RAD2DEG
        v[4] = self._qbar()
        return v

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.FIELDS, self.read().tolist()))


# --------------------------------------------------------------------------
# The FDM.

class FDM:
    """One JSBSim aircraft: load, initial conditions, trim, step, read.

    ``rate_hz`` is the integration rate (one ``step()`` advances 1/rate_hz s).
    Property access is by cached node: ``fdm["aero/alpha-deg"]`` resolves the
    name once, later reads go straight to the node; ``node(name)`` gives the
    node itself for tight loops.
    """

    def __init__(self, aircraft_name: str = "f18", rate_hz: float = 120.0) -> None:
        if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 10000.0):
            raise FlightsimError(f"rate_hz={rate_hz!r}: must be between 1 and 10000 Hz")
        self.source = find_aircraft(aircraft_name)
        self.name = aircraft_name
        self.rate_hz = float(rate_hz)
        self._log = _logger()
        jsbsim.FGJSBBase().debug_lvl = 0
        ex = jsbsim.FGFDMExec(str(JSBSIM_ROOT))
        ex.set_debug_level(0)
        ex.disable_output()
        src = self.source
        self._log.records.clear()
        try:
            ok = ex.load_model_with_paths(
                src.name, str(src.aircraft_dir), str(JSBSIM_ROOT / "engine"),
                str(JSBSIM_ROOT / "systems"))
        except jsbsim.BaseError as exc:
            msg = " ".join(str(exc).split())
            raise FlightsimError(f"aircraft {src.name!r}: JSBSim could not load {src.xml_path}: {msg}") from None
        if not ok:
            raise FlightsimError(f"aircraft {src.name!r}: JSBSim could not load {src.xml_path}"
                                 + self._last_log())
        ex.set_dt(1.0 / self.rate_hz)
        self.exec = ex
        self._nodes: dict[str, jsbsim.FGPropertyNode] = {}
        self._pm = ex.get_property_manager()
        self._run = ex.run
        self.n_engines = ex.get_propulsion().get_num_engines()
        self._milthrust_sls_lbs = [_milthrust_lbs(p) for p in _engine_files(src)]
        n_tanks = 0
        while self.has(f"propulsion/tank[{n_tanks}]/contents-lbs"):
            n_tanks += 1
        self._fuel0_lbs = [self[f"propulsion/tank[{i}]/contents-lbs"] for i in range(n_tanks)]
        self.pilot = PilotStation(self)
        self._t = self.node("simulation/sim-time-sec").get_double_value

    def __repr__(self) -> str:
        return f"FDM({self.name!r}, rate_hz={self.rate_hz:g}, t_s={self.t_s:.3f})"

    # -- properties -------------------------------------------------------
    def node(self, name: str) -> jsbsim.FGPropertyNode:
        """The property node for ``name``, resolved once and cached."""
        n = self._nodes.get(name)
        if n is None:
            n = self._pm.get_node(name)
            if n is None:
                raise FlightsimError(f"aircraft {self.name!r}: no JSBSim property {name!r}")
            self._nodes[name] = n
        return n

    def has(self, name: str) -> bool:
        return name in self._nodes or self._pm.hasNode(name)

    def __getitem__(self, name: str) -> float:
        return self.node(name).get_double_value()

    def __setitem__(self, name: str, value: float) -> None:
        # Writing creates nothing: an unknown name is an error, not a new node.
        self.node(name).set_double_value(float(value))

    def _last_log(self, n: int = 3) -> str:
        recs = self._log.records[-n:]
        return (": " + " / ".join(r.replace("\n", " ") for r in recs)) if recs else ""

    # -- time -------------------------------------------------------------
    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def t_s(self) -> float:
        return self._t()

    def step(self, n: int = 1) -> None:
        """Advance ``n`` integration steps of ``dt_s``."""
        run = self._run
        for _ in range(n):
            if not run():
                raise FlightsimError(f"aircraft {self.name!r}: JSBSim stopped at t={self.t_s:.3f} s"
                                     + self._last_log())

    def run_for(self, t_s: float) -> None:
        """Advance by ``t_s`` seconds (rounded to whole steps)."""
        self.step(int(round(t_s * self.rate_hz)))

    # -- initial conditions and trim -------------------------------------
    def set_ic(self, ktas: float, alt_ft: float, gamma_deg: float = 0.0,
               heading_deg: float = 0.0, lat_deg: float = DEFAULT_LAT_DEG,
               lon_deg: float = 0.0, gear_down: bool = False) -> None:
        """Set wings-level initial conditions (true airspeed) and run the IC.

        Engines are started running, the gear is up unless ``gear_down``, the
        stick is centred, the tanks refilled to the loaded contents (so a trim
        does not depend on what was flown before) and the sim clock reset. The terrain is put at least
        1000 ft below the aircraft (sea-level trims fly, they do not sit on
        the runway); the atmosphere depends on altitude above sea level only.
        """
        ex = self.exec
        ex["ic/terrain-elevation-ft"] = min(0.0, alt_ft - 1000.0)
        ex["ic/lat-geod-deg"] = lat_deg
        ex["ic/long-gc-deg"] = lon_deg
        ex["ic/h-sl-ft"] = alt_ft
        ex["ic/vt-kts"] = ktas
        ex["ic/gamma-deg"] = gamma_deg
        ex["ic/psi-true-deg"] = heading_deg
        ex["ic/phi-deg"] = 0.0
        ex["ic/beta-deg"] = 0.0
        ex["ic/p-rad_sec"] = 0.0
        ex["ic/q-rad_sec"] = 0.0
        ex["ic/r-rad_sec"] = 0.0
        for prop in ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm"):
            if self.has(prop):
                self[prop] = 0.0
        for i, lbs in enumerate(self._fuel0_lbs):
            self[f"propulsion/tank[{i}]/contents-lbs"] = lbs
        gear = 1.0 if gear_down else 0.0
        for prop in ("gear/gear-cmd-norm", "gear/gear-pos-norm"):
            if self.has(prop):
                self[prop] = gear
        ex.set_sim_time(0.0)
        if not ex.run_ic():
            raise FlightsimError(f"aircraft {self.name!r}: JSBSim rejected the initial conditions"
                                 f" {ktas:g} KTAS / {alt_ft:g} ft" + self._last_log())
        self["propulsion/set-running"] = -1

    def trim(self, ktas: float, alt_ft: float, gamma_deg: float = 0.0,
             lat_deg: float = DEFAULT_LAT_DEG, allow_afterburner: bool = False) -> TrimResult:
        """Trim in steady wings-level flight with JSBSim's own trim (tFull).

        Trimmed means JSBSim's trim converged (udot, vdot, wdot, pdot, qdot,
        rdot all within its tolerances) and, unless ``allow_afterburner``,
        the thrust needed is within the military rating at this condition.
        Anything else raises FlightsimError naming the condition and why.
        """
        cond = f"{self.name} at {ktas:g} KTAS / {alt_ft:g} ft"
        if gamma_deg:
            cond += f" / gamma {gamma_deg:g} deg"
        if not (math.isfinite(ktas) and ktas > 0):
            raise FlightsimError(f"cannot trim {cond}: airspeed must be > 0 KTAS")
        if not (math.isfinite(alt_ft) and -1000.0 <= alt_ft <= 100000.0):
            raise FlightsimError(f"cannot trim {cond}: altitude must be within -1000..100000 ft")
        if not (math.isfinite(gamma_deg) and abs(gamma_deg) < 90.0):
            raise FlightsimError(f"cannot trim {cond}: flight-path angle must be within +-90 deg")
        jsbsim.set_logger(self._log)
        self._log.records.clear()
        self.set_ic(ktas, alt_ft, gamma_deg, lat_deg=lat_deg)
        qbar_ic_psf = self["aero/qbar-psf"]
        try:
            self._jsbsim_trim()
        except jsbsim.TrimFailureError:
            raise FlightsimError(f"cannot trim {cond}: {self._trim_reason(qbar_ic_psf)}") from None
        bad = self._unsteady()
        if bad:
            raise FlightsimError(f"cannot trim {cond}: JSBSim's trim ended in an unsteady state ({bad})")
        res = self.state(ktas_nominal=ktas, alt_nominal_ft=alt_ft, gamma_deg=gamma_deg)
        if not allow_afterburner and res.thrust_lbs > 1.001 * res.mil_thrust_lbs > 0:
            raise FlightsimError(
                f"cannot trim {cond}: needs {res.thrust_lbs:.0f} lbf, more than the"
                f" {res.mil_thrust_lbs:.0f} lbf military thrust available there")
        return res

    def _jsbsim_trim(self) -> None:
        self.exec.do_trim(TRIM_FULL)

    # Largest residual accelerations accepted as steady after a trim.
    _STEADY_LIMITS = (("udot-ft_sec2", 0.05), ("vdot-ft_sec2", 0.05), ("wdot-ft_sec2", 0.05),
                      ("pdot-rad_sec2", 0.005), ("qdot-rad_sec2", 0.005), ("rdot-rad_sec2", 0.005))

    def _unsteady(self) -> str:
        """The residual accelerations over their limits, '' when steady."""
        over = [f"{k.split('-')[0]}={v:.3g}" for k, lim in self._STEADY_LIMITS
                if abs(v := self[f"accelerations/{k}"]) > lim]
        return ", ".join(over)

    def _trim_reason(self, qbar_psf: float) -> str:
        """JSBSim's own words, plus the lift coefficient the condition needs."""
        said = self._last_log(2).lstrip(": ")
        weight_lbs = self["inertia/weight-lbs"]
        cl_needed = weight_lbs / (qbar_psf * self["metrics/Sw-sqft"]) if qbar_psf > 0 else math.inf
        if "udot" in said:
            said += " - thrust and drag do not balance within the throttle range"
        return ((said if said else "JSBSim's trim did not converge")
                + f" (level flight there needs CL = {cl_needed:.2f} at qbar {qbar_psf:.0f} psf,"
                  f" weight {weight_lbs:.0f} lbf)")

    def mil_thrust_available_lbs(self) -> float:
        """Military-power thrust of all engines at the current Mach and altitude.

        JSBSim's turbine gives T_mil = T_sls * (f_idle + (1 - f_idle) * f_mil),
        with T_sls the engine file's <milthrust> and f_idle, f_mil its
        IdleThrust and MilThrust tables at this Mach and altitude.
        """
        total = 0.0
        for i, t_sls in enumerate(self._milthrust_sls_lbs):
            base = f"propulsion/engine[{i}]"
            if t_sls <= 0 or not self.has(f"{base}/MilThrust"):
                continue
            f_idle = self[f"{base}/IdleThrust"] if self.has(f"{base}/IdleThrust") else 0.0
            total += t_sls * (f_idle + (1.0 - f_idle) * self[f"{base}/MilThrust"])
        return total

    def thrust_lbs(self) -> float:
        return sum(self[f"propulsion/engine[{i}]/thrust-lbs"] for i in range(self.n_engines))

    def state(self, ktas_nominal: float | None = None, alt_nominal_ft: float | None = None,
              gamma_deg: float | None = None) -> TrimResult:
        """Snapshot of the current flight state as a :class:`TrimResult`."""
        a = self.pilot.read()
        vt_fps = self["velocities/vt-fps"]
        return TrimResult(
            aircraft=self.name,
            ktas=vt_fps / KTS_TO_FPS if ktas_nominal is None else float(ktas_nominal),
            kcas=self["velocities/vc-kts"],
            alt_ft=self["position/h-sl-ft"] if alt_nominal_ft is None else float(alt_nominal_ft),
            gamma_deg=self["flight-path/gamma-deg"] if gamma_deg is None else float(gamma_deg),
            alpha_deg=self["aero/alpha-deg"],
            theta_deg=self["attitude/theta-deg"],
            stab_deg=self["fcs/elevator-pos-deg"],
            pitch_trim_norm=self["fcs/pitch-trim-cmd-norm"],
            throttle_norm=self["fcs/throttle-cmd-norm"],
            thrust_lbs=self.thrust_lbs(),
            mil_thrust_lbs=self.mil_thrust_available_lbs(),
            qbar_psf=float(a[4]),
            mach=self["velocities/mach"],
            ax_fps2=float(a[0]),
            ay_fps2=float(a[1]),
            az_fps2=float(a[2]),
        )


def load(name: str, rate_hz: float = 120.0) -> FDM:
    """Load an aircraft by name (flightsim's own first, then JSBSim's)."""
    return FDM(name, rate_hz)
