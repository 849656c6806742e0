"""A serial line for tests: a pseudo-terminal the app opens as `serial:///dev/pts/N:BAUD`,
carrying at most baud/10 bytes/s each way (8N1: 10 bits a byte), with optional byte errors,
to a vehicle on the far side:

    app (MAVSDK serial://) <-> /dev/pts/N [bridge] <-> UDP: the bundled vehicle (--udp PORT)
    app (MAVSDK serial://) <-> /dev/pts/N [bridge] /dev/pts/M <-> PX4 SITL's mavlink module
                                                                   (--pty; `px4-mavlink start
                                                                   -d /dev/pts/M -b BAUD`)

It is a tool (tools/): the test vehicle's world (a UART); the flying app never imports it.

A UART, modelled per direction:
  - bytes leave at baud/10 bytes/s, paced every ~1 ms (a byte takes 10/baud s on the wire);
  - each side's transmit buffer holds `fifo` bytes; a MAVLink frame (or a UDP datagram) that
    does not fit is dropped whole. That is what PX4 does on a flight controller's UART (it
    asks the driver for the free transmit space, FIONSPACE, and drops a message that does not
    fit), so a sender faster than the line loses messages and the line lags by at most
    fifo / (baud/10) s. The writers are not held back on purpose: a pseudo-terminal's kernel
    buffer is far larger than a UART's, and PX4 on Linux cannot see its fill level (its
    get_free_tx_buf always answers "room"), so holding PX4 back there queued up to 0.8 s of
    stale telemetry in the kernel (measured at 115200 baud before this rule);
  - byte errors: each byte delivered is replaced by a random other value with probability
    `byte_error` (MAVLink's CRC then drops that frame; seeded);
  - the byte stream from a pseudo-terminal is cut into MAVLink frames (v1 0xFE / v2 0xFD,
    length from the header; bytes that start no frame are skipped); towards a UDP vehicle
    each frame is one datagram, since the bundled vehicle parses each datagram on its own.

    python -m tools.serial_bridge --baud 115200 --udp 14540      # prints the app's device
    python -m tools.serial_bridge --baud 921600 --pty            # prints both devices
    python -m tools.serial_bridge --baud 921600 --udp 14540 --share 14550   # + a QGC, as
                                                  # mavlink-router would share the line

pyserial is not needed: the pseudo-terminals come from os.openpty and tty.setraw, and the app
opens its end through MAVSDK's own serial connection.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import tty
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tools.background import BackgroundThread

#: bits per byte on the wire: start + 8 data + stop (8N1)
BITS_PER_BYTE = 10
#: pacing tick, s: bytes due in one tick leave together
TICK = 0.001
#: the most bytes that leave in one go after a late tick: 50 ms worth, at least 64 bytes. A
#: UART's hardware keeps sending while the host stalls; a bridge that woke late and sent only
#: one tick's worth would run slower than the line (seen: 5 ms worth at 115200 under a load of
#: 6 halved the line and filled its queue)
BURST_TICKS = 50
MAVLINK_V1, MAVLINK_V2 = 0xFE, 0xFD
MAX_DATAGRAM = 65535
PTY_READ = 65536  # bytes read from a pseudo-terminal at once
#: SCHED_FIFO priority of a bridge process started by serial_bridge(): on the 2-core test host
#: at a load of 9-10 a normal-priority bridge was descheduled for tens of ms and then sent its
#: backlog at once, so the app saw ATTITUDE in bursts (vehicle-time gaps of 20-80 ms between
#: the samples it used while 126 Hz arrived) and PX4 flights at 115200 baud failed safe
REALTIME_PRIO = 20


@dataclass
class LineOptions:
    """baud: bits/s (bytes/s = baud / 10); byte_error: probability per byte (0..1) that it
    arrives as another value; fifo: bytes a direction queues before holding its writer back or
    dropping a datagram (4096: a Linux tty's transmit buffer); seed: for the byte errors."""

    baud: int = 921600
    byte_error: float = 0.0
    fifo: int = 4096
    seed: int | None = None

    def validate(self) -> None:
        """ValueError (one line naming the flag) on a value out of range."""
        if not 300 <= self.baud <= 10_000_000:
            raise ValueError(f"--baud: expected 300..10000000, got {self.baud}")
        if not 0.0 <= self.byte_error <= 1.0:
            raise ValueError(f"--byte-error: expected 0..1, got {self.byte_error}")
        if self.fifo < 280:  # one MAVLink 2 frame with signature
            raise ValueError(f"--fifo: expected >= 280 bytes, got {self.fifo}")

    @property
    def bytes_per_s(self) -> float:
        return self.baud / BITS_PER_BYTE


@dataclass
class DirectionStats:
    """Bytes carried, bytes dropped (and the frames / datagrams they were), byte errors."""

    carried: int = 0
    dropped: int = 0
    datagrams_dropped: int = 0
    byte_errors: int = 0
    max_queue: int = 0
    t_first: float | None = None
    t_last: float | None = None

    def rate(self) -> float:
        """Mean bytes/s carried between the first and last byte (0 before two ticks)."""
        if self.t_first is None or self.t_last is None or self.t_last <= self.t_first:
            return 0.0
        return self.carried / (self.t_last - self.t_first)


class Direction:
    """One way of the line: a bounded transmit queue drained at baud/10 bytes/s."""

    def __init__(self, opts: LineOptions, rng: random.Random) -> None:
        self.opts = opts
        self.rng = rng
        self.queue = bytearray()
        self.stats = DirectionStats()
        self._credit = 0.0
        self._t = time.perf_counter()

    def room(self) -> int:
        return max(self.opts.fifo - len(self.queue), 0)

    def put(self, data: bytes) -> None:
        self.queue += data
        self.stats.max_queue = max(self.stats.max_queue, len(self.queue))

    def put_datagram(self, data: bytes) -> None:
        """A frame or datagram: queued whole, or dropped whole when it does not fit."""
        if len(data) > self.room():
            self.stats.dropped += len(data)
            self.stats.datagrams_dropped += 1
            return
        self.put(data)

    def take(self, now: float) -> bytes:
        """The bytes whose time on the wire has come (with byte errors applied)."""
        bps = self.opts.bytes_per_s
        self._credit = min(self._credit + (now - self._t) * bps,
                           max(BURST_TICKS * TICK * bps, 64.0))
        self._t = now
        if not self.queue:
            self._credit = min(self._credit, 1.0)  # an idle line saves up no burst
            return b""
        n = min(int(self._credit), len(self.queue))
        if n <= 0:
            return b""
        self._credit -= n
        out = bytes(self.queue[:n])
        del self.queue[:n]
        if self.opts.byte_error > 0.0:
            out = self._corrupt(out)
        s = self.stats
        s.carried += n
        s.t_first = now if s.t_first is None else s.t_first
        s.t_last = now
        return out

    def _corrupt(self, data: bytes) -> bytes:
        b = bytearray(data)
        p = self.opts.byte_error
        for i in range(len(b)):
            if self.rng.random() < p:
                b[i] ^= self.rng.randrange(1, 256)
                self.stats.byte_errors += 1
        return bytes(b)


def split_frames(buf: bytearray) -> list[bytes]:
    """Cut complete MAVLink frames off the front of buf (consumed in place); bytes before a
    frame start are skipped. v1: 0xFE len ... (8 + len bytes); v2: 0xFD len incompat ...
    (12 + len bytes, + 13 when incompat bit 0 says signed)."""
    out: list[bytes] = []
    while buf:
        if buf[0] not in (MAVLINK_V1, MAVLINK_V2):
            i = next((k for k, c in enumerate(buf) if c in (MAVLINK_V1, MAVLINK_V2)), len(buf))
            del buf[:i]
            continue
        if len(buf) < 3:
            break
        if buf[0] == MAVLINK_V1:
            n = 8 + buf[1]
        else:
            n = 12 + buf[1] + (13 if buf[2] & 0x01 else 0)
        if len(buf) < n:
            break
        out.append(bytes(buf[:n]))
        del buf[:n]
    return out


class Pty:
    """A pseudo-terminal pair in raw mode: `path` for the client, the master end here. The
    slave end stays open here too, so a client that closes and reopens it loses nothing."""

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self._slave)

    def read(self, n: int) -> bytes:
        try:
            return os.read(self.master, n)
        except (BlockingIOError, OSError):
            return b""

    def write(self, data: bytes) -> int:
        """Bytes the client's tty buffer took (the rest is lost: nobody reads the client)."""
        try:
            return os.write(self.master, data)
        except (BlockingIOError, OSError):
            return 0

    def close(self) -> None:
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class UdpVehicle:
    """The far side as a UDP vehicle: binds `port` (where the vehicle sends, e.g. the bundled
    vehicle's --port-offboard, or PX4 SITL's 14540+N), learns its address from its first
    datagram and sends the app's frames back to it, one datagram per MAVLink frame."""

    def __init__(self, port: int, host: str = "127.0.0.1") -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.addr: tuple[str, int] | None = None
        self._rx = bytearray()

    def recv(self) -> list[bytes]:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, OSError):
                return out
            self.addr = addr
            out.append(data)

    def send_bytes(self, data: bytes) -> None:
        self._rx += data
        for frame in split_frames(self._rx):
            if self.addr is not None:
                with contextlib.suppress(OSError):
                    self.sock.sendto(frame, self.addr)

    def close(self) -> None:
        self.sock.close()


