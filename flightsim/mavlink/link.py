"""The motion base's UDP link: one socket, a MAVLink 2 parser, the library's signing, refusals by kind.

Signing is MAVLink 2's (pymavlink's ``MAVLink.signing``): every message sent
carries a link id, a 48-bit timestamp (10 us since 2015-01-01, one more each
message) and the first 6 bytes of SHA-256(key + message). A signed parser
accepts a message only if its signature is the key's and its timestamp is
later than the last accepted one of its stream (link id, system, component),
and a stream it has not seen only if its timestamp is at most a minute behind
its own clock. Refusals are counted by kind (:data:`REFUSAL_KINDS`):

- ``unsigned``: no signature (a MAVLink 1 packet too) while a key is set;
- ``bad_signature``: a signature that is not the key's;
- ``replayed``: a timestamp not later than its stream's last, or a new
  stream's more than a minute old, or one not later than the side's floor
  (a captured packet sent again; its signature is not looked at);
- ``not_owner``, ``wrong_target``, ``bad_value``: the base's own refusals
  (another client's message, a target that is not the base, a value outside
  its range), counted here so one table holds them all;
- ``corrupt``: bytes that are not a whole message (a bad CRC, a cut packet).

pymavlink records a stream's timestamp before it compares the signature, so a
forged packet with a genuine stream's ids and a far-future timestamp would
have that stream's next packets refused as replays. :meth:`Link._check` puts
the stream's timestamp back when the signature fails, and when a well-signed
packet comes from an address :attr:`Link.accept_from` refuses (a second client
with the key and the same ids would otherwise move the owner's stream clock
past the owner's own); the hash and the timestamp rule stay the library's.

Timestamps never go back for a key, across restarts too (MAVLink's signing
guidance: the timestamp is kept in persistent storage and a system starts from
the greater of it and its clock). Each side keeps a :class:`FloorFile` beside
the key (:func:`floor_path`) holding its *floor*: a timestamp not below any it
has accepted or sent with the key. At start a side refuses every packet whose
timestamp is not later than ``max(floor, start clock - START_SKEW_S)`` and
signs from ``max(floor + 1, clock)``: a packet captured before a restart is
refused as ``replayed`` however soon the restart comes (pymavlink alone takes
a stream it has not seen if its timestamp is less than a minute old). The
floor is written exactly at the end of a session and on close, and while a
session is live as a reservation ``timestamp + FLOOR_LEAD_S`` renewed once
the timestamp comes within half the lead of it, so a process killed between
two writes still leaves a floor above everything it accepted or sent. The
periodic writes run on a thread (an fsync'd write and rename cost about 12 ms,
most of a frame). A restart after a kill therefore refuses its client for up
to ``FLOOR_LEAD_S``.

The server side (``udpin``) binds and answers its current peer only (pymavlink's
``udpin`` answers every address that ever sent it a datagram); the client side
(``udpout``) connects its socket, so the kernel drops datagrams from any other
address.
"""

from __future__ import annotations

import ipaddress
import os
import select
import socket
import stat
import threading
import time

from pymavlink.dialects.v20 import common as mavlink

from flightsim.errors import FlightsimError

KEY_BYTES = 32
MAVLINK_EPOCH_UNIX_S = 1420070400           # 2015-01-01T00:00:00Z, the signing timestamp's origin
SIGNING_TICKS_PER_S = 100_000               # the signing timestamp counts 10 us
NEW_STREAM_MAX_AGE_TICKS = 6000 * 1000      # pymavlink's: a new stream's timestamp may lag the clock 1 min
START_SKEW_S = 1.0                          # at start, packets signed before the clock minus this are refused
FLOOR_LEAD_S = 5.0                          # a live session's floor is reserved this far ahead of its timestamp
START_SKEW_TICKS = int(START_SKEW_S * SIGNING_TICKS_PER_S)
FLOOR_LEAD_TICKS = int(FLOOR_LEAD_S * SIGNING_TICKS_PER_S)
MAX_STAMP = (1 << 48) - 1                   # the signing timestamp has 48 bits
REFUSAL_KINDS = ("unsigned", "bad_signature", "replayed", "not_owner", "wrong_target", "bad_value", "corrupt")
UDP_MAX_BYTES = 65535


