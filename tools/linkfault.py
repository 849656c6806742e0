"""A link fault injector: a UDP proxy between the offboard app and a vehicle that loses, delays,
jitters, reorders and duplicates datagrams and cuts the link on a schedule, seeded.

It is a tool (tools/), part of the test vehicle's world (a bad radio), not of the flight
software: the flying app never imports tools/ (tests/unit/test_layers.py); `offboard linkfault`,
`offboard campaign` and offboard.vehicles.open_vehicle(faults=...) put it in front of a vehicle.

Wiring (the vehicle sends to a fixed port, the app listens with MAVSDK's udpin://):

    vehicle --(to vehicle_port)--> [vehicle socket | proxy | app socket] --(to app_port)--> app
    vehicle <--(from vehicle_port)-- [  learned source address  ] <--(reply to our source)-- app

The vehicle socket binds `vehicle_port` (PX4 SITL instance N: 14540+N; bundled vehicle: what
`--port-offboard` says) and learns the vehicle's source address from its first datagram; the
app socket binds a free port and sends to `app_port`, so MAVSDK replies to it. Replies go back
to the vehicle from the vehicle socket, so PX4 (which answers whoever talks to it last) keeps
sending to the proxy.

Per direction ("down" = vehicle -> app, "up" = app -> vehicle), applied to each datagram in this
order (the datagram is the unit a radio or UDP loses; PX4 may pack several messages in one):
  1. scheduled outage (both ways, or one way): dropped when it arrives or would leave inside it;
  2. burst loss, Gilbert-Elliott: a good/bad state per datagram, good -> bad with p_enter,
     bad -> good with p_leave (mean burst 1/p_leave datagrams), dropped with burst_loss in bad;
  3. independent random loss `loss` (good state);
  4. delay `delay_ms` + jitter (uniform in +-jitter_ms, or normal with std jitter_ms), never
     negative; with probability `reorder` an extra `reorder_ms` hold so later datagrams
     overtake it (jitter alone also reorders when it exceeds the inter-arrival gap);
  5. duplicate with probability `dup` (the copy gets its own delay draw).
"reordered" counts datagrams that actually left after a later-arrived one (measured on the
way out, whatever caused it). Timing: asyncio call_later on a dedicated thread's loop, ~1 ms.

Setpoints: the uplink's offboard setpoints (SET_POSITION_TARGET_LOCAL_NED, SET_ATTITUDE_TARGET,
SET_ACTUATOR_CONTROL_TARGET as a datagram's first frame) are counted on arrival, before any
fault, per 100 ms window of proxy time, with the longest gap between two and where it began:
a flight that ends in the vehicle's "no offboard signal" failsafe says where the app's
setpoints stopped reaching the proxy (the app starved) or that they kept coming (the proxy or
the vehicle lost them).

Vehicle watch: the downlink is also scanned before any fault (HEARTBEAT base/custom mode of
component 1, LOCAL_POSITION_NED z), so a campaign knows what the vehicle itself did (Hold,
landed, disarmed) even when the app lost the link.
"""

from __future__ import annotations

import asyncio
import math
import random
import socket
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

# ----------------------------------------------------------------------------- configuration


