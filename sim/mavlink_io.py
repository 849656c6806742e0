"""MAVLink 2 over UDP on raw sockets: one `Link` per PX4-style UDP instance.

Like PX4 SITL, each link binds its own local port and sends to a configured remote
(127.0.0.1:14540 for the offboard API, 127.0.0.1:14550 for the ground station); as soon as a
peer sends something, the link answers that peer's source address instead (PX4 does the same
for a UDP partner). pymavlink's generated classes pack and decode. Each datagram is split into
frames first (frames_of: magic, header, length and CRC, as the MAVLink C library that PX4 runs
checks them), so a truncated packet can never swallow the start of the next datagram, garbage
is rejected at C speed and counted in `rx_bad`, and only whole, CRC-checked frames reach
pymavlink's decoder.
"""

from __future__ import annotations

import errno
import re
import socket
import time
from collections import deque
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

MAX_DATAGRAM = 65535
PEER_TIMEOUT = 2.0  # s wall: a silent partner can be replaced by another sender

_MAGIC = re.compile(rb"[\xfd\xfe]")
V2, V1 = 0xFD, 0xFE
V2_HEADER, V1_HEADER = 10, 6      # bytes from the magic to the payload
SIGNATURE_LEN = 13                # MAVLink 2 signature block after the CRC
IFLAG_SIGNED = 0x01               # the only incompatibility flag MAVLink 2 defines


def _crc_ok(data: bytes, start: int, end: int, msgid: int) -> bool:
    """X.25 CRC of data[start + 1:end] plus the message's CRC_EXTRA equals the two bytes at
    data[end:end + 2] (little endian). An unknown message id has no CRC_EXTRA: not ours."""
    cls = mavlink.mavlink_map.get(msgid)
    if cls is None:
        return False
    crc = mavlink.x25crc(data[start + 1:end] + bytes((cls.crc_extra,))).crc
    return crc == data[end] | (data[end + 1] << 8)


def frames_of(data: bytes) -> tuple[list[bytes], int]:
    """Split one datagram into the MAVLink 1/2 frames it holds, as the MAVLink C library's
    parser that PX4 runs accepts them: a magic byte, a header that fits, no unknown MAVLink 2
    incompatibility flag, the whole frame inside the datagram, a known message id and a good
    CRC. Returns (frames, number of rejected byte runs: garbage, truncated, broken). Anything
    rejected is skipped one byte at a time from its magic, so a frame after junk still counts;
    the scan for the next magic runs at C speed (re)."""
    frames: list[bytes] = []
    bad = 0
    n = len(data)
    pos = 0        # where the next frame may start
    accepted = 0   # end of the last accepted frame (or 0): bytes between are one bad run
    while True:
        m = _MAGIC.search(data, pos)
        if m is None:
            break
        j = m.start()
        if data[j] == V2:
            end = j + V2_HEADER + (data[j + 1] if j + 1 < n else 0)
            ok = (j + V2_HEADER <= n and not data[j + 2] & ~IFLAG_SIGNED
                  and end + 2 + (SIGNATURE_LEN if data[j + 2] & IFLAG_SIGNED else 0) <= n
                  and _crc_ok(data, j, end,
                              data[j + 7] | (data[j + 8] << 8) | (data[j + 9] << 16)))
            total = end + 2 + (SIGNATURE_LEN if ok and data[j + 2] & IFLAG_SIGNED else 0)
        else:
            end = j + V1_HEADER + (data[j + 1] if j + 1 < n else 0)
            ok = j + V1_HEADER <= n and end + 2 <= n and _crc_ok(data, j, end, data[j + 5])
            total = end + 2
        if not ok:
            pos = j + 1
            continue
        if j > accepted:
            bad += 1
        frames.append(data[j:total])
        pos = accepted = total
    if accepted < n:
        bad += 1
    return frames, bad


class PortInUse(OSError):
    """The local UDP port cannot be bound; str() names it."""


@dataclass
class LinkStats:
    """Counters of one link (all monotonically increasing)."""

    rx_datagrams: int = 0
    rx_bytes: int = 0
    rx_messages: int = 0
    rx_bad: int = 0            # garbage bytes runs, bad CRC, unknown ids, truncated packets
    rx_exceptions: int = 0     # parser raised something unexpected (still survived)
    rx_other_system: int = 0   # well-formed but addressed to another system id
    peer_changes: int = 0      # the streaming partner moved to another address
    rx_deferred: int = 0       # polls that hit the parsing time budget (a flood)
    tx_messages: int = 0
    tx_bytes: int = 0
    tx_errors: int = 0         # sendto failed (peer gone, buffer full)
    by_type: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, int]:
        d = {k: v for k, v in vars(self).items() if k != "by_type"}
        return d


