"""A simulated safety pilot as PX4 sees one: a ground station with a joystick on the vehicle's
ground-station (GCS) link. It sends HEARTBEAT (MAV_TYPE_GCS) at 1 Hz, MANUAL_CONTROL at 20 Hz
while the joystick is on, and mode / arm / takeoff commands, and it reads the vehicle's
HEARTBEAT (mode, armed) and STATUSTEXT. Used by tests to take over from the app, on the bundled
vehicle and on PX4 SITL alike:

    with Pilot.for_px4(instance) as pilot:        # or Pilot.for_bundled(endpoints)
        pilot.joystick(True)                      # PX4 needs a live joystick for POSCTL
        assert pilot.set_mode("POSCTL") == 0      # MAV_RESULT_ACCEPTED
        assert pilot.wait_mode("POSCTL", 3.0)

How PX4 SITL's GCS link picks its partner (PX4 main 02e73e3b6f48, mavlink_receiver.cpp
receive_thread and mavlink_main.cpp send_finish/init_udp; measured, see tests/e2e):
- instance N binds UDP 18570+N; until a client talks it sends its GCS stream to 127.0.0.1:14550
  (no broadcast: px4-rc.mavlink starts it without -p);
- the first datagram from localhost fixes the partner (address AND port) for the rest of the
  run ("partner IP" in PX4's log; _src_addr_initialized is never reset); from then on every
  reply and stream goes there, while messages from any other address are still obeyed.
So a pilot must not bind 14550 (every PX4 on the host sends there before its partner is
fixed, and a second binder fails): `for_px4` binds a port of its own per instance
(PILOT_PORT_BASE + N), the same every time, so a second Pilot in the same PX4 run gets the
stream the first one fixed. Messages are kept only from `target_system`.

Measured on PX4 SITL (PX4 main 02e73e3b6f48, 2026-12-20; tests/e2e/test_px4_pilot.py):
- MANUAL_CONTROL at 20 Hz, DO_SET_MODE POSCTL mid-offboard: ACK 0, HEARTBEAT POSCTL 0.3 s later,
  held 10 s while the app keeps streaming setpoints; centred sticks hold (< 1 m), x = 600 moved
  it 2.9 m north in 3 s. Hold (AUTO.LOITER) needs no joystick.
- No joystick: POSCTL gets ACK 1 (TEMPORARILY_REJECTED) and "Switching to Position is currently
  not available"; the vehicle stays in OFFBOARD.
- A stick moving in Hold switches to POSCTL, "Pilot took over using sticks" (COM_RC_OVERRIDE
  1: auto modes only, not offboard); a Hold sent within ~0.3 s of centring a stick comes back
  as POSCTL.
- The joystick going silent (COM_RCL_EXCEPT 0: in any mode, Hold and OFFBOARD included): ~1.4 s
  later "Failsafe activated: entering Hold for 5 seconds" (AUTO.LOITER), then "Failsafe
  activated" and AUTO.RTL ("RTL: start return at 493 m (3 m above destination)").
- Geofence (GF_MAX_HOR_DIST 5, GF_ACTION 3): "Geofence: exceeding maximum distance to Home",
  "Failsafe activated: entering Hold for 5 seconds", AUTO.LOITER, then "Failsafe activated",
  AUTO.RTL, "RTL: start return at 501 m (10 m above destination)", climb, fly home at that
  altitude, "RTL: land at destination", "Landing detected", "Disarmed by landing".
- Battery (SIM_BAT_DRAIN 20-40, SIM_BAT_MIN_PCT 1, COM_LOW_BAT_ACT 2 or 3): "Low battery" at
  15 %, "Critical battery" at 7 % (not always: it is a health report and was missing once when
  it followed "Low battery" within 1.6 s), "Failsafe activated: entering Hold for 5 seconds",
  "Emergency battery level" at 5 %, "Failsafe activated", AUTO.LAND. All texts CRITICAL
  (severity 2) but "Emergency battery level" (EMERGENCY, 0).
- After a failsafe landing disarms, PX4 shows the user's intended mode again (OFFBOARD if the
  app still streams setpoints).
- PX4 SITL ran 0.6-0.7x real time on this busy host (PX4 boot time against the wall clock):
  COM_FAIL_ACT_T's 5 s took 7-9 s of wall time. Wait on modes, not on fixed sleeps.
"""

