"""The out-the-window view: JSBSim's own FlightGear output, and a decoder of its packets.

``--visual fgfs:udpout:HOST:PORT`` gives the receiver's JSBSim an output
directive of type FLIGHTGEAR (``FGOutputFG``): at ``rate_hz`` of simulation time
it sends one FlightGear native-FDM packet (``FGNetFDM``, version 24, network byte
order) by UDP to HOST:PORT, where ``fgfs --fdm=null --native-fdm=socket,in,...``
draws the world around it. JSBSim fills and sends the packet itself, inside its
step: the frame loop does nothing for it. JSBSim opens the socket when the IC
runs, so :func:`attach` comes before the receiver's trim.

The packet (JSBSim 1.3, FlightGear's ``net_fdm.hxx`` version 24; 408 bytes):

    uint32 version, padding; float64 longitude, latitude (rad), altitude (m);
    float32 agl (m), phi, theta, psi, alpha, beta (rad), phidot, thetadot, psidot (rad/s),
            vcas (kt), climb_rate (ft/s), v_north, v_east, v_down, v_body_u, v_body_v, v_body_w (ft/s),
            A_X_pilot, A_Y_pilot, A_Z_pilot (ft/s^2), stall_warning, slip_deg;
    uint32 num_engines, eng_state[4]; float32 rpm, fuel_flow, fuel_px, egt, cht, mp_osi, tit,
            oil_temp, oil_px [4 each]; uint32 num_tanks; float32 fuel_quantity[4];
    uint32 num_wheels, wow[3]; float32 gear_pos, gear_steer, gear_compression [3 each];
    uint32 cur_time; int32 warp; float32 visibility;
    float32 elevator, elevator_trim_tab, left_flap, right_flap, left_aileron, right_aileron,
            rudder, nose_wheel, speedbrake, spoilers

:func:`decode` is ours, for the loopback test and for anyone checking a link.
"""

from __future__ import annotations

import ipaddress
import struct
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from flightsim.errors import FlightsimError

FG_NET_FDM_VERSION = 24
SCHEME = "fgfs:udpout:"
VISUAL_RATE_HZ = 60.0
"""Packets per second of simulation time (FlightGear interpolates nothing: one a display frame)."""

# the packet's fields in order, with their struct codes (">": network byte order)
_ENG, _TANKS, _WHEELS = 4, 4, 3
_FIELDS = (
    ("version", "I"), ("padding", "I"), ("longitude_rad", "d"), ("latitude_rad", "d"), ("altitude_m", "d"),
    ("agl_m", "f"), ("phi_rad", "f"), ("theta_rad", "f"), ("psi_rad", "f"), ("alpha_rad", "f"), ("beta_rad", "f"),
    ("phidot_rps", "f"), ("thetadot_rps", "f"), ("psidot_rps", "f"), ("vcas_kt", "f"), ("climb_rate_fps", "f"),
    ("v_north_fps", "f"), ("v_east_fps", "f"), ("v_down_fps", "f"), ("v_body_u_fps", "f"), ("v_body_v_fps", "f"),
    ("v_body_w_fps", "f"), ("a_x_pilot_fps2", "f"), ("a_y_pilot_fps2", "f"), ("a_z_pilot_fps2", "f"),
    ("stall_warning", "f"), ("slip_deg", "f"), ("num_engines", "I"), ("eng_state", f"{_ENG}I"),
    *((name, f"{_ENG}f") for name in ("rpm", "fuel_flow", "fuel_px", "egt", "cht", "mp_osi", "tit", "oil_temp",
                                      "oil_px")),
    ("num_tanks", "I"), ("fuel_quantity", f"{_TANKS}f"), ("num_wheels", "I"), ("wow", f"{_WHEELS}I"),
    ("gear_pos", f"{_WHEELS}f"), ("gear_steer", f"{_WHEELS}f"), ("gear_compression", f"{_WHEELS}f"),
    ("cur_time", "I"), ("warp", "i"), ("visibility", "f"),
    *((name, "f") for name in ("elevator", "elevator_trim_tab", "left_flap", "right_flap", "left_aileron",
                               "right_aileron", "rudder", "nose_wheel", "speedbrake", "spoilers")),
)
PACKET = struct.Struct(">" + "".join(code for _, code in _FIELDS))
assert PACKET.size == 408, "FGNetFDM version 24 is 408 bytes"