@dataclass
class DirectionFaults:
    """Faults of one direction. Probabilities per datagram (0..1); times ms.

    loss: independent drop probability (in the Gilbert-Elliott good state);
    burst_enter / burst_leave: Gilbert-Elliott p(good -> bad), p(bad -> good) per datagram
    (burst_enter 0: no bursts); burst_loss: drop probability in the bad state;
    delay_ms: constant one-way delay; jitter_ms: uniform half-width, or normal std
    (jitter="normal"); reorder: probability of an extra reorder_ms hold; dup: duplicate
    probability."""

    loss: float = 0.0
    burst_enter: float = 0.0
    burst_leave: float = 1.0
    burst_loss: float = 1.0
    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    jitter: str = "uniform"
    reorder: float = 0.0
    reorder_ms: float = 8.0
    dup: float = 0.0

    def validate(self, name: str = "") -> None:
        """ValueError with the offending field (one line) on a value out of range."""
        pre = f"{name} " if name else ""
        for f in ("loss", "burst_enter", "burst_leave", "burst_loss", "reorder", "dup"):
            v = getattr(self, f)
            if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"{pre}{f}: expected a probability 0..1, got {v:g}")
        if self.burst_enter > 0.0 and self.burst_leave <= 0.0:
            raise ValueError(f"{pre}burst: p_leave must be > 0 (bursts would never end)")
        for f in ("delay_ms", "jitter_ms", "reorder_ms"):
            v = getattr(self, f)
            if not (math.isfinite(v) and 0.0 <= v <= 60_000.0):
                raise ValueError(f"{pre}{f}: expected 0..60000 ms, got {v:g}")
        if self.jitter not in ("uniform", "normal"):
            raise ValueError(f"{pre}jitter: expected uniform or normal, got {self.jitter!r}")

    @property
    def active(self) -> bool:
        return any((self.loss, self.burst_enter, self.delay_ms, self.jitter_ms, self.reorder,
                    self.dup))


@dataclass
class Outage:
    """The link cut from `start` s (proxy clock: seconds since the proxy started) for
    `duration` s; direction "both", "up" (app -> vehicle) or "down" (vehicle -> app)."""

    start: float
    duration: float
    direction: str = "both"

    def covers(self, t: float, direction: str) -> bool:
        return (self.direction in ("both", direction)
                and self.start <= t < self.start + self.duration)


@dataclass
class DirectionStats:
    """Counters of one direction (datagrams unless said otherwise)."""

    rx: int = 0                 # arrived at the proxy
    tx: int = 0                 # left the proxy (duplicates included)
    bytes_rx: int = 0
    bytes_tx: int = 0
    dropped_loss: int = 0       # independent random loss
    dropped_burst: int = 0      # Gilbert-Elliott bad state
    dropped_outage: int = 0     # scheduled outage (on arrival or on the way out)
    dropped_no_peer: int = 0    # uplink before the vehicle's address was known
    duplicated: int = 0
    reordered: int = 0          # left after a datagram that arrived later
    held_for_reorder: int = 0   # explicit reorder holds applied
    bursts: int = 0             # good -> bad transitions
    delay_sum_ms: float = 0.0   # applied delay (scheduled, not measured), ms
    delay_max_ms: float = 0.0
    last_rx: float = 0.0        # time.time() of the last arrival / departure (0: none)
    last_tx: float = 0.0
    last_rx_not_heartbeat: float = 0.0  # last arrival whose first frame is not a HEARTBEAT
    # silences of the sender itself (arrivals, before any fault): tells a vehicle or app that
    # stopped sending (a starved process) from what the faults did
    rx_gap_max_ms: float = 0.0
    rx_gaps_over_100ms: int = 0
    # what an outage swallowed, by MAVLink message id (the datagram's first frame): tells the
    # sender's stream from its retries and heartbeats
    outage_msgids: dict[int, int] = field(default_factory=dict)
    # proxy time s (LinkFaultProxy.now) of the last datagram an outage swallowed, by message id:
    # whether the sender went quiet, which a count cannot tell when a starved reader drains a
    # backlog of datagrams sent before the outage into it
    outage_last_t: dict[int, float] = field(default_factory=dict)
    # offboard setpoints on arrival (uplink; SETPOINT_MSGIDS): count per SETPOINT_WINDOW_S
    # window of proxy time (index i covers [i, i + 1) x 0.1 s), the longest gap between two
    # (ms) and the proxy time s it began at
    setpoints: int = 0
    setpoint_windows: list[int] = field(default_factory=list)
    setpoint_gap_max_ms: float = 0.0
    setpoint_gap_max_at_s: float | None = None
    last_setpoint_t: float | None = None

    def count_setpoint(self, t: float) -> None:
        """One setpoint arrived at proxy time t (s)."""
        self.setpoints += 1
        i = int(t / SETPOINT_WINDOW_S)
        if i >= len(self.setpoint_windows):
            self.setpoint_windows.extend([0] * (i + 1 - len(self.setpoint_windows)))
        self.setpoint_windows[i] += 1
        if self.last_setpoint_t is not None:
            gap = (t - self.last_setpoint_t) * 1e3
            if gap > self.setpoint_gap_max_ms:
                self.setpoint_gap_max_ms, self.setpoint_gap_max_at_s = gap, self.last_setpoint_t
        self.last_setpoint_t = t

    def count_outage(self, data: bytes, t: float) -> None:
        self.dropped_outage += 1
        msgid = first_msgid(data)
        self.outage_msgids[msgid] = self.outage_msgids.get(msgid, 0) + 1
        self.outage_last_t[msgid] = round(t, 4)

    @property
    def dropped(self) -> int:
        return self.dropped_loss + self.dropped_burst + self.dropped_outage + \
            self.dropped_no_peer

    def as_dict(self) -> dict:
        d = asdict(self)
        d["dropped"] = self.dropped
        sent = max(self.tx - self.duplicated, 0)
        d["delay_mean_ms"] = round(self.delay_sum_ms / sent, 3) if sent else 0.0
        d["delay_sum_ms"] = round(self.delay_sum_ms, 1)
        d["delay_max_ms"] = round(self.delay_max_ms, 3)
        d["rx_gap_max_ms"] = round(self.rx_gap_max_ms, 1)
        d["setpoint_gap_max_ms"] = round(self.setpoint_gap_max_ms, 1)
        d["loss_rate"] = round(self.dropped / self.rx, 4) if self.rx else 0.0
        return d


