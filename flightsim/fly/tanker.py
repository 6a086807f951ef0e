"""The tanker: a JSBSim heavy transport (the MD-11, a KC-10 relative) flown
straight and level by its own autopilot.

The autopilot is three classical loops at the tanker's own frame rate (the
MD-11's FCS passes the pilot's commands straight to the surfaces, so there is
nothing to disengage):

    altitude hold   theta_cmd = theta_trim + K_h (h_ref - h) - K_hd hdot,  |theta_cmd - theta_trim| <= 3 deg
                    elevator  = e_trim - K_th (theta_cmd - theta) + K_q q      (norm, aft negative)
    track hold      phi_cmd   = K_psi (psi_ref - psi),  |phi_cmd| <= 5 deg
                    aileron   = K_phi (phi_cmd - phi) - K_p p
    autothrottle    throttle  = t_trim + K_v (V_ref - V) + K_vi integral(V_ref - V) dt

Gains are set for the MD-11 at the thesis's two conditions (the bandwidths are
well below its short period: altitude ~0.2 rad/s, speed ~0.1 rad/s), so in
light turbulence the tanker holds its altitude within a few feet, as a
refuelling tanker on autopilot does. Its position defines the formation point.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import struct
import weakref

from cueing.constants import D2R
from flightsim import interrupts
from flightsim.fly import processes
from flightsim.errors import FlightsimError
from flightsim.aero.fdm import FDM, KTS_TO_FPS

THETA_AUTH_DEG = 3.0
PHI_AUTH_DEG = 5.0


class Tanker:
    """The tanker aircraft and its autopilot; ``step()`` advances one tanker frame."""

    K_H, K_HD = 0.02, 0.08          # deg per ft, deg per ft/s
    K_TH, K_Q = 0.05, 0.3           # elevator norm per deg, per rad/s
    K_PSI = 1.0                     # deg bank per deg heading error
    K_PHI, K_P = 0.02, 0.2          # aileron norm per deg, per rad/s
    K_V, K_VI = 0.01, 0.002         # throttle per ft/s, per ft

    def __init__(self, aircraft: str, ktas: float, alt_ft: float, heading_deg: float, lat_deg: float,
                 lon_deg: float, rate_hz: float) -> None:
        self.fdm = f = FDM(aircraft, rate_hz)
        try:
            trim = f.trim(ktas, alt_ft, lat_deg=lat_deg)
        except FlightsimError as exc:
            raise FlightsimError(f"tanker: {exc}") from None
        if heading_deg:
            # JSBSim's trim flies north; re-run the IC on the wanted heading with the trimmed controls
            f.set_ic(ktas, alt_ft, heading_deg=heading_deg, lat_deg=lat_deg, lon_deg=lon_deg)
            f.exec["ic/alpha-deg"] = trim.alpha_deg
            f.exec.run_ic()
        self.trim = trim
        self.h_ref_ft = alt_ft
        self.v_ref_fps = ktas * KTS_TO_FPS
        self.psi_ref_rad = heading_deg * D2R
        self.theta_trim_deg = trim.theta_deg
        self.elev_trim = f["fcs/elevator-cmd-norm"]
        self.thr_trim = trim.throttle_norm
        self.n_engines = f.n_engines
        self.dt_s = f.dt_s
        self.step = self._autopilot()

    def _autopilot(self):
        """``step()``: the autopilot's commands for this frame, then one JSBSim step (its gains,
        nodes and integrator held as locals: it runs every tanker frame)."""
        node = self.fdm.node
        h, hdot, theta, q, phi, p, psi, vt = (node(n).get_double_value for n in (
            "position/h-sl-ft", "velocities/h-dot-fps", "attitude/theta-deg", "velocities/q-rad_sec",
            "attitude/phi-deg", "velocities/p-rad_sec", "attitude/psi-rad", "velocities/vt-fps"))
        elev = node("fcs/elevator-cmd-norm").set_double_value
        ail = node("fcs/aileron-cmd-norm").set_double_value
        thr_set = [node(f"fcs/throttle-cmd-norm[{i}]").set_double_value for i in range(self.n_engines)]
        run, fdm = self.fdm.exec.run, self.fdm
        h_ref, v_ref, psi_ref, dt = self.h_ref_ft, self.v_ref_fps, self.psi_ref_rad, self.dt_s
        theta_trim, elev_trim, thr_trim = self.theta_trim_deg, self.elev_trim, self.thr_trim
        k_h, k_hd, k_th, k_q, k_psi, k_phi, k_p, k_v, k_vi = (self.K_H, self.K_HD, self.K_TH, self.K_Q, self.K_PSI,
                                                            self.K_PHI, self.K_P, self.K_V, self.K_VI)
        vi = 0.0
        two_pi = 2.0 * math.pi

        def step() -> None:
            nonlocal vi
            th_cmd = theta_trim + max(-THETA_AUTH_DEG, min(THETA_AUTH_DEG, k_h * (h_ref - h()) - k_hd * hdot()))
            elev(max(-1.0, min(1.0, elev_trim - k_th * (th_cmd - theta()) + k_q * q())))
            dpsi = math.remainder(psi_ref - psi(), two_pi) / D2R
            phi_cmd = max(-PHI_AUTH_DEG, min(PHI_AUTH_DEG, k_psi * dpsi))
            ail(max(-1.0, min(1.0, k_phi * (phi_cmd - phi()) - k_p * p())))
            dv = v_ref - vt()
            vi += dv * dt
            thr = max(0.0, min(1.0, thr_trim + k_v * dv + k_vi * vi))
            for set_thr in thr_set:
                set_thr(thr)
            if not run():
                raise FlightsimError(f"tanker: JSBSim stopped at t={fdm.t_s:.3f} s")

        return step


class TankerStopped(FlightsimError):
    """The tanker's JSBSim stopped: the flight ends at that step."""