def decode(data: bytes) -> dict[str, float | tuple]:
    """One native-FDM packet as ``{field: value}`` (arrays as tuples); a packet of another size or
    version is a FlightsimError."""
    if len(data) != PACKET.size:
        raise FlightsimError(f"FlightGear packet: {len(data)} bytes, version {FG_NET_FDM_VERSION} has {PACKET.size}")
    flat = PACKET.unpack(data)
    out: dict[str, float | tuple] = {}
    i = 0
    for name, code in _FIELDS:
        n = int(code[:-1]) if len(code) > 1 else 1
        out[name] = flat[i] if n == 1 else flat[i:i + n]
        i += n
    if out["version"] != FG_NET_FDM_VERSION:
        raise FlightsimError(f"FlightGear packet: version {out['version']}, expected {FG_NET_FDM_VERSION}")
    return out


@dataclass(frozen=True)
class VisualTarget:
    host: str
    port: int


def parse_url(url: str, where: str = "--visual") -> VisualTarget:
    """``fgfs:udpout:HOST:PORT`` -> the target; anything else is a one-line FlightsimError."""
    if not url.startswith(SCHEME):
        raise FlightsimError(f"{where} {url}: expected {SCHEME}HOST:PORT (FlightGear's native FDM over UDP)")
    host, sep, port = url[len(SCHEME):].rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise FlightsimError(f"{where} {url}: expected {SCHEME}HOST:PORT with a port from 1 to 65535")
    if host != "localhost":
        try:
            ipaddress.IPv4Address(host)
        except ValueError:
            raise FlightsimError(f"{where} {url}: HOST must be an IPv4 address or localhost "
                                 "(JSBSim's socket resolves no other name)") from None
    return VisualTarget(host, int(port))


def output_xml(target: VisualTarget, rate_hz: float = VISUAL_RATE_HZ) -> str:
    """JSBSim's output directive sending the native FDM to ``target``."""
    return (f'<?xml version="1.0"?>\n<output name={quoteattr(target.host)} type="FLIGHTGEAR" '
            f'port="{target.port}" protocol="UDP" rate="{rate_hz:g}"/>\n')


def attach(fdm, target: VisualTarget, folder: Path, rate_hz: float = VISUAL_RATE_HZ) -> None:
    """Give ``fdm`` (a :class:`flightsim.aero.fdm.FDM`, before its trim) the FlightGear output; the
    directive is written into ``folder`` (JSBSim reads it from a file)."""
    path = Path(folder) / "flightgear-output.xml"
    path.write_text(output_xml(target, rate_hz), encoding="utf-8")
    if not fdm.exec.set_output_directive(str(path)):
        raise FlightsimError(f"--visual {SCHEME}{target.host}:{target.port}: JSBSim refused its output directive")
    fdm.exec.enable_output()        # FDM() disables JSBSim's file outputs; this one is wanted


# ---------------------------------------------------------------- the tanker, as FlightGear sees it

TANKER_PROTOCOL = "flightsim-tanker"
"""FlightGear's generic protocol file (``flightsim/data/flightsim-tanker.xml``, copied into
$FG_ROOT/Protocol/) that reads :data:`TANKER_PACKET` into ``/flightsim/tanker/*``; a model placed
with ``/models/model[n]/*-prop`` pointing there draws the tanker."""
TANKER_PROPS = ("latitude-deg", "longitude-deg", "altitude-ft", "heading-deg", "pitch-deg", "roll-deg")
TANKER_PACKET = struct.Struct(">6d")
"""The tanker's packet: six float64 in network byte order, the fields of ``TANKER_PROPS``."""
TANKER_PORT_OFFSET = 1
"""The tanker goes to the --visual port + 1."""