#: offboard setpoint message ids the uplink counts: SET_ATTITUDE_TARGET, SET_POSITION_TARGET_
#: LOCAL_NED, SET_ACTUATOR_CONTROL_TARGET
SETPOINT_MSGIDS = frozenset({82, 84, 139})
#: s per setpoint-count window
SETPOINT_WINDOW_S = 0.1


def setpoint_report(d: dict) -> str:
    """One line from a direction's stats (DirectionStats.as_dict): setpoints, the longest gap
    and where it began (proxy time s), empty 100 ms windows after the first setpoint."""
    w = d.get("setpoint_windows") or []
    first = next((i for i, n in enumerate(w) if n), None)
    empty = [] if first is None else [i for i in range(first, len(w)) if not w[i]]
    at, last = d.get("setpoint_gap_max_at_s"), d.get("last_setpoint_t")
    return (f"setpoints {d.get('setpoints', 0)}, longest gap {d.get('setpoint_gap_max_ms', 0):.0f}"
            f" ms from proxy t {'-' if at is None else f'{at:.2f}'} s, last at "
            f"{'-' if last is None else f'{last:.2f}'} s, {len(empty)} empty 100 ms windows "
            f"after the first (from {[round(i * SETPOINT_WINDOW_S, 1) for i in empty[:5]]} s)")


def first_msgid(data: bytes) -> int:
    """Message id of a datagram's first MAVLink frame (v2 or v1); -1 if it is not MAVLink."""
    if len(data) >= 10 and data[0] == 0xFD:
        return data[7] | (data[8] << 8) | (data[9] << 16)
    if len(data) >= 6 and data[0] == 0xFE:
        return data[5]
    return -1


# ----------------------------------------------------------------------------- vehicle watch
_PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
             7: "STABILIZED"}
_PX4_AUTO = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND",
             8: "FOLLOW_TARGET", 9: "PRECLAND"}