from __future__ import annotations

import math
import socket
import struct
import threading
import time
from collections import deque
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as M

from sim.streams import PX4_AUTO_SUB, PX4_MAIN

#: PX4 SITL instance N's GCS link binds this + N (px4-rc.mavlink)
PX4_GCS_BIND = 18570
#: the pilot of PX4 instance N binds this + N (clear of 14550, which every PX4 sends to before
#: a partner talks, and of PX4's own ports 14280-14600, 18570+, 19410+, 19450+)
PILOT_PORT_BASE = 24550
FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 that forces a disarm (PX4)
MANUAL_RATE_HZ = 20.0
HEARTBEAT_RATE_HZ = 1.0
#: wait this long after a first COMMAND_ACK for a second one: PX4 v1.17dev answers a refused
#: DO_SET_MODE OFFBOARD with ACCEPTED and then TEMPORARILY_REJECTED (sim/vehicle.py)
SECOND_ACK_WAIT = 0.3
#: resend a command this often while no ACK arrived (UDP can lose either packet)
COMMAND_RETRY = 1.0


@dataclass(frozen=True)
class Sticks:
    """MANUAL_CONTROL axes, PX4 convention, each -1000..1000: x pitch (forward +), y roll
    (right +), z throttle 0..1000 (500 centre: hold altitude), r yaw (clockwise +)."""

    x: int = 0
    y: int = 0
    z: int = 500
    r: int = 0


def custom_mode(mode: str) -> tuple[int, int]:
    """'AUTO.LOITER' -> (main 4, sub 3), PX4's px4_custom_mode.h; ValueError for other names."""
    main, _, sub = mode.partition(".")
    if main not in PX4_MAIN or (sub and (main != "AUTO" or sub not in PX4_AUTO_SUB)) or (
            main == "AUTO" and not sub):
        raise ValueError(f"mode: expected one of POSCTL, ALTCTL, OFFBOARD, AUTO.LOITER, "
                         f"AUTO.LAND, AUTO.RTL, ..., got {mode!r}")
    return PX4_MAIN[main], PX4_AUTO_SUB[sub] if sub else 0


def mode_name(custom: int) -> str | None:
    """HEARTBEAT.custom_mode -> 'POSCTL', 'AUTO.LOITER', ...; None for an unknown value."""
    main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
    mains = {v: k for k, v in PX4_MAIN.items()}
    name = mains.get(main)
    if name != "AUTO":
        return name
    subs = {v: k for k, v in PX4_AUTO_SUB.items()}
    return None if sub not in subs else f"AUTO.{subs[sub]}"