class _SharedClient:
    """A UDP client on the companion's side (mavlink-router's UDP endpoint in normal mode):
    frames are sent to 127.0.0.1:port, where the client listens (udpin), from a socket whose
    address the client answers to."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", port)

    def send(self, frame: bytes) -> None:
        with contextlib.suppress(OSError):
            self.sock.sendto(frame, self.addr)

    def recv(self) -> list[bytes]:
        out = []
        while True:
            try:
                data, _ = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, OSError):
                return out
            out.append(data)


@dataclass
class BridgeStats:
    """Per direction: up = app -> vehicle, down = vehicle -> app."""

    baud: int
    up: DirectionStats = field(default_factory=DirectionStats)
    down: DirectionStats = field(default_factory=DirectionStats)

    def describe(self) -> str:
        def one(name: str, s: DirectionStats) -> str:
            extra = f", {s.datagrams_dropped} frames dropped" if s.datagrams_dropped else ""
            err = f", {s.byte_errors} byte errors" if s.byte_errors else ""
            return (f"{name} {s.carried} B at {s.rate():.0f} B/s (peak queue {s.max_queue} B"
                    f"{extra}{err})")
        return (f"serial bridge {self.baud} baud (line {self.baud / BITS_PER_BYTE:.0f} B/s "
                f"each way): {one('up', self.up)}; {one('down', self.down)}")


class SerialBridge(BackgroundThread):
    """The app's pseudo-terminal (`app_path`) and the far side: a UDP vehicle (udp_port) or a
    second pseudo-terminal for PX4 (`vehicle_path`), run on a thread by start()."""

    def __init__(self, opts: LineOptions, udp_port: int | None = None,
                 share_port: int | None = None) -> None:
        opts.validate()
        super().__init__("serial-bridge")
        self.opts = opts
        rng = random.Random(opts.seed)
        self.up = Direction(opts, rng)
        self.down = Direction(opts, rng)
        self.app = Pty()
        self.udp = UdpVehicle(udp_port) if udp_port is not None else None
        self.px4 = Pty() if udp_port is None else None
        self._app_rx, self._px4_rx = bytearray(), bytearray()  # partial frames
        # a second client on the companion's side of the line, as QGC through mavlink-router:
        # it gets every frame the vehicle and the app send, and its frames go to both
        self.share = _SharedClient(share_port) if share_port is not None else None
        self._share_rx = bytearray()

    @property
    def app_path(self) -> str:
        return self.app.path

    @property
    def vehicle_path(self) -> str | None:
        return self.px4.path if self.px4 else None

    def app_url(self) -> str:
        """MAVSDK URL of the app's end: serial:///dev/pts/N:BAUD."""
        return f"serial://{self.app.path}:{self.opts.baud}"

    @property
    def stats(self) -> BridgeStats:
        return BridgeStats(self.opts.baud, self.up.stats, self.down.stats)

    def stop(self) -> None:
        super().stop()
        self.app.close()
        if self.px4:
            self.px4.close()
        if self.udp:
            self.udp.close()

    def _run(self) -> None:
        fds = [self.app.master, self.udp.sock.fileno() if self.udp else self.px4.master]
        if self.share:
            fds.append(self.share.sock.fileno())
        while not self._stop.is_set():
            # wake on input, or on the tick while bytes wait for their time on the wire
            busy = self.up.queue or self.down.queue
            with contextlib.suppress(InterruptedError, OSError, ValueError):
                select.select(fds, [], [], TICK if busy else 0.05)
            if self._stop.is_set():
                return
            now = time.perf_counter()
            # each end -> its side of the line: whole frames, or dropped when no room
            for f in self._frames_in(self.app, self._app_rx, self.up):
                if self.share:
                    self.share.send(f)
            if self.share:
                for dg in self.share.recv():
                    self.up.put_datagram(dg)
                    self.app.write(dg)
            if self.udp:
                for dg in self.udp.recv():
                    self.down.put_datagram(dg)
            else:
                self._frames_in(self.px4, self._px4_rx, self.down)
            # line -> each end, at the line's rate
            out = self.up.take(now)
            if out:
                if self.udp:
                    self.udp.send_bytes(out)
                else:
                    self._deliver(self.px4, out, self.up.stats)
            out = self.down.take(now)
            if out:
                self._deliver(self.app, out, self.down.stats)
                if self.share:
                    self._share_rx += out
                    for f in split_frames(self._share_rx):
                        self.share.send(f)

    @staticmethod
    def _frames_in(end: Pty, rx: bytearray, d: Direction) -> list[bytes]:
        data = end.read(PTY_READ)
        if not data:
            return []
        rx += data
        frames = split_frames(rx)
        for f in frames:
            d.put_datagram(f)
        return frames

    @staticmethod
    def _deliver(end: Pty, data: bytes, stats: DirectionStats) -> None:
        n = end.write(data)
        if n < len(data):
            stats.dropped += len(data) - n


