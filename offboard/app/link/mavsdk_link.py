"""The MAVSDK link: connection, newest-sample telemetry, offboard setpoint senders, actions.

This is the ONLY place where MAVSDK's degrees (EulerAngle, AttitudeRate) are converted to and
from the radians used everywhere else.

Telemetry: MAVSDK's asyncio `subscribe_*` generators feed unbounded queues, so a consumer that
falls behind reads ever older samples. Instead each stream here is subscribed with the native
callback (MAVSDK's receive thread) and stored in a `Latest` slot that keeps only the newest
value and its arrival time (time.perf_counter, s). The control loop is woken through the event
loop (call_soon_threadsafe) and always reads the newest sample.

Setpoints: the asyncio wrapper runs every setter through a thread pool (run_in_executor); a
setpoint setter in the C++ core only queues a MAVLink message and returns, so the senders here
call the native plugin directly from the loop, which saves a thread hop (~0.1-0.3 ms) per cycle.
Actions (arm, takeoff, offboard start/stop ...) wait for a COMMAND_ACK and stay async.
"""

from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from offboard.app.authority import Authority
from offboard.types import Measurement

DEG = math.pi / 180.0
#: an ATTITUDE sample older than the newest by less than this (s, vehicle time) is a reordered
#: or duplicated datagram and is dropped; a larger step back is the vehicle's clock restarting
#: (a reboot) and is taken as the new newest
REORDER_WINDOW = 1.0
#: ESTIMATOR_STATUS (MAVLink id 230) rate asked for, Hz: PX4 streams it at 1 Hz on the onboard
#: link by default, too slow to leave offboard within 1 s of the estimate going invalid
ESTIMATOR_STATUS_HZ = 50.0
ESTIMATOR_STATUS_ID = 230
MAV_CMD_SET_MESSAGE_INTERVAL = 511
#: HEARTBEAT rate asked for, Hz: the mode decides who is in charge (offboard.app.authority). PX4
#: SITL (main 2026-03) ignores the request (1.01 s median between HEARTBEATs in a flight.tlog);
#: the bundled vehicle sends one at every mode change. Kept for autopilots that honour it
HEARTBEAT_HZ = 10.0
HEARTBEAT_ID = 0
#: CURRENT_MODE (MAVLink 436, PX4 >= 1.15): the same custom mode as HEARTBEAT's, which the
#: authority also reads; asked for at this rate, Hz. On PX4 SITL the app then knew of a pilot's
#: switch 0.05-0.07 s after it was sent, against 0.14-0.27 s from HEARTBEATs alone
#: (examples/takeover_latency.py)
CURRENT_MODE_ID = 436
CURRENT_MODE_HZ = 20.0
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
#: PX4 custom_mode: main mode (bits 16-23) and AUTO sub mode (bits 24-31) -> PX4 mode names
PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 5: "ACRO", 6: "OFFBOARD",
                  7: "STABILIZED", 8: "RATTITUDE"}
PX4_AUTO_MODES = {1: "AUTO.READY", 2: "AUTO.TAKEOFF", 3: "AUTO.LOITER", 4: "AUTO.MISSION",
                  5: "AUTO.RTL", 6: "AUTO.LAND", 8: "AUTO.FOLLOW_TARGET", 9: "AUTO.PRECLAND"}


def px4_mode_name(custom_mode: int) -> str:
    """PX4 mode name of a HEARTBEAT custom_mode ("UNKNOWN(m.s)" when not a PX4 mode)."""
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    if main == 4:
        return PX4_AUTO_MODES.get(sub, f"UNKNOWN(4.{sub})")
    return PX4_MAIN_MODES.get(main, f"UNKNOWN({main}.{sub})")


def decode_fields(fields_json: str) -> dict | None:
    """A MavlinkDirect message's fields (MAVSDK 4.1 delivers each as one JSON string), None if
    malformed. The Python half of every on_message() delivery (offboard bench times it)."""
    try:
        return json.loads(fields_json)
    except ValueError:
        return None