def open_udp(bind_addr: str, port: int, what: str) -> socket.socket:
    """A non-blocking UDP socket bound to (bind_addr, port); port 0 = any free port."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        sock.bind((bind_addr, port))
    except OSError as e:
        sock.close()
        if e.errno == errno.EADDRINUSE:
            raise PortInUse(f"{what} port {bind_addr}:{port} is already in use") from None
        raise PortInUse(f"{what} port {bind_addr}:{port}: cannot bind ({e.strerror})") from None
    sock.setblocking(False)
    return sock


class Link:
    """One UDP MAVLink channel of the vehicle (system `sysid`, component `compid`)."""

    def __init__(self, name: str, bind_addr: str, local_port: int,
                 remote: tuple[str, int] | None, sysid: int, compid: int = 1) -> None:
        self.name = name
        self.sock = open_udp(bind_addr, local_port, name)
        self.local_port: int = self.sock.getsockname()[1]
        self.default_remote = remote
        self.remote = remote          # where streams go
        self.peer: tuple[str, int] | None = None  # the locked partner, once one talked
        self._peer_last = -1e9
        self.sysid = sysid
        self.stats = LinkStats()
        self._tx = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._rx = mavlink.MAVLink(None)
        self._rx.robust_parsing = True

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        self.sock.close()

    # --- receive -------------------------------------------------------------------------
    def receive(self, max_datagrams: int = 256,
                budget: float = 0.002) -> list[mavlink.MAVLink_message]:
        """Drain pending datagrams (at most max_datagrams, or `budget` s of parsing, so a flood
        cannot stall the vehicle's loop: the rest waits in the socket buffer for the next poll,
        and the kernel drops what overflows); returns the well-formed messages that are for
        us (target system 0 or ours, or untargeted). Never raises on bad input."""
        out: list[mavlink.MAVLink_message] = []
        t_end = time.perf_counter() + budget
        for _ in range(max_datagrams):
            if time.perf_counter() > t_end:
                self.stats.rx_deferred += 1
                break
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                # ICMP port-unreachable from an earlier send (ECONNREFUSED) and the like
                self.stats.rx_exceptions += 1
                continue
            self.stats.rx_datagrams += 1
            self.stats.rx_bytes += len(data)
            msgs = self._parse(data)
            if msgs:
                self._note_peer(addr)
            for m in msgs:
                m._src_addr = addr  # replies (ACKs, params) go back to the sender
            out.extend(msgs)
        return out

    def _note_peer(self, addr: tuple[str, int]) -> None:
        """Like PX4's UDP link: the first sender of a valid message becomes the partner the
        streams go to (wherever it really is); another sender takes over only after the
        partner has been silent for PEER_TIMEOUT s, so a stray sender cannot steal the link."""
        now = time.monotonic()
        if self.peer is None or addr == self.peer or now - self._peer_last > PEER_TIMEOUT:
            if addr != self.remote:
                self.remote = addr
                self.stats.peer_changes += 1
            self.peer = addr
            self._peer_last = now

    def _parse(self, data: bytes) -> list[mavlink.MAVLink_message]:
        """The messages of one datagram that are for us. Framing first (frames()): only a
        frame whose magic, length, header and CRC make a MAVLink packet reaches pymavlink, so
        garbage costs a few C-speed scans instead of pymavlink's per-byte Python state machine
        (PX4's C parser rejects it for free; here it cost the vehicle a third of a core at
        2,000 datagrams/s). Each run of rejected bytes counts once in rx_bad."""
        frames, bad = frames_of(data)
        self.stats.rx_bad += bad
        good = []
        p = self._rx
        for f in frames:
            try:
                m = p.decode(bytearray(f))
            except mavlink.MAVError:  # framing passed, payload did not (signature, length)
                self.stats.rx_bad += 1
                continue
            except Exception:  # pymavlink can still raise on exotic input; survive and count
                self.stats.rx_exceptions += 1
                continue
            t = m.get_type()
            if t in ("BAD_DATA", "UNKNOWN"):
                self.stats.rx_bad += 1
                continue
            target = getattr(m, "target_system", 0)
            if target not in (0, self.sysid):
                self.stats.rx_other_system += 1
                continue
            self.stats.rx_messages += 1
            self.stats.by_type[t] = self.stats.by_type.get(t, 0) + 1
            good.append(m)
        return good

    # --- send ----------------------------------------------------------------------------
    def reply(self, request: mavlink.MAVLink_message, msg: mavlink.MAVLink_message) -> None:
        """Send msg to where `request` came from."""
        self.send(msg, getattr(request, "_src_addr", None))

    def send(self, msg: mavlink.MAVLink_message, addr: tuple[str, int] | None = None) -> None:
        addr = addr or self.remote
        if addr is None:
            return
        try:
            buf = msg.pack(self._tx)
        except Exception:
            self.stats.tx_errors += 1
            return
        self._tx.seq = (self._tx.seq + 1) % 256
        try:
            self.sock.sendto(buf, addr)
        except OSError:
            self.stats.tx_errors += 1
            return
        self.stats.tx_messages += 1
        self.stats.tx_bytes += len(buf)


class RawClient:
    """A minimal pymavlink ground station on a raw UDP socket, for tests and scripts: it binds
    the port the vehicle sends to (like `udpin://`), answers to where packets come from, and
    offers blocking helpers. sysid 255 / compid 190 (MAV_COMP_ID_MISSIONPLANNER) by default."""

    def __init__(self, port: int, host: str = "127.0.0.1", sysid: int = 255,
                 compid: int = 190) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # a big buffer: the kernel charges ~1 kB per small datagram, so the default 208 kB
        # holds well under a second of 250 Hz telemetry for a client that pauses reading
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind((host, port))
        self.sock.settimeout(0.05)
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.peer: tuple[str, int] | None = None
        self.received: dict[str, int] = {}
        # messages seen by recv() but not yet claimed by wait_for (newest 2000)
        self.pending: deque[mavlink.MAVLink_message] = deque(maxlen=2000)

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> RawClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def recv(self, timeout: float = 0.05) -> list[mavlink.MAVLink_message]:
        """Messages that arrive within timeout s: returns as soon as at least one datagram
        arrived and the socket has nothing more queued."""
        out: list[mavlink.MAVLink_message] = []
        self.sock.settimeout(max(timeout, 1e-4))
        try:
            data, addr = self.sock.recvfrom(MAX_DATAGRAM)
        except TimeoutError:
            return out
        self.sock.setblocking(False)
        try:
            while True:
                self.peer = addr
                for m in self.mav.parse_buffer(data) or []:
                    t = m.get_type()
                    self.received[t] = self.received.get(t, 0) + 1
                    out.append(m)
                    self.pending.append(m)
                try:
                    data, addr = self.sock.recvfrom(MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    return out
        finally:
            self.sock.settimeout(0.05)

    def wait_for(self, msg_type: str, timeout: float = 5.0, cond=None,
                 keep_older: bool = False):
        """The first message of that type (satisfying cond) within timeout s, else None.
        keep_older: take only that message out of pending, for a client that reads all the
        telemetry itself (by default everything older goes too, so later waits see only newer
        messages)."""
        end = time.monotonic() + timeout
        while True:
            for m in list(self.pending):
                if m.get_type() == msg_type and (cond is None or cond(m)):
                    self._claim(m, keep_older)
                    return m
            if time.monotonic() >= end:
                return None
            self.recv(0.05)

    def _claim(self, m, keep_older: bool = False) -> None:
        """Drop m and (unless keep_older) everything older from pending."""
        if keep_older:
            for i, x in enumerate(self.pending):
                if x is m:
                    del self.pending[i]
                    return
            return
        while self.pending:
            if self.pending.popleft() is m:
                break

    def send(self, msg: mavlink.MAVLink_message) -> None:
        if self.peer is None:
            self.wait_for("HEARTBEAT", 5.0)
        if self.peer is None:
            raise TimeoutError("no vehicle heard on this port")
        self.sock.sendto(msg.pack(self.mav), self.peer)
        self.mav.seq = (self.mav.seq + 1) % 256

    def command(self, cmd: int, *params: float, target: int = 1, timeout: float = 3.0,
                keep_older: bool = False):
        """COMMAND_LONG, returns the COMMAND_ACK (or None on timeout). keep_older: leave the
        telemetry that arrived before the ACK in pending (see wait_for)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(target, 1, cmd, 0, *p))
        return self.wait_for("COMMAND_ACK", timeout, lambda m: m.command == cmd, keep_older)