def px4_mode_name(custom_mode: int) -> str:
    """PX4 custom_mode (HEARTBEAT) -> "OFFBOARD", "AUTO.LOITER", ... (PX4's px4_custom_mode.h:
    main mode in bits 16-23, AUTO sub mode in bits 24-31)."""
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    name = _PX4_MAIN.get(main, f"MODE{main}")
    if main == 4:
        name += "." + _PX4_AUTO.get(sub, str(sub))
    return name


@dataclass
class VehicleState:
    """What the vehicle's own downlink says (before any fault): mode, armed, altitude.
    Times are time.time() s."""

    mode: str | None = None
    armed: bool | None = None
    z: float | None = None          # LOCAL_POSITION_NED z, m (down)
    z_min: float | None = None      # highest point reached (most negative z)
    t_heartbeat: float = 0.0
    heartbeats: int = 0
    transitions: list[tuple[float, str, bool]] = field(default_factory=list)
    est_flags: int | None = None    # ESTIMATOR_STATUS flags (when the app asked for it)
    est_transitions: list[tuple[float, int]] = field(default_factory=list)  # (t, new flags)


class VehicleWatch:
    """Scans downlink datagrams (MAVLink 1 and 2 frames back to back) for component 1's
    HEARTBEAT, LOCAL_POSITION_NED and ESTIMATOR_STATUS (flag changes, so a campaign can time
    the app's reaction from the moment the estimate went invalid); everything else is skipped
    by its length field, so the cost is a few struct reads per datagram."""

    def __init__(self) -> None:
        self.state = VehicleState()
        self._lock = threading.Lock()

    def feed(self, data: bytes, now: float) -> None:
        i, n = 0, len(data)
        while i < n:
            magic = data[i]
            if magic == 0xFD and i + 10 <= n:
                length, incompat = data[i + 1], data[i + 2]
                comp = data[i + 6]
                msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
                payload = data[i + 10:i + 10 + length]
                i += 10 + length + 2 + (13 if incompat & 1 else 0)
            elif magic == 0xFE and i + 6 <= n:
                length = data[i + 1]
                comp, msgid = data[i + 4], data[i + 5]
                payload = data[i + 6:i + 6 + length]
                i += 6 + length + 2
            else:
                return  # not MAVLink (or garbage): nothing more to learn from this datagram
            if comp != 1:
                continue
            if msgid == 0:
                self._heartbeat(payload.ljust(9, b"\0"), now)
            elif msgid == 32:
                self._position(payload.ljust(28, b"\0"))
            elif msgid == 230:  # MAVLink 2 trims trailing zero bytes: pad to the full 42
                self._estimator(struct.unpack_from("<H", payload.ljust(42, b"\0"), 40)[0], now)

    def _heartbeat(self, p: bytes, now: float) -> None:
        custom_mode, _type, autopilot, base_mode = struct.unpack_from("<IBBB", p)
        if autopilot == 8:  # MAV_AUTOPILOT_INVALID: not a flight controller
            return
        mode = px4_mode_name(custom_mode)
        armed = bool(base_mode & 0x80)
        with self._lock:
            s = self.state
            if (mode, armed) != (s.mode, s.armed):
                s.transitions.append((now, mode, armed))
            s.mode, s.armed, s.t_heartbeat = mode, armed, now
            s.heartbeats += 1

    def _position(self, p: bytes) -> None:
        z = struct.unpack_from("<f", p, 12)[0]
        if math.isfinite(z):
            s = self.state
            s.z = z
            s.z_min = z if s.z_min is None else min(s.z_min, z)

    def _estimator(self, flags: int, now: float) -> None:
        with self._lock:
            s = self.state
            if flags != s.est_flags:
                s.est_transitions.append((now, flags))
            s.est_flags = flags

    def snapshot(self) -> dict:
        with self._lock:
            s = self.state
            return {"mode": s.mode, "armed": s.armed, "z": s.z, "z_min": s.z_min,
                    "t_heartbeat": s.t_heartbeat, "heartbeats": s.heartbeats,
                    "transitions": list(s.transitions), "est_flags": s.est_flags,
                    "est_transitions": list(s.est_transitions)}