class TankerAhead:
    """The tanker flown ahead of the flight in a process of its own: ``first`` holds the
    ``reads`` as built (before any step); ``rows(n_steps)`` starts it and yields, for each of
    its steps, the ``reads`` after it (a float64 memoryview, valid until the next).

    Nothing flows from the receiver to the tanker (its autopilot holds its own references), so
    it need not wait for the receiver's frames: the process, forked with the tanker trimmed
    (when the flight is built, so the flight does not wait for the fork), steps it as fast as
    it can once the flight starts and sends the rows down a pipe, ``CHUNK`` at a time, while
    the flight takes row i when its clock reaches the tanker's step i. On a machine with a
    second core this takes the tanker off the flight's core. The pipe holds at most
    ``PIPE_BYTES`` (the tanker then waits for the flight), so memory does not grow with the
    flight. JSBSim's random numbers (the turbulence) are each aircraft's own, so the rows are
    bit for bit those of the tanker stepped in the flight's process.

    Should the tanker's JSBSim stop, the rows end with :class:`TankerStopped` at the step
    where it stopped. The process ignores SIGINT and SIGTERM (the terminal's Ctrl-C reaches
    both: the flight ends it) and exits when the flight's end of its pipes closes, should the
    flight's process die. :meth:`close` (or the object's collection) kills it: it holds no
    file. It is reaped by the next ``TankerAhead`` (the flight's end does not wait for its
    memory to be freed); any left at exit, by the system."""

    CHUNK = 64
    PIPE_BYTES = 1 << 20

    def __init__(self, tanker: Tanker, reads: tuple[str, ...]) -> None:
        _reap()
        self.n_reads = len(reads)
        gets = [tanker.fdm.node(p).get_double_value for p in reads]
        self.first = [get() for get in gets]
        fds: list[int] = []
        try:
            with interrupts.masked() as held:   # until the child ignores them
                fds += os.pipe()                # the flight's start: the steps to fly
                fds += os.pipe()                # the rows
                go_r, go_w, r, w = fds
                processes.widen_pipe(w, self.PIPE_BYTES)
                pid = os.fork()
                if pid == 0:                    # the tanker's process; never returns
                    code = 1
                    try:
                        os.close(r)
                        os.close(go_w)
                        code = _fly_ahead(tanker.step, gets, go_r, w, self.CHUNK, held)
                    finally:
                        os._exit(code)
        except OSError as exc:              # no more processes or files for this user
            for fd in fds:
                os.close(fd)
            raise FlightsimError(f"tanker: cannot start its process ({exc.strerror or exc})") from None
        os.close(w)
        os.close(go_r)
        self.pid, self._fd, self._go = pid, r, go_w
        self.close = weakref.finalize(self, _end, pid, r, go_w)

    def rows(self, n_steps: int):
        """Start the tanker for ``n_steps`` steps; their rows."""
        if not self.close.alive:
            raise FlightsimError("this flight has flown: build another to fly again")
        _write(self._go, _COUNT.pack(n_steps))
        return self._rows(n_steps)

    def _rows(self, n_steps: int):
        fd, nr = self._fd, self.n_reads
        buf = bytearray(_COUNT.size + self.CHUNK * nr * 8)
        mv = memoryview(buf)
        rows = mv[_COUNT.size:].cast("d")
        while n_steps:
            _read_into(fd, mv[:_COUNT.size])
            (m,) = _COUNT.unpack_from(buf)
            if m < 0:
                msg = bytearray(-m)
                _read_into(fd, memoryview(msg))
                raise TankerStopped(msg.decode())
            _read_into(fd, mv[_COUNT.size:_COUNT.size + 8 * nr * m])
            n_steps -= m
            for i in range(0, m * nr, nr):
                yield rows[i:i + nr]


