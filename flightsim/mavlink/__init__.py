"""MAVLink (pymavlink): flight logs in, telemetry out, a motion base across the network.

- :mod:`flightsim.mavlink.logimport`: a ``.tlog`` or ArduPilot dataflash ``.bin``
  into the frame table the replay reads (``flightsim import``).
- :mod:`flightsim.mavlink.telemetry`: the flight as a MAVLink vehicle plus a
  motion-base component, for a ground station (``flightsim fly --mavlink``).
- :mod:`flightsim.mavlink.platform`: a plant model behind a MAVLink link,
  emulating a base's controller (``flightsim platform``), and the client
  adapter the frame loop steps in place of the in-process plant
  (``flightsim fly --platform``).
- :mod:`flightsim.mavlink.link`: that link's UDP socket and parser, MAVLink 2
  signing (pymavlink's), key files, refusals counted by kind.
- :mod:`flightsim.mavlink.proxy`: a seeded lossy UDP proxy on loopback, for
  tests and benches.

pymavlink is the project's chosen MAVLink library (a well-kept implementation of
the common dialect's wire format, CRCs, log readers); it loads only inside
these modules, which only the commands that need them import. It is an extra,
not a main dependency: it installs 93 MB (every dialect, generated) and pulls
lxml, for three commands a first flight does not use.
"""

from cueing.constants import M_PER_FT  # noqa: F401  (MAVLink speaks SI; re-exported)
from flightsim.errors import FlightsimError

G0_MPS2 = 9.80665            # standard gravity, m/s^2 (MAVLink's mG)
MPS_PER_KT = 1852.0 / 3600.0
INSTALL_HINT = "pip install 'flightsim[mavlink]' (from a clone of flightsim: pip install -e '.[mavlink]')"


def require_pymavlink(what: str) -> None:
    """A one-line error naming the extra when pymavlink is not installed."""
    try:
        import pymavlink  # noqa: F401
    except ImportError:
        raise FlightsimError(f"{what} needs pymavlink: {INSTALL_HINT}") from None