@dataclass
class BridgeProcess:
    """A bridge in its own process (`python -m tools.serial_bridge`): its own GIL, so the app's
    and the vehicle's load do not slow the line. stats: filled in when it has stopped."""

    baud: int
    app_path: str
    vehicle_path: str | None
    process: subprocess.Popen
    stats: dict | None = None

    def app_url(self) -> str:
        return f"serial://{self.app_path}:{self.baud}"

    def describe(self) -> str:
        if self.stats is None:
            return f"serial bridge {self.baud} baud: no statistics"
        return self.stats["describe"]


@contextlib.contextmanager
def serial_bridge(baud: int, udp_port: int | None = None, byte_error: float = 0.0,
                  fifo: int = 4096, seed: int | None = None, realtime: int = REALTIME_PRIO,
                  share_port: int | None = None,
                  timeout: float = 10.0) -> Iterator[BridgeProcess]:
    """A bridge process for the `with` block (stopped after it, even if the body raised).
    udp_port None: the far side is a second pseudo-terminal (vehicle_path, for PX4).
    realtime: SCHED_FIFO priority of the bridge (0: normal; not applied without the right)."""
    args = [sys.executable, "-m", "tools.serial_bridge", "--baud", str(baud), "--byte-error",
            str(byte_error), "--fifo", str(fifo), "--realtime", str(realtime), "--json"]
    args += ["--udp", str(udp_port)] if udp_port is not None else ["--pty"]
    if seed is not None:
        args += ["--seed", str(seed)]
    if share_port is not None:
        args += ["--share", str(share_port)]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        ready = _read_json_line(proc, timeout)
        b = BridgeProcess(baud, ready["app"], ready.get("vehicle"), proc)
        yield b
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            out, _err = proc.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _err = proc.communicate()
        for line in out.splitlines():
            if line.startswith("{") and '"describe"' in line:
                with contextlib.suppress(ValueError, NameError):
                    b.stats = json.loads(line)