class TankerInline:
    """:class:`TankerAhead`'s interface with the tanker stepped in the flight's own process, row by
    row as the flight asks (a system without ``os.fork``, or ``FLIGHTSIM_SINGLE_PROCESS=1``): the
    same rows, bit for bit."""

    pid = None

    def __init__(self, tanker: Tanker, reads: tuple[str, ...]) -> None:
        self._step = tanker.step
        self._gets = [tanker.fdm.node(p).get_double_value for p in reads]
        self.first = [get() for get in self._gets]
        self._flown = False

    def rows(self, n_steps: int):
        """The rows of the next ``n_steps`` steps of the tanker, each stepped as its row is asked for."""
        if self._flown:
            raise FlightsimError("this flight has flown: build another to fly again")
        self._flown = True
        return self._rows(n_steps)

    def _rows(self, n_steps: int):
        row = memoryview(bytearray(8 * len(self._gets))).cast("d")
        for _ in range(n_steps):
            try:
                self._step()
            except FlightsimError as exc:
                raise TankerStopped(str(exc)) from None
            for i, get in enumerate(self._gets):
                row[i] = get()
            yield row

    def close(self) -> None:
        pass


def ahead(tanker: Tanker, reads: tuple[str, ...]) -> TankerAhead | TankerInline:
    """The tanker flown ahead in its own process where the system forks (:mod:`flightsim.fly.processes`), else inline."""
    return TankerAhead(tanker, reads) if processes.separate() else TankerInline(tanker, reads)


_COUNT = struct.Struct("<q")
"""A message down a tanker pipe: the steps to fly; the rows that follow, or minus the bytes of an error."""
_UNREAPED: list[int] = []
"""Tanker processes ended and not yet reaped."""


def _end(pid: int, *fds: int) -> None:
    for fd in fds:
        os.close(fd)
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)        # not reaped yet (unless by a blind os.wait), so the pid is its own
    _UNREAPED.append(pid)


def _reap() -> None:
    for pid in _UNREAPED[:]:
        with contextlib.suppress(ChildProcessError):    # else reaped by someone else
            if not os.waitpid(pid, os.WNOHANG)[0]:
                continue
        _UNREAPED.remove(pid)


def _read_into(fd: int, mv: memoryview) -> None:
    while mv:
        got = os.readv(fd, [mv])
        if not got:
            raise FlightsimError("tanker: its process ended unexpectedly")
        mv = mv[got:]


def _fly_ahead(step, gets, go_fd: int, fd: int, chunk: int, mask) -> int:
    """The tanker's process: wait for the flight's start, fly the steps it asks for and send their
    rows ``chunk`` at a time; its exit status."""
    interrupts.ignore(mask)
    lo, hi = sorted((go_fd, fd))            # the flight's other files (a recording's pipes) are not its
    os.closerange(3, lo)
    os.closerange(lo + 1, hi)
    os.closerange(hi + 1, os.sysconf("SC_OPEN_MAX"))
    head = os.read(go_fd, _COUNT.size)
    if len(head) < _COUNT.size:
        return 0                            # the flight was never flown
    (n_steps,) = _COUNT.unpack(head)
    pack = struct.Struct(f"<{len(gets)}d").pack_into
    size = 8 * len(gets)
    buf = bytearray(_COUNT.size + chunk * size)
    done = 0
    try:
        while done < n_steps:
            m = min(chunk, n_steps - done)
            at = _COUNT.size
            for i in range(m):
                try:
                    step()
                except FlightsimError as exc:
                    _COUNT.pack_into(buf, 0, i)
                    _write(fd, memoryview(buf)[:at])
                    msg = str(exc).encode()
                    _write(fd, _COUNT.pack(-len(msg)) + msg)
                    return 0
                pack(buf, at, *[get() for get in gets])
                at += size
            _COUNT.pack_into(buf, 0, m)
            _write(fd, memoryview(buf)[:at])
            done += m
    except BrokenPipeError:
        pass                                # the flight ended first
    return 0


def _write(fd: int, data) -> None:
    data = memoryview(data)
    while data:
        data = data[os.write(fd, data):]