# ----------------------------------------------------------------------------- the proxy
class _Direction:
    """Fault model + counters of one direction; runs on the proxy's event loop only."""

    def __init__(self, name: str, faults: DirectionFaults, seed: int) -> None:
        self.name = name
        self.faults = faults
        self.rng = random.Random(seed)
        self.stats = DirectionStats()
        self.bad = False  # Gilbert-Elliott state
        self.seq_in = 0
        self.max_seq_out = -1

    def decide(self) -> list[float] | None:
        """None: drop this datagram; else the delays (s) of its copies (1, or 2 duplicated)."""
        f, st, rng = self.faults, self.stats, self.rng
        if f.burst_enter > 0.0:
            if self.bad:
                if rng.random() < f.burst_leave:
                    self.bad = False
            elif rng.random() < f.burst_enter:
                self.bad = True
                st.bursts += 1
            if self.bad and rng.random() < f.burst_loss:
                st.dropped_burst += 1
                return None
        if f.loss > 0.0 and rng.random() < f.loss:
            st.dropped_loss += 1
            return None
        delays = [self._delay()]
        if f.dup > 0.0 and rng.random() < f.dup:
            st.duplicated += 1
            delays.append(self._delay())
        return delays

    def _delay(self) -> float:
        f, rng = self.faults, self.rng
        d = f.delay_ms
        if f.jitter_ms > 0.0:
            d += (rng.uniform(-f.jitter_ms, f.jitter_ms) if f.jitter == "uniform"
                  else rng.gauss(0.0, f.jitter_ms))
        if f.reorder > 0.0 and rng.random() < f.reorder:
            d += f.reorder_ms
            self.stats.held_for_reorder += 1
        return max(d, 0.0) * 1e-3