def signing_clock() -> int:
    """Now as a MAVLink signing timestamp (10 us ticks since 2015-01-01)."""
    return int((time.time() - MAVLINK_EPOCH_UNIX_S) * SIGNING_TICKS_PER_S)


def new_key(path: str) -> None:
    """A fresh 32-byte secret in ``path`` (64 hex digits and a newline), created with mode 0600;
    an existing file is not overwritten."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise FlightsimError(f"--new-key {path}: exists (a key is not overwritten; remove it first)") from None
    except OSError as exc:
        raise FlightsimError(f"--new-key {path}: cannot create: {exc.strerror or exc}") from None
    with os.fdopen(fd, "w") as f:
        os.fchmod(f.fileno(), 0o600)          # whatever the umask
        f.write(os.urandom(KEY_BYTES).hex() + "\n")


def read_key(path: str, what: str = "--key-file") -> bytes:
    """The 32-byte secret of a key file; a file others may read or write is refused (as ssh does)."""
    try:
        st = os.stat(path)
        with open(path) as f:
            text = f.read(4 * KEY_BYTES)
    except OSError as exc:
        raise FlightsimError(f"{what} {path}: cannot read: {exc.strerror or exc}") from None
    _check_private(path, st, what, "key file")
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise FlightsimError(f"{what} {path}: not a key (want {2 * KEY_BYTES} hex digits, as "
                             f"'flightsim platform --new-key' writes)")
    return key


def _check_private(path: str, st, what: str, kind: str) -> None:
    if not stat.S_ISREG(st.st_mode):
        raise FlightsimError(f"{what} {path}: is not a file")
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        raise FlightsimError(f"{what} {path}: others may read it (mode {mode:04o}); a {kind} must be 0600: "
                             f"chmod 600 {path}")


def floor_path(key_path: str, side: str) -> str:
    """The floor file of ``side`` (``"base"`` or ``"client"``) for the key at ``key_path``: beside it."""
    return f"{key_path}.{side}-floor"


class FloorFile:
    """A side's signing floor for one key: one decimal timestamp and a newline, mode 0600.

    :attr:`value` is what the file held when opened (``None``: there was none,
    a new key, and the start clock is the floor). A file that group or others
    may read or write, or that does not hold one timestamp, is a one-line error.
    :meth:`write` replaces it atomically (a temporary file fsync'd, renamed over
    it, the folder fsync'd); :meth:`put` does the same on a thread, the latest
    value put winning; a failed write there is kept in :attr:`error`.
    """

    def __init__(self, path: str, what: str = "--key-file"):
        self.path, self.what = path, what
        self.error = None
        self._want = None
        self._wake = threading.Event()
        self._thread = None
        self._done = False
        try:
            st = os.stat(path)
        except FileNotFoundError:
            self.value = None
            return
        except OSError as exc:
            raise FlightsimError(f"{what}: floor file {path}: cannot read: {exc.strerror or exc}") from None
        _check_private(path, st, f"{what}: floor file", "floor file")
        try:
            with open(path) as f:
                text = f.read(64).strip()
        except OSError as exc:
            raise FlightsimError(f"{what}: floor file {path}: cannot read: {exc.strerror or exc}") from None
        if not (text.isdigit() and int(text) <= MAX_STAMP):
            raise FlightsimError(f"{what}: floor file {path}: not a signing timestamp (want one decimal number, "
                                 f"as flightsim writes it); it keeps replayed packets out across restarts: remove "
                                 f"it to start from the clock")
        self.value = int(text)

    def write(self, stamp: int) -> None:
        """Replace the file with ``stamp``, durably; a failure is a one-line error."""
        tmp = self.path + ".tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
            try:
                os.fchmod(fd, 0o600)          # whatever the umask, or a temporary file left by others
                os.write(fd, b"%d\n" % stamp)
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, self.path)
            dfd = os.open(os.path.dirname(os.path.abspath(self.path)), os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        except OSError as exc:
            raise FlightsimError(f"{self.what}: floor file {self.path}: cannot write: {exc.strerror or exc}") from None

    def put(self, stamp: int) -> None:
        """:meth:`write` ``stamp`` on the writer thread (no wait)."""
        self._want = stamp
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="signing-floor", daemon=True)
            self._thread.start()
        self._wake.set()

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            if self._done:
                return
            try:
                self.write(self._want)
            except FlightsimError as exc:
                self.error = str(exc)

    def close(self, stamp: int) -> None:
        """Stop the writer thread, then :meth:`write` ``stamp``; a failure goes to :attr:`error`."""
        if self._thread is not None:
            self._done = True
            self._wake.set()
            self._thread.join()
            self._thread = None
        try:
            self.write(stamp)
        except FlightsimError as exc:
            self.error = str(exc)


def url_parts(url: str) -> tuple[str, str, int]:
    """``kind:HOST:PORT`` -> (kind, host, port); :func:`flightsim.mavlink.platform.check_url` has checked it."""
    kind, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    return kind, host, int(port)


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine's loopback."""
    try:
        return ipaddress.ip_address(socket.gethostbyname(host)).is_loopback
    except (OSError, ValueError):
        return False


class Link:
    """A UDP socket with a MAVLink 2 parser for one component, signed when ``key`` is given.

    ``udpin:HOST:PORT`` binds (a server: :attr:`peer` is where it sends, set by
    its owner); ``udpout:HOST:PORT`` connects. :meth:`recv` hands back the
    accepted messages of one datagram with the sender's address; what it
    refuses goes to :attr:`refused`.
    """

    def __init__(self, url: str, system: int, component: int, key: bytes | None = None, link_id: int = 0,
                 floor: FloorFile | None = None):
        kind, host, port = url_parts(url)
        self.url = url
        self.server = kind == "udpin"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if self.server:
                self.sock.bind((host, port))
            else:
                self.sock.connect((socket.gethostbyname(host), port))
        except OSError as exc:
            self.sock.close()
            raise FlightsimError(f"{url}: cannot open the MAVLink link ({exc.strerror or exc})") from None
        self.sock.setblocking(False)
        self.peer = None
        self._parser(system, component, key, link_id, floor)

    def _parser(self, system: int, component: int, key: bytes | None, link_id: int, floor: FloorFile | None) -> None:
        """The MAVLink parser writing to this link, signed with ``key``; the refusal counts."""
        self.accept_from = None              # callable(address) -> bool: whose good packets advance a stream
        self._addr = None
        self.refused = dict.fromkeys(REFUSAL_KINDS, 0)
        self.mav = mavlink.MAVLink(self, srcSystem=system, srcComponent=component)
        self.mav.robust_parsing = True       # a refused or broken packet is a BAD_DATA message, not an exception
        self.signed = key is not None
        self.floor_file = floor if key is not None else None
        self._reserved = 0                   # the floor last written or put: renewed once the timestamp nears it
        self._verdict = None
        if key is not None:
            sg = self.mav.signing
            sg.secret_key = key
            sg.link_id = link_id
            start = signing_clock()
            kept = floor.value if floor is not None and floor.value is not None else 0
            self.floor = max(kept, start - START_SKEW_TICKS)     # refused: every timestamp not later than this
            self.floor_ahead_s = (kept - start) / SIGNING_TICKS_PER_S
            sg.timestamp = max(self.floor + 1, start)
            sg.sign_outgoing = True
            self._library_check = self.mav.check_signature
            self.mav.check_signature = self._check    # decode() looks it up on the instance

    def _check(self, msgbuf, src_system: int, src_component: int) -> bool:
        """pymavlink's signature check, its refusals sorted, the stream's clock kept from forgeries."""
        streams = self.mav.signing.stream_timestamps
        stream = (msgbuf[-13], src_system, src_component)
        stamp = int.from_bytes(msgbuf[-12:-6], "little")
        if stamp <= self.floor:              # signed before this process started, or before its last one ended
            self._verdict = "replayed"
            return False
        last = streams.get(stream)
        stale = stamp <= last if last is not None else stamp + NEW_STREAM_MAX_AGE_TICKS < self.mav.signing.timestamp
        ok = self._library_check(msgbuf, src_system, src_component)
        if not ok:
            self._verdict = "replayed" if stale else "bad_signature"
        if not ok or (self.accept_from is not None and not self.accept_from(self._addr)):
            if last is None:
                streams.pop(stream, None)
            else:
                streams[stream] = last
        return ok

    # -- the floor file
    def save_floor(self, lead_ticks: int = 0) -> None:
        """Write the floor now: the signing timestamp (the next to send: above every one accepted or sent)
        plus ``lead_ticks``; a failure is a one-line error."""
        if self.floor_file is not None:
            self._reserved = self.mav.signing.timestamp + lead_ticks
            self.floor_file.write(self._reserved)

    def keep_floor(self) -> None:
        """While a session is live: once the timestamp is within half of ``FLOOR_LEAD_S`` of the floor
        reserved, reserve ``FLOOR_LEAD_S`` ahead of it again, written on the floor's thread."""
        if self.floor_file is not None and self.mav.signing.timestamp + FLOOR_LEAD_TICKS // 2 > self._reserved:
            self._reserved = self.mav.signing.timestamp + FLOOR_LEAD_TICKS
            self.floor_file.put(self._reserved)

    def end_floor(self) -> None:
        """A session's end: the exact floor (no lead), written on the floor's thread."""
        if self.floor_file is not None:
            self._reserved = self.mav.signing.timestamp
            self.floor_file.put(self._reserved)

    # -- the file pymavlink writes to
    def _clock(self) -> None:
        """The next message's signing timestamp no earlier than now (the spec's clock, not only a count)."""
        if self.signed:
            sg = self.mav.signing
            sg.timestamp = max(sg.timestamp, signing_clock())

    def write(self, buf: bytes) -> None:
        self._clock()
        try:
            if self.server:
                if self.peer is not None:
                    self.sock.sendto(buf, self.peer)
            else:
                self.sock.send(buf)
        except OSError:
            pass                              # UDP: a peer that is not there loses the datagram

    def recv(self):
        """The accepted messages of the next datagram and its sender: ``(messages, address)``;
        ``(None, None)`` when none is waiting."""
        try:
            data, addr = self.sock.recvfrom(UDP_MAX_BYTES)
        except (BlockingIOError, InterruptedError):
            return None, None
        except OSError:                       # ICMP port unreachable from a peer that is not there yet
            return [], None
        self._addr = addr
        got = []
        for m in self.mav.parse_buffer(data) or ():
            if m.get_type() == "BAD_DATA":
                if getattr(m, "reason", "") == "Invalid signature":
                    self.refused[self._verdict or "unsigned"] += 1
                else:
                    self.refused["corrupt"] += 1
                self._verdict = None
            else:
                got.append(m)
        return got, addr

    def wait(self, timeout_s: float) -> None:
        """Block until a datagram is waiting or ``timeout_s`` has passed."""
        if timeout_s > 0.0:
            select.select([self.sock], [], [], timeout_s)

    def close(self) -> None:
        """Close the socket, then write the exact floor (a failure goes to ``floor_file.error``)."""
        self.sock.close()
        if self.floor_file is not None:
            self.floor_file.close(self.mav.signing.timestamp)