def _read_json_line(proc: subprocess.Popen, timeout: float) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith("{"):
            return json.loads(line)
    err = proc.stderr.read() if proc.poll() is not None else ""
    raise RuntimeError(f"serial bridge did not start: {err.strip()[-300:]}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.serial_bridge", description=__doc__.split(
        "\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--baud", type=int, default=921600, help="bits/s (default 921600)")
    far = p.add_mutually_exclusive_group(required=True)
    far.add_argument("--udp", type=int, metavar="PORT",
                     help="far side: a UDP vehicle sending to PORT (bundled vehicle "
                          "--port-offboard, PX4 SITL 14540+N)")
    far.add_argument("--pty", action="store_true",
                     help="far side: a second pseudo-terminal (for PX4's mavlink module)")
    p.add_argument("--share", type=int, default=None, metavar="PORT",
                   help="a second client on the app's side of the line (QGC through "
                        "mavlink-router): every frame is also sent to UDP PORT, and what it "
                        "sends goes to the vehicle and the app")
    p.add_argument("--byte-error", type=float, default=0.0, help="per-byte error probability")
    p.add_argument("--fifo", type=int, default=4096, help="transmit queue per direction, bytes")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--realtime", type=int, default=0, metavar="PRIO",
                   help="run with SCHED_FIFO priority PRIO (needs root / CAP_SYS_NICE; 0: "
                        "normal): a UART is hardware and keeps its pace when the host is "
                        "loaded, a user-space bridge only at real-time priority")
    p.add_argument("--json", action="store_true",
                   help="machine-readable: the devices as one JSON line at start, the "
                        "statistics as one at exit")
    args = p.parse_args(argv)
    try:
        bridge = SerialBridge(LineOptions(args.baud, args.byte_error, args.fifo, args.seed),
                              args.udp, args.share)
    except (ValueError, OSError) as e:
        print(f"serial_bridge: {e}", file=sys.stderr)
        return 2
    if args.realtime:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.realtime))
        except (PermissionError, OSError) as e:
            print(f"serial_bridge: --realtime {args.realtime}: not applied ({e.strerror})",
                  file=sys.stderr)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    bridge.start()
    if args.json:
        print(json.dumps({"app": bridge.app_path, "vehicle": bridge.vehicle_path}), flush=True)
    else:
        print(f"app: {bridge.app_url()}", flush=True)
        if bridge.vehicle_path:
            print(f"vehicle: {bridge.vehicle_path}  (px4-mavlink --instance N start -d "
                  f"{bridge.vehicle_path} -b {args.baud} -m onboard)", flush=True)
    while not done.wait(1.0):
        pass
    bridge.stop()
    st = bridge.stats
    if args.json:
        print(json.dumps({"describe": st.describe(), "baud": st.baud, "up": asdict(st.up),
                          "down": asdict(st.down), "cpu_s": time.process_time()}), flush=True)
    else:
        print(st.describe(), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


def px4_mavlink_on(px4_workdir: str | Path, instance: int, device: str, baud: int,
                   rate: int | None = None, mode: str = "onboard") -> str:
    """Start a mavlink instance of a running PX4 SITL (instance `instance`, working directory
    px4_workdir, as made by ../shared/px4-sitl/run) on `device` at `baud`:
    `px4-mavlink --instance N start -d DEV -b BAUD -m MODE [-r RATE]`, run in PX4's working
    directory with its bin/ first on PATH. rate: B/s PX4 may send (None: PX4's default,
    baud/20). Returns PX4's answer (its log line "mode: Onboard, data rate: ... B/s on DEV");
    RuntimeError if the command failed."""
    work = Path(px4_workdir)
    cmd = ["px4-mavlink", "--instance", str(instance), "start", "-d", device, "-b", str(baud),
           "-m", mode]
    if rate is not None:
        cmd += ["-r", str(int(rate))]
    env = {**os.environ, "PATH": f"{work / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}"}
    r = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=20)
    out = (r.stdout + r.stderr).strip()
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {r.returncode}: {out[-300:]}")
    return out