class LinkFaultProxy:
    """The proxy. Use as a context manager (runs on its own thread and event loop):

        with LinkFaultProxy(vehicle_port=14542, app_port=free_udp_port(),
                            down=DirectionFaults(loss=0.1), seed=1) as proxy:
            ... vehicle sends to 14542, app listens on udpin://0.0.0.0:<app_port> ...
            proxy.add_outage(proxy.now() + 5.0, 2.0)
        print(proxy.summary())

    vehicle_port: port the vehicle sends to (bound here; 0 = any free, see .vehicle_port);
    app_port: the app's udpin port (we send there); seed: one seed for both directions (each
    draws from its own generator, so changing one direction's faults leaves the other's draws
    as they were); down_transform: applied to each downlink datagram after the vehicle watch
    and before the faults (a hostile wire, tools/wire_hostile.py); returning None drops it."""

    def __init__(self, vehicle_port: int, app_port: int, up: DirectionFaults | None = None,
                 down: DirectionFaults | None = None, outages: list[Outage] | None = None,
                 seed: int = 0, bind: str = "127.0.0.1", app_host: str = "127.0.0.1",
                 vehicle_addr: tuple[str, int] | None = None,
                 down_transform: Callable[[bytes], bytes | None] | None = None) -> None:
        self.up_faults = up or DirectionFaults()
        self.down_faults = down or DirectionFaults()
        self.up_faults.validate("up")
        self.down_faults.validate("down")
        self.outages: list[Outage] = list(outages or [])
        for o in self.outages:
            _check_outage(o)
        self.seed = seed
        self.bind = bind
        self.app_addr = (app_host, app_port)
        self.vehicle_addr = vehicle_addr
        self.watch = VehicleWatch()
        self.down_transform = down_transform
        # sockets are bound here, in the caller's thread, so a port in use is an OSError now
        self._vsock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._asock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._vsock.bind((bind, vehicle_port))
            self._asock.bind((bind, 0))
        except OSError:
            self._vsock.close()
            self._asock.close()
            raise
        for s in (self._vsock, self._asock):
            s.setblocking(False)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.vehicle_port = self._vsock.getsockname()[1]
        self.app_side_port = self._asock.getsockname()[1]
        self.up = _Direction("up", self.up_faults, seed * 2 + 1)
        self.down = _Direction("down", self.down_faults, seed * 2 + 2)
        self.t0 = time.perf_counter()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()

    # ------------------------------------------------------------------ clock and schedule
    def now(self) -> float:
        """Proxy clock, s since the proxy was created (the outage schedule's clock)."""
        return time.perf_counter() - self.t0

    def add_outage(self, start: float, duration: float, direction: str = "both") -> Outage:
        """Cut the link from proxy time `start` s for `duration` s (thread-safe: a list append,
        read by the loop thread)."""
        o = Outage(start, duration, direction)
        _check_outage(o)
        self.outages.append(o)
        return o

    def set_faults(self, up: DirectionFaults, down: DirectionFaults) -> None:
        """Both directions' faults from now on (each direction keeps its random draws)."""
        up.validate("up")
        down.validate("down")
        self.up.faults = self.up_faults = up
        self.down.faults = self.down_faults = down

    def _cut(self, t: float, direction: str) -> bool:
        return any(o.covers(t, direction) for o in self.outages)

    # ------------------------------------------------------------------ running
    def start(self) -> LinkFaultProxy:
        self._thread = threading.Thread(target=self._run, name="linkfault", daemon=True)
        self._thread.start()
        self._ready.wait(5.0)
        return self

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        loop.add_reader(self._vsock.fileno(), self._on_readable, self._vsock, self.down)
        loop.add_reader(self._asock.fileno(), self._on_readable, self._asock, self.up)
        loop.call_soon(self._ready.set)
        try:
            loop.run_forever()
        finally:
            loop.remove_reader(self._vsock.fileno())
            loop.remove_reader(self._asock.fileno())
            loop.close()

    def stop(self) -> None:
        if self._loop is not None and self._thread is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(5.0)
        self._vsock.close()
        self._asock.close()

    def __enter__(self) -> LinkFaultProxy:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # ------------------------------------------------------------------ the data path
    def _on_readable(self, sock: socket.socket, d: _Direction) -> None:
        # drain everything queued: one wake-up per burst of datagrams, not per datagram
        while True:
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return  # e.g. ICMP port unreachable from a peer that is not up yet
            self._ingress(d, data, addr)

    def _ingress(self, d: _Direction, data: bytes, addr) -> None:
        st = d.stats
        wall = time.time()
        st.rx += 1
        st.bytes_rx += len(data)
        if st.last_rx:
            gap = (wall - st.last_rx) * 1e3
            st.rx_gap_max_ms = max(st.rx_gap_max_ms, gap)
            st.rx_gaps_over_100ms += gap > 100.0
        st.last_rx = wall
        msgid = first_msgid(data)
        if msgid != 0:  # MAVSDK sends 1 Hz HEARTBEATs until it is destroyed
            st.last_rx_not_heartbeat = wall
        if d is self.up and msgid in SETPOINT_MSGIDS:
            st.count_setpoint(self.now())
        seq = d.seq_in
        d.seq_in += 1
        if d is self.down:
            if self.vehicle_addr is None or self.vehicle_addr != addr:
                self.vehicle_addr = addr  # the vehicle's source (it may restart on a new port)
            self.watch.feed(data, wall)
            dst, out = self.app_addr, self._asock
            if self.down_transform is not None:
                data = self.down_transform(data)
                if data is None:
                    return
        else:
            if self.vehicle_addr is None:
                st.dropped_no_peer += 1
                return
            dst, out = self.vehicle_addr, self._vsock
        t = self.now()
        if self.outages and self._cut(t, d.name):
            st.count_outage(data, t)
            return
        delays = d.decide()
        if delays is None:
            return
        st.delay_sum_ms += delays[0] * 1e3  # the original's delay (copies counted apart)
        for delay in delays:
            st.delay_max_ms = max(st.delay_max_ms, delay * 1e3)
            if delay <= 0.0:
                self._egress(d, data, out, dst, seq)
            else:
                self._loop.call_later(delay, self._egress, d, data, out, dst, seq)

    def _egress(self, d: _Direction, data: bytes, out: socket.socket, dst, seq: int) -> None:
        st = d.stats
        t = self.now()
        if self.outages and self._cut(t, d.name):
            st.count_outage(data, t)  # in flight when the link went down
            return
        if seq < d.max_seq_out:
            st.reordered += 1
        else:
            d.max_seq_out = seq
        try:
            out.sendto(data, dst)
        except OSError:
            return  # peer not listening (yet): UDP would lose it too
        st.tx += 1
        st.bytes_tx += len(data)
        st.last_tx = time.time()

    def send_to_vehicle(self, data: bytes) -> bool:
        """Inject one datagram into the uplink, faults bypassed (a test's own command, e.g.
        MAV_CMD_INJECT_FAILURE); from the vehicle socket, so the vehicle takes it for the
        app's. Thread-safe. False if the vehicle's address is not known yet."""
        if self.vehicle_addr is None:
            return False
        try:
            self._vsock.sendto(data, self.vehicle_addr)
        except OSError:
            return False
        return True

    def send_to_app(self, data: bytes) -> bool:
        """Inject one datagram into the downlink, faults bypassed, from the app-side socket (the
        app takes it for the vehicle's: a second autopilot on the same link). Thread-safe."""
        try:
            self._asock.sendto(data, self.app_addr)
        except OSError:
            return False
        return True

    # ------------------------------------------------------------------ reporting
    def stats(self) -> dict:
        """Counters per direction, the fault settings, outages and the vehicle watch."""
        return {
            "seed": self.seed, "vehicle_port": self.vehicle_port, "app_addr": list(self.app_addr),
            "vehicle_addr": list(self.vehicle_addr) if self.vehicle_addr else None,
            "elapsed_s": round(self.now(), 3),
            "up": {**self.up.stats.as_dict(), "faults": asdict(self.up_faults)},
            "down": {**self.down.stats.as_dict(), "faults": asdict(self.down_faults)},
            "outages": [asdict(o) for o in self.outages],
            "vehicle": self.watch.snapshot(),
        }

    def summary(self) -> str:
        """One line per direction: in / out / dropped (by cause) / duplicated / reordered."""
        lines = []
        for name, d, what in (("down", self.down, "vehicle -> app"),
                              ("up", self.up, "app -> vehicle")):
            s = d.stats.as_dict()
            lines.append(
                f"{name:4s} ({what}): in {s['rx']}, out {s['tx']}, dropped {s['dropped']} "
                f"({100 * s['loss_rate']:.1f} %: loss {s['dropped_loss']}, burst "
                f"{s['dropped_burst']} in {s['bursts']} bursts, outage {s['dropped_outage']}, "
                f"no peer {s['dropped_no_peer']}), duplicated {s['duplicated']}, reordered "
                f"{s['reordered']}, delay mean {s['delay_mean_ms']:.1f} ms / max "
                f"{s['delay_max_ms']:.1f} ms")
        lines.append(f"up: {setpoint_report(self.up.stats.as_dict())}")
        return "\n".join(lines)


def _check_outage(o: Outage) -> None:
    if not (math.isfinite(o.start) and o.start >= 0.0):
        raise ValueError(f"outage start: expected a time >= 0 s, got {o.start:g}")
    if not (math.isfinite(o.duration) and o.duration > 0.0):
        raise ValueError(f"outage duration: expected > 0 s, got {o.duration:g}")
    if o.direction not in ("both", "up", "down"):
        raise ValueError(f"outage direction: expected both, up or down, got {o.direction!r}")
