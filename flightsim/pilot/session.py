"""``flightsim fly --pilot stick|keys --visual ...``: checks the options, opens the device before the
flight is built (a missing controller fails at once), and gives ``Flight`` its hooks."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from flightsim.errors import FlightsimError

PILOTS = ("scripted", "stick", "keys")


class PilotSession:
    """The person's device and window, and the receiver's FlightGear output, for one flight."""

    def __init__(self, pilot: str, stick_config: Path | None, director: bool | None, visual: str | None) -> None:
        if pilot not in PILOTS:
            raise FlightsimError(f"--pilot: unknown pilot {pilot!r} (choose from {', '.join(PILOTS)})")
        if pilot == "keys" and director is False:
            raise FlightsimError("--pilot keys: the keys are read from the director window; drop --no-director")
        if stick_config is not None and pilot != "stick":
            raise FlightsimError("--stick-config: sets up --pilot stick; give --pilot stick too")
        self.pilot = pilot
        self.human = pilot != "scripted"
        self.want_director = self.human if director is None else director
        self.target = None
        if visual is not None:
            from flightsim.aero.visual import parse_url

            self.target = parse_url(visual)
        self.hands = None
        self._joystick = None
        if self.human or self.want_director:
            from flightsim.pilot.devices import load_stick_config, open_joystick, pygame_module

            self.cfg = load_stick_config(stick_config)
            pg = pygame_module()
            pg.display.init()               # SDL's events (no audio: pygame.init() would open a sound device)
            if pilot == "stick":
                self.instance_id, self.device_name, self._joystick = open_joystick(self.cfg.device)

    @property
    def realtime(self) -> bool:
        """A person flies at the wall clock's pace."""
        return self.human

    def visual(self, fdm) -> None:
        """``Flight``'s hook on the receiver's JSBSim before its trim: the FlightGear output."""
        if self.target is None:
            return
        from flightsim.aero.visual import attach

        with tempfile.TemporaryDirectory(prefix="flightsim-visual-") as folder:
            attach(fdm, self.target, Path(folder))

    def make_hands(self, flight):
        """The ``hands`` hook of ``Flight.run``: the person's device and window, the tanker to FlightGear
        (None for the scripted pilot with neither)."""
        fm = flight.sc.formation
        feed = None
        if self.target is not None:
            from flightsim.aero.visual import TankerFeed, fgfs_command

            feed = TankerFeed(self.target, flight.frame, fm.aft_ft, fm.right_ft, fm.below_ft)
            print(f"flightsim: FlightGear (flightsim/data/flightsim-tanker.xml in $FG_ROOT/Protocol): "
                  f"{fgfs_command(self.target)}", file=sys.stderr, flush=True)
        if not (self.human or self.want_director):
            self.hands = feed                   # the scripted pilot, seen in FlightGear only (or not at all)
            return feed
        from flightsim.pilot.devices import Keys, Stick, Watch
        from flightsim.pilot.director import Director

        director = None
        if self.want_director:
            director = Director(fm.aft_ft, fm.right_ft, fm.below_ft, flight.dt_s)
            director.open(f"flightsim: {flight.sc.name}, {self.pilot} pilot")
        trim = flight.rx_trim.throttle_norm
        if self.pilot == "stick":
            self.hands = Stick(self.cfg, trim, flight.dt_s, self.instance_id, director, self.device_name)
        elif self.pilot == "keys":
            self.hands = Keys(self.cfg, trim, flight.dt_s, director, "keyboard")
        else:
            self.hands = Watch(self.cfg, trim, flight.dt_s, director)
        self.hands.feed = feed
        return self.hands

    def report(self) -> dict | None:
        return self.hands.report() if self.human and self.hands is not None else None

    def close(self) -> None:
        if self.hands is not None:
            self.hands.close()
        if self.human or self.want_director:
            import pygame

            pygame.quit()