class TankerFeed:
    """Sends FlightGear the tanker where the frame's geometry has it, once a frame.

    The tanker's recorded state is that of its last step (it steps at ``rates.tanker_hz``), so
    its position is taken as the kernel's formation geometry has it at the receiver's time:
    with the formation errors d (north, east, down ft) and offset o = (-aft, right, below),

        tanker = receiver - d - o   (local ft),   lat = lat_r - (d_n + o_n)/R_M,
        lon = lon_r - (d_e + o_e)/(R_N cos lat0),   alt = alt_r + d_d + o_d

    and its attitude from its last step. ``send(rows, i)`` packs row ``i`` into one preallocated
    buffer and sends it (no allocation beyond the row's scalars)."""

    def __init__(self, target: VisualTarget, frame, aft_ft: float, right_ft: float, below_ft: float) -> None:
        import math
        import socket

        from flightsim.fly import _rows as R

        self.addr = (target.host, target.port + TANKER_PORT_OFFSET)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.buf = bytearray(TANKER_PACKET.size)
        self._pack = TANKER_PACKET.pack_into
        deg = math.degrees(1.0)
        self._dlat_deg_per_ft = deg / frame.r_m_ft
        self._dlon_deg_per_ft = deg / frame.r_n_cos_ft
        self._off = (-aft_ft, right_ft, below_ft)
        self._slots = (R.AC_LAT_DEG, R.AC_LON_DEG, R.AC_ALT_FT, R.FE_DX_FT, R.FE_DY_FT, R.FE_DZ_FT, R.TK_PSI_DEG,
                       R.TK_THETA_DEG, R.TK_PHI_DEG)

    def geodetic(self, row) -> tuple[float, ...]:
        """(lat deg, lon deg, alt ft, heading, pitch, roll deg) of the tanker in recorded row ``row``."""
        lat, lon, alt, dx, dy, dz, psi, theta, phi = (float(row[s]) for s in self._slots)
        on, oe, od = self._off
        return (lat - (dx + on) * self._dlat_deg_per_ft, lon - (dy + oe) * self._dlon_deg_per_ft, alt + dz + od,
                psi, theta, phi)

    # as Flight.run's hands hook when no person flies: the last frame's row, once a frame
    def start(self, hand, rows) -> None:
        self.rows = rows

    def __call__(self, k: int, j: int) -> None:
        if k:
            self.send(self.rows, j - 1 if j else len(self.rows) - 1)

    def send(self, rows, i: int) -> None:
        self._pack(self.buf, 0, *self.geodetic(rows[i]))
        try:
            self.sock.sendto(self.buf, self.addr)
        except OSError:
            pass              # FlightGear not (yet) listening: the flight goes on

    def close(self) -> None:
        self.sock.close()


MODEL_PROPS = (("latitude-deg-prop", "latitude-deg"), ("longitude-deg-prop", "longitude-deg"),
               ("elevation-ft-prop", "altitude-ft"), ("heading-deg-prop", "heading-deg"),
               ("pitch-deg-prop", "pitch-deg"), ("roll-deg-prop", "roll-deg"))
"""FlightGear's model placement (``/models/model[n]``) read from the protocol's properties."""
TANKER_MODEL = "AI/Aircraft/KC135/KC135.xml"
"""A tanker model of FlightGear's data (FlightGear has no MD-11 tanker; the KC-135 of its refuelling scenarios)."""


def fgfs_command(target: VisualTarget, tanker_model: str = TANKER_MODEL, slot: int = 90) -> str:
    """The FlightGear command line that shows the flight of ``--visual fgfs:udpout:HOST:PORT``."""
    m = f"/models/model[{slot}]"
    props = " ".join(f"--prop:{m}/{key}=/flightsim/tanker/{prop}" for key, prop in MODEL_PROPS)
    return (f"fgfs --fdm=null --native-fdm=socket,in,60,,{target.port},udp "
            f"--generic=socket,in,60,,{target.port + TANKER_PORT_OFFSET},udp,{TANKER_PROTOCOL} "
            f"--prop:{m}/path={tanker_model} {props} --aircraft=ufo --in-air --timeofday=noon")