class Pilot:
    """A ground station + joystick on one vehicle's GCS link (see the module docstring).

    target_system: the vehicle's MAVLink system id (PX4 SITL instance N: N + 1).
    vehicle_port: the UDP port the vehicle's GCS link binds (where the pilot sends).
    listen_port: the UDP port the pilot binds (0: any free port).
    Thread-safe; use as a context manager (start() / close() otherwise)."""

    def __init__(self, target_system: int, *, vehicle_port: int | None = None,
                 listen_port: int | None = None, host: str = "127.0.0.1",
                 source_system: int = 255, source_component: int = 190) -> None:
        if vehicle_port is None:
            vehicle_port = PX4_GCS_BIND + target_system - 1
        self.target_system = int(target_system)
        self.vehicle_addr = (host, int(vehicle_port))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        try:
            self.sock.bind((host, 0 if listen_port is None else int(listen_port)))
        except OSError as e:
            self.sock.close()
            raise OSError(f"pilot: cannot bind UDP {host}:{listen_port}: {e.strerror}") from None
        self.sock.settimeout(0.1)
        self.listen_port: int = self.sock.getsockname()[1]
        self._mav = M.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self._mav.robust_parsing = True
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._joystick = False
        self._sticks = Sticks()
        self._mode: str | None = None
        self._armed = False
        self._heartbeat_t: float | None = None
        self._home_amsl: float | None = None
        self._acks: deque[tuple[float, int, int]] = deque(maxlen=200)  # (t, command, result)
        self._params: dict[str, float] = {}  # PARAM_VALUE echoes, decoded
        #: (time.monotonic() s, MAV_SEVERITY, text) of every STATUSTEXT from the vehicle
        self.statustexts: list[tuple[float, int, str]] = []
        #: (time.monotonic() s, mode) at every mode change seen in HEARTBEAT (1 Hz on PX4)
        self.mode_changes: list[tuple[float, str | None]] = []
        self.manual_sent = 0
        #: the longest wall-clock gap between two MANUAL_CONTROL sends, s (a host stall longer
        #: than the vehicle's COM_RC_LOSS_T is a joystick loss to it)
        self.manual_max_gap = 0.0

    # --- construction ------------------------------------------------------------------------
    @classmethod
    def for_px4(cls, instance: int, **kw) -> Pilot:
        """The pilot of PX4 SITL instance N: system id N + 1, sends to 18570 + N, binds
        PILOT_PORT_BASE + N (the same port every time: PX4 keeps its first partner)."""
        kw.setdefault("listen_port", PILOT_PORT_BASE + instance)
        return cls(instance + 1, vehicle_port=PX4_GCS_BIND + instance, **kw)

    @classmethod
    def for_bundled(cls, endpoints, **kw) -> Pilot:
        """The pilot of a bundled vehicle (sim.vehicle.Endpoints) started with its GCS link
        (VehicleOptions(gcs=True)): binds the port the vehicle's GCS link sends to."""
        if endpoints.local_gcs_port is None or endpoints.gcs_port is None:
            raise ValueError("for_bundled: the vehicle has no GCS link (VehicleOptions gcs=True)")
        kw.setdefault("listen_port", endpoints.gcs_port)
        return cls(endpoints.system_id, vehicle_port=endpoints.local_gcs_port, **kw)

    def start(self) -> Pilot:
        for name, fn in (("rx", self._rx_loop), ("heartbeat", self._heartbeat_loop),
                         ("manual", self._manual_loop)):
            th = threading.Thread(target=fn, name=f"pilot-{name}-{self.target_system}",
                                  daemon=True)
            th.start()
            self._threads.append(th)
        return self

    def close(self) -> None:
        self._stop.set()
        for th in self._threads:
            th.join(2.0)
        self._threads = []
        self.sock.close()

    def __enter__(self) -> Pilot:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    # --- state from the vehicle ----------------------------------------------------------------
    @property
    def mode(self) -> str | None:
        """The vehicle's mode from its latest HEARTBEAT ('POSCTL', 'AUTO.LOITER', ...)."""
        with self._lock:
            return self._mode

    @property
    def armed(self) -> bool:
        with self._lock:
            return self._armed

    def wait_heartbeat(self, timeout: float = 5.0) -> bool:
        """True once a HEARTBEAT from the vehicle arrived (within timeout s)."""
        with self._cond:
            return self._cond.wait_for(lambda: self._heartbeat_t is not None, timeout)

    def wait_mode(self, mode: str, timeout: float) -> bool:
        """True as soon as HEARTBEAT shows `mode`; False after timeout s."""
        with self._cond:
            return self._cond.wait_for(lambda: self._mode == mode, timeout)

    def wait_armed(self, armed: bool, timeout: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self._armed == armed, timeout)

    def wait_text(self, text: str, timeout: float, since: float | None = None) -> bool:
        """True as soon as a STATUSTEXT containing `text` arrived (at or after time.monotonic()
        `since`, default: any); False after timeout s."""
        def seen() -> bool:
            return any(text in x for t, _, x in self.statustexts
                       if since is None or t >= since)

        with self._cond:
            return self._cond.wait_for(seen, timeout)

    def texts_since(self, t: float) -> list[str]:
        """STATUSTEXT texts received at or after time.monotonic() t."""
        with self._lock:
            return [text for tt, _, text in self.statustexts if tt >= t]

    # --- joystick ------------------------------------------------------------------------------
    def joystick(self, on: bool = True) -> None:
        """Stream MANUAL_CONTROL at 20 Hz (the current sticks) while on."""
        with self._lock:
            self._joystick = bool(on)

    def sticks(self, x: int = 0, y: int = 0, z: int = 500, r: int = 0) -> None:
        """Set the sticks (PX4 convention, see Sticks); they are sent while the joystick is on."""
        for name, v, lo in (("x", x, -1000), ("y", y, -1000), ("z", z, 0), ("r", r, -1000)):
            if not lo <= v <= 1000:
                raise ValueError(f"sticks: {name} expected {lo}..1000, got {v}")
        with self._lock:
            self._sticks = Sticks(int(x), int(y), int(z), int(r))

    # --- commands ------------------------------------------------------------------------------
    def set_mode(self, mode: str, timeout: float = 3.0) -> int:
        """MAV_CMD_DO_SET_MODE with PX4's custom main/sub mode; the MAV_RESULT of the final
        COMMAND_ACK (-1 if none arrived within timeout s)."""
        main, sub = custom_mode(mode)
        return self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                            main, sub, timeout=timeout)

    def arm(self, timeout: float = 3.0) -> int:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=timeout)

    def disarm(self, force: bool = False, timeout: float = 3.0) -> int:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_MAGIC if force else 0,
                            timeout=timeout)

    def takeoff(self, altitude_m: float, timeout: float = 3.0) -> int:
        """MAV_CMD_NAV_TAKEOFF to altitude_m above home (PX4 takes param7 as AMSL; home's AMSL
        altitude comes from GLOBAL_POSITION_INT: alt - relative_alt)."""
        home = self._home()
        alt = math.nan if home is None else home + float(altitude_m)
        return self.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt,
                            timeout=timeout)

    def set_param(self, name: str, value: float, integer: bool = False,
                  timeout: float = 3.0) -> bool:
        """PARAM_SET (PX4's bytewise encoding for an INT32) until PARAM_VALUE echoes `value`;
        True if it did within timeout s (parameters such as SIM_BAT_DRAIN, GF_ACTION or
        COM_LOW_BAT_ACT take effect in flight)."""
        if integer:
            raw = struct.unpack("<f", struct.pack("<i", int(value)))[0]
            ptype, want = M.MAV_PARAM_TYPE_INT32, float(int(value))
        else:
            raw, ptype, want = float(value), M.MAV_PARAM_TYPE_REAL32, float(value)
        end = time.monotonic() + timeout
        with self._cond:
            self._params.pop(name, None)
        while time.monotonic() < end:
            self._send(M.MAVLink_param_set_message(self.target_system, 1, name.encode(), raw,
                                                   ptype))
            with self._cond:
                self._cond.wait_for(lambda: name in self._params, min(0.5, timeout))
                got = self._params.get(name)
            if got is not None and math.isclose(got, want, rel_tol=1e-6, abs_tol=1e-6):
                return True
        return False

    def command(self, cmd: int, *params: float, timeout: float = 3.0) -> int:
        """COMMAND_LONG to the autopilot, resent every COMMAND_RETRY s until an ACK; returns the
        final ACK's result (a second ACK within SECOND_ACK_WAIT s replaces the first), -1 if
        none arrived within timeout s. IN_PROGRESS ACKs are waited through."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        t0 = time.monotonic()
        end = t0 + timeout
        confirmation = 0
        result, t_result = -1, None
        next_send = t0
        while True:
            now = time.monotonic()
            if result < 0 and now >= next_send:
                self._send(M.MAVLink_command_long_message(self.target_system, 1, cmd,
                                                          confirmation, *p))
                confirmation = min(confirmation + 1, 255)
                next_send = now + COMMAND_RETRY
            with self._cond:
                for t, c, r in self._acks:
                    if c == cmd and t >= t0 and r != M.MAV_RESULT_IN_PROGRESS and (
                            t_result is None or t > t_result):
                        result, t_result = r, t
                if t_result is not None and now >= t_result + SECOND_ACK_WAIT:
                    return result
                if now >= end:
                    return result
                self._cond.wait(0.02)

    # --- threads -------------------------------------------------------------------------------
    def set_param_float(self, name: str, value: float, copies: int = 3) -> None:
        """PARAM_SET of a float (MAV_PARAM_TYPE_REAL32) parameter, as a ground station changes
        one in flight (e.g. the fence); fire and forget, sent `copies` times."""
        msg = M.MAVLink_param_set_message(self.target_system, 1, name.encode()[:16],
                                          float(value), M.MAV_PARAM_TYPE_REAL32)
        for _ in range(copies):
            self._send(msg)
            time.sleep(0.02)

    def _send(self, msg) -> None:
        with self._lock:
            buf = msg.pack(self._mav)
            self._mav.seq = (self._mav.seq + 1) % 256
        try:
            self.sock.sendto(buf, self.vehicle_addr)
        except OSError:
            pass  # the vehicle is not up (yet); the next send tries again

    def _heartbeat_loop(self) -> None:
        while not self._stop.is_set():
            self._send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0,
                                                   0, M.MAV_STATE_ACTIVE, 3))
            self._stop.wait(1.0 / HEARTBEAT_RATE_HZ)

    def _manual_loop(self) -> None:
        period = 1.0 / MANUAL_RATE_HZ
        nxt = time.monotonic()
        last: float | None = None
        while not self._stop.is_set():
            with self._lock:
                on, s = self._joystick, self._sticks
            if on:
                self._send(M.MAVLink_manual_control_message(self.target_system, s.x, s.y, s.z,
                                                            s.r, 0))
                self.manual_sent += 1
                now = time.monotonic()
                if last is not None:
                    self.manual_max_gap = max(self.manual_max_gap, now - last)
                last = now
            else:
                last = None
            nxt += period
            delay = nxt - time.monotonic()
            if delay < -0.5:  # stalled: restart the schedule rather than burst
                nxt, delay = time.monotonic(), 0.0
            self._stop.wait(max(delay, 0.0))

    def _rx_loop(self) -> None:
        parser = M.MAVLink(None)
        parser.robust_parsing = True
        while not self._stop.is_set():
            try:
                data, _ = self.sock.recvfrom(65535)
            except (TimeoutError, BlockingIOError):
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            try:
                msgs = parser.parse_buffer(data) or []
            except Exception:
                continue
            for m in msgs:
                if m.get_srcSystem() == self.target_system:
                    self._on_message(m)

    def _on_message(self, m) -> None:
        t = m.get_type()
        now = time.monotonic()
        with self._cond:
            if t == "HEARTBEAT":
                if m.get_srcComponent() != 1 or m.type == M.MAV_TYPE_GCS:
                    return
                mode = mode_name(int(m.custom_mode))
                if mode != self._mode:
                    self.mode_changes.append((now, mode))
                self._mode = mode
                self._armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
                self._heartbeat_t = now
            elif t == "COMMAND_ACK":
                self._acks.append((now, int(m.command), int(m.result)))
            elif t == "STATUSTEXT":
                text = m.text if isinstance(m.text, str) else m.text.decode("utf-8", "replace")
                self.statustexts.append((now, int(m.severity), text.rstrip("\x00")))
            elif t == "PARAM_VALUE":
                name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
                v = float(m.param_value)
                if m.param_type == M.MAV_PARAM_TYPE_INT32:
                    v = float(struct.unpack("<i", struct.pack("<f", v))[0])
                self._params[name.rstrip("\x00")] = v
            elif t == "GLOBAL_POSITION_INT":
                self._home_amsl = (m.alt - m.relative_alt) / 1000.0
            else:
                return
            self._cond.notify_all()

    def _home(self, timeout: float = 2.0) -> float | None:
        """Home's AMSL altitude m (None if no GLOBAL_POSITION_INT within timeout s)."""
        with self._cond:
            self._cond.wait_for(lambda: self._home_amsl is not None, timeout)
            return self._home_amsl