class LinkError(Exception):
    """Connection or action failure; str() is one line for the user."""


@dataclass
class Sample:
    """One telemetry value with its arrival time (perf_counter, s) and a sequence number."""

    value: Any
    t_arrival: float
    seq: int


class Latest:
    """Newest sample of one stream. put() runs on MAVSDK's thread; readers run on the loop.

    A single attribute assignment of an immutable Sample is atomic under the GIL, so readers
    never see a torn value."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.sample: Sample | None = None
        self._seq = 0
        self._listeners: list[tuple[asyncio.AbstractEventLoop, Any]] = []

    def put(self, value: Any) -> None:
        self._seq += 1
        self.sample = Sample(value, time.perf_counter(), self._seq)
        for loop, cb in self._listeners:
            try:
                loop.call_soon_threadsafe(cb, self.name)
            except RuntimeError:  # loop closed during shutdown
                pass

    def listen(self, loop: asyncio.AbstractEventLoop, cb) -> None:
        self._listeners.append((loop, cb))

    @property
    def seq(self) -> int:
        return self.sample.seq if self.sample else 0

    def age(self, now: float | None = None) -> float:
        """Seconds since the newest sample arrived (inf if none yet)."""
        if self.sample is None:
            return math.inf
        return (time.perf_counter() if now is None else now) - self.sample.t_arrival


@dataclass
class Attitude:
    """Euler attitude from ATTITUDE: t vehicle time s (time_boot), euler (phi, theta, psi) rad."""

    t: float
    euler: tuple[float, float, float]


@dataclass
class EstimatorStatus:
    """ESTIMATOR_STATUS: flags (ESTIMATOR_STATUS_FLAGS bits; PX4 sets POS_HORIZ_REL exactly
    when its local position is valid, vehicle_local_position.xy_valid), horizontal position
    accuracy m (1-sigma)."""

    flags: int
    pos_horiz_accuracy: float


@dataclass
class PosVel:
    """LOCAL_POSITION_NED: position m, velocity m/s, NED."""

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]


_MODES = {  # mavsdk FlightMode enum names -> PX4 mode names used in our logs / autopilot
    "HOLD": "AUTO.LOITER", "TAKEOFF": "AUTO.TAKEOFF", "LAND": "AUTO.LAND",
    "OFFBOARD": "OFFBOARD", "POSCTL": "POSCTL", "ALTCTL": "ALTCTL", "MISSION": "AUTO.MISSION",
    "RETURN_TO_LAUNCH": "AUTO.RTL", "READY": "AUTO.READY", "MANUAL": "MANUAL",
    "STABILIZED": "STABILIZED", "ACRO": "ACRO", "UNKNOWN": "UNKNOWN",
}


class MavsdkLink:
    """One vehicle through MAVSDK 4 (native binding). Create with `await MavsdkLink.connect()`."""

    def __init__(self) -> None:
        self.attitude = Latest("attitude")
        self.posvel = Latest("posvel")
        self.rates = Latest("rates")
        self.armed = Latest("armed")
        self.in_air = Latest("in_air")
        self.landed_state = Latest("landed_state")
        self.flight_mode = Latest("flight_mode")
        self.health = Latest("health")
        self.estimator = Latest("estimator")  # None until the autopilot sends ESTIMATOR_STATUS
        self.connected = Latest("connected")
        self.battery = Latest("battery")  # (remaining 0..1 or nan, voltage V or nan)
        #: who is in charge (offboard.app.authority): fed by every HEARTBEAT, asked before every
        #: command and setpoint
        self.authority = Authority(texts=lambda: [(t, txt) for t, _, txt in
                                                  list(self.status_texts)])
        self.setpoints_blocked = 0  # setpoints not sent because the app had yielded
        self.out_of_order = 0  # ATTITUDE samples dropped as older than the newest
        self._clock_seen = False  # an ATTITUDE with time_boot_ms > 0 has arrived
        self.probe = None  # offboard.app.link.probe.LinkProbe once start_probe() was called
        self.send_filter = None  # offboard.app.link.budget.SetpointFilter on a budgeted link
        self.status_texts: deque[tuple[float, str, str]] = deque(maxlen=200)
        self.mavsdk_log: deque[tuple[float, str, str]] = deque(maxlen=200)
        self._lock = threading.Lock()
        self.url = ""
        self.mavsdk = None
        self.system = None
        self._handles: list[Any] = []

    # ------------------------------------------------------------------ connection
    @classmethod
    async def connect(cls, url: str, timeout: float = 10.0, quiet: bool = True) -> MavsdkLink:
        """Open `url` (MAVSDK form: udpin://0.0.0.0:14540, serial:///dev/ttyAMA0:921600,
        tcpout://HOST:PORT) and wait up to timeout s for an autopilot. Raises LinkError."""
        from mavsdk.asyncio import Mavsdk, MavsdkConnectionError

        from offboard.app.link.identity import identity_configuration

        link = cls()
        link.url = url
        link._install_log_hook(quiet)
        cfg = identity_configuration()  # offboard.app.link.identity: onboard computer by default
        link.mavsdk = Mavsdk(cfg)
        try:
            await link.mavsdk.add_any_connection(url)
        except MavsdkConnectionError as e:
            link.close()
            reason = str(e).split(":")[-1].strip()
            raise LinkError(f"cannot open {url!r}: {reason}") from None
        system = await link.mavsdk.first_autopilot(timeout)
        if system is None:
            link.close()
            raise LinkError(f"no autopilot heard on {url} within {timeout:g} s")
        link.system = system
        link._make_plugins()
        link._subscribe()
        return link

    def _install_log_hook(self, quiet: bool) -> None:
        """Keep MAVSDK's console chatter out of the dashboard: record it, print nothing."""
        from mavsdk import LogLevel, log_subscribe

        def hook(level, message, file, line) -> bool:
            self.mavsdk_log.append((time.perf_counter(), level.name, message))
            return quiet or level < LogLevel.WARN

        log_subscribe(hook)

    def _make_plugins(self) -> None:
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.offboard import OffboardAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
        from mavsdk.plugins.offboard import (
            ActuatorControl,
            ActuatorControlGroup,
            AttitudeRate,
            OffboardError,
        )

        self.telemetry = TelemetryAsync(self.system)
        self.action = ActionAsync(self.system)
        self.offboard = OffboardAsync(self.system)
        from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage

        self._tel = self.telemetry._plugin  # native plugins: callbacks and direct setters
        self._off = self.offboard._plugin
        self._direct = MavlinkDirect(self.system._system)
        self._MavlinkMessage = MavlinkMessage
        self._target = self.system._system.get_system_id()
        self._t0 = time.perf_counter()
        self._actuator_primed = False
        self._ActuatorControl = ActuatorControl
        self._ActuatorControlGroup = ActuatorControlGroup
        self._AttitudeRate = AttitudeRate
        self._OffboardError = OffboardError

    def _subscribe(self) -> None:
        tel = self._tel

        def on_att(e) -> None:
            t = e.timestamp_us * 1e-6
            last = self.attitude.sample
            if last is not None and 0.0 < t <= last.value.t and \
                    last.value.t - t < REORDER_WINDOW:
                # older than what we have (a reordered or duplicated datagram): "newest
                # sample" means newest in vehicle time, or the controller steps back in time
                self.out_of_order += 1
                return
            self.attitude.put(Attitude(t, (e.roll_deg * DEG, e.pitch_deg * DEG,
                                           e.yaw_deg * DEG)))

        def on_pv(pv) -> None:
            p, v = pv.position, pv.velocity
            self.posvel.put(PosVel((p.north_m, p.east_m, p.down_m),
                                   (v.north_m_s, v.east_m_s, v.down_m_s)))

        def on_rates(w) -> None:
            self.rates.put((w.roll_rad_s, w.pitch_rad_s, w.yaw_rad_s))

        def on_text(st) -> None:
            self.status_texts.append((time.perf_counter(), st.type.name, st.text))

        subs = [
            (tel.subscribe_attitude_euler, on_att),
            (tel.subscribe_position_velocity_ned, on_pv),
            (tel.subscribe_attitude_angular_velocity_body, on_rates),
            (tel.subscribe_armed, lambda a: self.armed.put(bool(a))),
            (tel.subscribe_in_air, lambda a: self.in_air.put(bool(a))),
            (tel.subscribe_landed_state, lambda s: self.landed_state.put(s.name)),
            (tel.subscribe_flight_mode, lambda m: self.flight_mode.put(_MODES.get(m.name,
                                                                                   m.name))),
            (tel.subscribe_health, lambda h: self.health.put(h)),
            (tel.subscribe_status_text, on_text),
            (tel.subscribe_battery, lambda b: self.battery.put(
                (b.remaining_percent / 100.0, b.voltage_v))),
        ]
        # MAVSDK's callbacks receive (data, user_data)
        for sub, cb in subs:
            self._handles.append(sub(lambda d, _ud, cb=cb: cb(d)))
        # ESTIMATOR_STATUS has no MAVSDK telemetry stream (its Health is built from SYS_STATUS
        # and stayed "local position ok" for 10 s after PX4's EKF had declared it invalid)
        self._handles.append(self._direct.subscribe_message(
            "ESTIMATOR_STATUS", lambda m, _ud=None: self._on_estimator(m)))
        self._handles.append(self._direct.subscribe_message(
            "TIMESYNC", lambda m, _ud=None: self._on_timesync(m)))
        self._handles.append(self._direct.subscribe_message(
            "HEARTBEAT", lambda m, _ud=None: self._on_heartbeat(m)))
        self._handles.append(self._direct.subscribe_message(
            "CURRENT_MODE", lambda m, _ud=None: self._on_current_mode(m)))
        sysn = self.system._system
        self._handles.append(sysn.subscribe_is_connected(
            lambda c, _ud=None: self.connected.put(bool(c))))
        self.connected.put(True)

    def _on_estimator(self, m) -> None:
        if m.system_id != self._target or m.component_id != 1:
            return  # another system's (or a companion's) estimator is not the one flying us
        try:
            d = json.loads(m.fields_json)
            flags = int(d["flags"])
            acc = float(d.get("pos_horiz_accuracy") or math.nan)
        except (ValueError, KeyError, TypeError):
            return  # malformed: the autopilot's next one will tell
        self.estimator.put(EstimatorStatus(flags, acc))

    def _on_heartbeat(self, m) -> None:
        """The autopilot's HEARTBEAT (ours: system id and component 1) -> the authority."""
        if m.system_id != self._target or m.component_id != 1:
            return  # a ground station, a companion or another vehicle on the same link
        try:
            d = json.loads(m.fields_json)
            base, custom = int(d["base_mode"]), int(d["custom_mode"])
        except (ValueError, KeyError, TypeError):
            return
        if not base & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return
        armed = bool(base & MAV_MODE_FLAG_SAFETY_ARMED)
        self.authority.on_heartbeat(px4_mode_name(custom), armed)

    def _on_current_mode(self, m) -> None:
        """CURRENT_MODE: the mode between HEARTBEATs (armed as the last HEARTBEAT said)."""
        if m.system_id != self._target or m.component_id != 1 or self.authority.armed is None:
            return
        try:
            d = json.loads(m.fields_json)
            custom, intended = int(d["custom_mode"]), int(d.get("intended_custom_mode") or 0)
        except (ValueError, KeyError, TypeError):
            return
        if custom:
            self.authority.on_heartbeat(px4_mode_name(custom), bool(self.authority.armed),
                                        intended=px4_mode_name(intended) if intended else None)

    def _on_timesync(self, m) -> None:
        probe = self.probe
        if probe is None or m.system_id != self._target:
            return
        try:
            d = json.loads(m.fields_json)
            if int(d["tc1"]) != 0:  # an answer (tc1 = 0 is the autopilot's own request)
                probe.on_reply(int(d["ts1"]))
        except (ValueError, KeyError, TypeError):
            return

    def start_probe(self, probe) -> None:
        """Round-trip probes from now on (offboard.app.link.probe.LinkProbe); send_probe() sends
        the ones that are due."""
        self.probe = probe

    def send_probe(self, now: float) -> None:
        """A TIMESYNC request (tc1 = 0) if the probe is due (now: perf_counter s)."""
        ts1 = self.probe.due(now) if self.probe is not None else None
        if ts1 is None:
            return
        f = (f'{{"tc1": 0, "ts1": {ts1}, "target_system": {self._target}, '
             f'"target_component": 1}}')
        self._direct.send_message(self._MavlinkMessage("TIMESYNC", 0, 0, self._target, 1, f))

    # ------------------------------------------------------------------ telemetry
    def listen(self, loop: asyncio.AbstractEventLoop, cb, streams=("attitude", "posvel")) -> None:
        for name in streams:
            getattr(self, name).listen(loop, cb)

    async def set_rates(self, hz: float) -> None:
        """Ask for attitude, angular velocity and local position at hz (SET_MESSAGE_INTERVAL),
        each request re-sent if unanswered (_act: burst loss in the fault campaign lost all of
        MAVSDK's own retries of one and the app gave up here)."""
        for f in (self.telemetry.set_rate_attitude_euler,
                  self.telemetry.set_rate_position_velocity_ned):
            await self._act(f"setting the telemetry rate to {hz:g} Hz", lambda f=f: f(hz),
                            flight=False)
        self.request_message_rate(ESTIMATOR_STATUS_ID, ESTIMATOR_STATUS_HZ)
        self.request_message_rate(HEARTBEAT_ID, HEARTBEAT_HZ)
        self.request_message_rate(CURRENT_MODE_ID, CURRENT_MODE_HZ)

    def on_message(self, name: str, cb) -> None:
        """Call cb(fields: dict) on MAVSDK's receive thread for every `name` message (MAVLink
        name, e.g. "SERVO_OUTPUT_RAW") from the autopilot (our system, component 1); for
        messages MAVSDK has no telemetry stream for. A malformed one is dropped."""

        def hook(m, _ud=None) -> None:
            if m.system_id != self._target or m.component_id != 1:
                return
            fields = decode_fields(m.fields_json)
            if fields is not None:
                cb(fields)

        self._handles.append(self._direct.subscribe_message(name, hook))

    def request_message_rate(self, msg_id: int, hz: float, copies: int = 3) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL for msg_id at hz, fire and forget (sent `copies` times:
        a lossy link may eat one; an autopilot without the message ignores it)."""
        f = json.dumps({"target_system": self._target, "target_component": 1,
                        "command": MAV_CMD_SET_MESSAGE_INTERVAL, "confirmation": 0,
                        "param1": msg_id, "param2": 1e6 / hz, "param3": 0, "param4": 0,
                        "param5": 0, "param6": 0, "param7": 0})
        for _ in range(copies):
            self._direct.send_message(self._MavlinkMessage("COMMAND_LONG", 0, 0, self._target,
                                                           1, f))

    def measurement(self, with_rates: bool = True) -> Measurement | None:
        """Newest sample as a Measurement (t = vehicle time of the attitude sample, s)."""
        a, pv = self.attitude.sample, self.posvel.sample
        if a is None or pv is None:
            return None
        r = self.rates.sample
        # vehicle time of the sample; an autopilot that leaves time_boot_ms at 0 gets the
        # arrival time (the mission clock must advance either way). A 0 after real times is
        # that clock restarting (a reboot, or a second autopilot just booted), not such an
        # autopilot: keep it, so the clock check sees it go back
        if a.value.t > 0.0:
            self._clock_seen = True
        t = a.value.t if (a.value.t > 0.0 or self._clock_seen) else a.t_arrival
        return Measurement(t, np.array(pv.value.position), np.array(a.value.euler),
                           velocity=np.array(pv.value.velocity),
                           body_rates=np.array(r.value) if (with_rates and r) else None)

    def value(self, name: str, default: Any = None) -> Any:
        s = getattr(self, name).sample
        return default if s is None else s.value

    def position_ok(self) -> bool:
        h = self.value("health")
        pv = self.posvel.sample
        ok = True if h is None else bool(getattr(h, "is_local_position_ok", True))
        return ok and pv is not None and all(math.isfinite(x) for x in pv.value.position)

    async def get_params(self, names, timeout: float = 5.0, int_only: bool = False
                         ) -> dict[str, float]:
        """Read parameters by name (PARAM_REQUEST_READ through MAVSDK's Param plugin). A name
        the autopilot does not know is left out; int parameters are returned as float.
        int_only: ask as INT32 only. A name unknown to a PX4 up to v1.16 costs MAVSDK's 3 s
        timeout per getter tried (PX4 stays silent; PX4 main answers PARAM_ERROR at once), and
        MAVSDK handles one read at a time, so a reader of int parameters that may be missing
        passes int_only (one timeout, not two). timeout s: a guard above MAVSDK's own 3 s, so
        MAVSDK answers first (at 3 s the guard fired first, left the blocking call running in
        its executor thread, and a close() right after hung that thread and asyncio.run)."""
        from mavsdk.asyncio.plugins.param import ParamAsync

        if getattr(self, "_param", None) is None:
            self._param = ParamAsync(self.system)
        getters = ((self._param.get_param_int,) if int_only else
                   (self._param.get_param_float, self._param.get_param_int))
        out: dict[str, float] = {}
        for n in names:
            for get in getters:
                try:
                    out[n] = float(await asyncio.wait_for(get(n), timeout))
                    break
                except Exception:  # noqa: BLE001 - wrong type or unknown: try the next / skip
                    continue
        return out

    # ------------------------------------------------------------------ setpoints
    def send_actuator(self, controls) -> None:
        """Group 0 of SET_ACTUATOR_CONTROL_TARGET: (roll, pitch, yaw in [-1,1], thrust [0,1]).

        MAVSDK 4.1's Offboard.set_actuator_control only stores the value and re-arms its 20 Hz
        resend timer (unlike set_attitude_rate it does not send at once), so at 250 Hz the
        timer never fires and almost nothing goes out. The message is therefore sent here
        through MavlinkDirect on every call. The Offboard plugin is given an actuator setpoint
        with no groups once (MAVSDK needs a setpoint for offboard start; with no groups its
        resend timer sends nothing, so no stale value is ever interleaved with ours)."""
        if self._blocked():
            return
        if not self._actuator_primed:
            self._off.set_actuator_control(self._ActuatorControl([]))
            self._actuator_primed = True
        c = [float(x) for x in controls[:4]]
        if self.send_filter is not None and not self.send_filter(tuple(c)):
            return  # an unchanged re-send the link budget has no room for
        t_us = int((time.perf_counter() - self._t0) * 1e6)
        fields = (f'{{"time_usec": {t_us}, "group_mlx": 0, "target_system": {self._target}, '
                  f'"target_component": 1, "controls": [{c[0]!r}, {c[1]!r}, {c[2]!r}, '
                  f'{c[3]!r}, 0.0, 0.0, 0.0, 0.0]}}')
        self._direct.send_message(self._MavlinkMessage(
            "SET_ACTUATOR_CONTROL_TARGET", 0, 0, self._target, 1, fields))

    def send_rates(self, body_rates_rad_s, thrust: float) -> None:
        """SET_ATTITUDE_TARGET body rates (rad/s here, deg/s to MAVSDK) + thrust in [0, 1]."""
        if self._blocked():
            return
        p, q, r = (float(x) / DEG for x in body_rates_rad_s)
        if self.send_filter is not None and not self.send_filter((p, q, r, float(thrust))):
            return  # an unchanged re-send the link budget has no room for
        self._off.set_attitude_rate(self._AttitudeRate(p, q, r, float(thrust)))

    # ------------------------------------------------------------------ autopilot identity
    async def autopilot_version(self, timeout: float = 3.0) -> tuple[int, int, int] | None:
        """Flight software (major, minor, patch) from AUTOPILOT_VERSION (MAVSDK Info plugin),
        or None when the autopilot did not report one within timeout s.

        MAVSDK requests AUTOPILOT_VERSION on connect; until the answer is in, get_version()
        raises InformationNotReceivedYet, so poll (every 0.1 s) instead of failing at once."""
        from mavsdk.asyncio.plugins.info import InfoAsync, InfoError

        info = InfoAsync(self.system)
        t_end = time.perf_counter() + timeout
        while True:
            try:
                v = await info.get_version()
            except InfoError:
                v = None
            if v is not None and (v.flight_sw_major, v.flight_sw_minor,
                                  v.flight_sw_patch) != (0, 0, 0):
                return (int(v.flight_sw_major), int(v.flight_sw_minor),
                        int(v.flight_sw_patch))
            if time.perf_counter() >= t_end:
                return None
            await asyncio.sleep(0.1)

    def watch_arming_checks(self) -> None:
        """Start collecting PX4's health-and-arming-checks report (MAVSDK's Events plugin first
        fetches PX4's events metadata by MAVLink FTP, ~1 s on UDP)."""
        from mavsdk.asyncio.plugins.events import EventsAsync

        if getattr(self, "_events", None) is None:
            self._events = EventsAsync(self.system)

    async def arming_problems(self, timeout: float = 2.0) -> list[str] | None:
        """PX4's own reasons it will not arm in its current mode, as QGroundControl shows them
        (its health-and-arming-checks report: MAVLink events, MAVSDK Events plugin); [] when
        that report says it can arm; None when the autopilot sends no such report within
        timeout s (the bundled vehicle, older PX4, a link that drops the events metadata)."""
        from mavsdk.asyncio.plugins.events import EventsError

        self.watch_arming_checks()
        t_end = time.perf_counter() + timeout
        while True:
            try:
                report = await self._events.get_health_and_arming_checks_report()
                break
            except EventsError:  # NOT_AVAILABLE until the first report (and metadata) is in
                if time.perf_counter() >= t_end:
                    return None
                await asyncio.sleep(0.1)
        mode = report.current_mode_intention
        if mode.can_arm_or_run:
            return []
        # which problem blocks arming is not marked (PX4 measured: "No manual control input"
        # blocks Position mode at log level warning): name every warning or worse (MAVLink log
        # levels 0 emergency .. 4 warning), else all of them
        worst = [p.message for p in mode.problems if int(p.log_level) <= 4]
        return worst or [p.message for p in mode.problems]

    def send_position(self, position, velocity, acceleration, yaw: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED: NED position m, velocity m/s, acceleration m/s^2,
        yaw rad (deg to MAVSDK); PX4's position controller takes all three as setpoint and
        feed-forward."""
        from mavsdk.plugins.offboard import AccelerationNed, PositionNedYaw, VelocityNedYaw

        if self._blocked():
            return
        yd = float(yaw) / DEG
        p, v, a = ([float(x) for x in vec] for vec in (position, velocity, acceleration))
        self._off.set_position_velocity_acceleration_ned(
            PositionNedYaw(p[0], p[1], p[2], yd), VelocityNedYaw(v[0], v[1], v[2], yd),
            AccelerationNed(a[0], a[1], a[2]))

    def end_setpoint_stream(self) -> None:
        """Stop MAVSDK's own 20 Hz re-send of the last setpoint without a command: it is
        given an actuator setpoint with no groups, which its re-send timer sends nothing for.
        After the app has left OFFBOARD by Land (no offboard stop) or yielded, a stale stream
        would keep offboard available, and PX4 goes back to OFFBOARD by itself when its own
        failsafe ends (measured: PX4 SITL after a GPS-loss landing, just before disarm)."""
        if getattr(self, "_off", None) is None:
            return
        self._off.set_actuator_control(self._ActuatorControl([]))
        self._actuator_primed = False  # a later actuator setpoint primes it again

    def _blocked(self) -> bool:
        """A setpoint after a takeover is not sent (counted): the app no longer flies. (Before
        the app holds authority they are: a pilot start streams them as proof of life.)"""
        if self.authority.takeover is None:
            return False
        self.setpoints_blocked += 1
        return True

    # ------------------------------------------------------------------ actions
    async def _act(self, what: str, call, repeat: bool = True, attempts: int = 3,
                   lost: tuple[str, ...] = ("TIMEOUT",), flight: bool = True) -> None:
        """Send a MAVSDK command (call: a function returning its coroutine). With repeat, one
        whose result says it was lost (`lost`: TIMEOUT, MAVSDK's own retries all lost, as on a
        bursty radio) is sent again, up to `attempts` in all: only for commands harmless to
        repeat. flight: a command that acts on the vehicle's flight (mode, arm, takeoff,
        land): sent only while the app holds authority (AuthorityYielded otherwise), each
        attempt asked again."""
        for n in range(1, attempts + 1):
            if flight:
                self.authority.check(what)
            try:
                await call()
                return
            except Exception as e:  # ActionError / OffboardError carry the MAVSDK result
                res = getattr(e, "result", None)
                reason = res.name if res is not None else str(e)
                if not repeat or reason not in lost or n == attempts:
                    tries = f" ({n} attempts)" if n > 1 else ""
                    raise LinkError(f"{what} failed{tries}: {reason}") from None

    async def arm(self) -> None:
        await self._act("arm", self.action.arm)

    async def disarm(self) -> None:
        await self._act("disarm", self.action.disarm)

    async def kill(self) -> None:
        """Force disarm (MAV_CMD_COMPONENT_ARM_DISARM, param2 21196): the motors stop at once,
        in the air too. Only for a vehicle that is already down (offboard.app.flight)."""
        await self._act("kill (force disarm)", self.action.kill)

    async def takeoff(self, altitude: float) -> None:
        alt = float(altitude)
        # a parameter set (MIS_TAKEOFF_ALT) whose PARAM_VALUE echo was lost is PARAMETER_ERROR
        # (seen at 30 % loss each way); setting it again is harmless
        await self._act("set takeoff altitude", lambda: self.action.set_takeoff_altitude(alt),
                        lost=("TIMEOUT", "PARAMETER_ERROR"))
        await self._act("takeoff", self.action.takeoff)

    async def land(self) -> None:
        await self._act("land", self.action.land)

    async def hold(self) -> None:
        await self._act("hold", self.action.hold)

    # offboard start / stop are not repeated here: the control loop owns their failure (a
    # rejected start is a failsafe; a stop lost in a dead link ends at link_lost_time)
    async def start_offboard(self) -> None:
        await self._act("offboard start", self.offboard.start, repeat=False)

    async def stop_offboard(self) -> None:
        """Leave offboard; MAVSDK commands AUTO.LOITER (PX4 Hold)."""
        await self._act("offboard stop", self.offboard.stop, repeat=False)

    # ------------------------------------------------------------------ teardown
    def close(self) -> None:
        try:
            from mavsdk import log_unsubscribe

            log_unsubscribe()
        except Exception:  # noqa: BLE001
            pass
        if self.mavsdk is not None:
            self.mavsdk.destroy()
            self.mavsdk = None
