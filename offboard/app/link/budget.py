"""The link budget: which stream rates to ask for on a link of a given capacity, and whether
the controller can fly on what the vehicle then delivers.

Why it is needed: the app used to ask for 250 Hz ATTITUDE and LOCAL_POSITION_NED on every link.
A UART carries baud/10 bytes/s each way (8N1); at 57600 baud that is 5760 B/s, while 250 Hz of
SET_ATTITUDE_TARGET alone is ~12.8 kB/s, so the uplink queued, setpoints arrived late and the
app failed safe in the air. PX4 on a serial link also budgets its own sending: its mavlink
module sends at most `-r` B/s, by default baud/20 (half the line; mavlink_main.cpp, "use 1/2 of
bandwidth by default"), and scales every stream by one multiplier (update_rate_mult) so that
the streams it has configured fit, including the many an onboard link starts with (HIGHRES_IMU
50 Hz, ODOMETRY 30 Hz, ATTITUDE_QUATERNION 50 Hz, GLOBAL_POSITION_INT 50 Hz ...). So on a
serial link the app (1) switches off the streams it does not read, (2) asks for the rates that
fit PX4's half of the line with margin, (3) measures what arrives, and (4) refuses before
arming, in one line, when that is below what the controller needs.

The lowest telemetry rate the controller runs correctly at: ATTITUDE at MIN_ATTITUDE_HZ =
83.3 Hz = 250/3, an interval of 12 ms (3 steps of the vehicle's 250 Hz estimator: a stream
comes in whole steps, so the rates to be had are the rungs 250, 125, 83.3, 62.5 ... Hz).
offboard/control/timing.py integrates each controller step over the true interval between
samples but caps it at MAX_STEP_PERIODS = 3 nominal 4 ms periods = 12 ms; a longer interval
makes the observer and integrators fall behind by the excess on every step, so at the next rung
down (62.5 Hz, 16 ms) the estimates lose a quarter of every step, not just after a rare gap.
The 20 ms stale limit (config/app/default.yaml stale.cycles = 5 x 4 ms) is the harder floor:
at 50 Hz every sample is stale on arrival; at 83.3 Hz it leaves 8 ms for jitter. A measured
rate counts down to MEASURED_FRACTION of its rung. LOCAL_POSITION_NED may be slower
(MIN_POSITION_HZ = 25 Hz): the runtime holds the newest position between samples and its
stale-position check allows 0.5 s; PX4's own onboard default is 30 Hz, and the translational
loop's time scale (observer eps1 = 0.18 s) spans several samples at 25 Hz.

Uplink: the control loop sends a setpoint per fresh ATTITUDE sample and re-sends the last one
every 6 ms while none is new; on a budgeted link `SetpointFilter` (installed on the link) drops
a re-send of an unchanged setpoint sent less than KEEPALIVE s ago, so the uplink is one
setpoint per telemetry sample (a KEEPALIVE re-send only while none arrives), and PX4's offboard
proof of life (one within COM_OF_LOSS_T = 1 s) is kept by a wide margin.

Frame sizes: MAVLink 2, 10 header + 2 CRC bytes around the payload (trailing zeros are cut in
practice, so the full payload is an upper bound), unsigned.
"""

from __future__ import annotations

import asyncio
import math
import re
import time
from dataclasses import dataclass
from enum import Enum

from offboard.app.link.mavsdk_link import LinkError
from offboard.config import ConfigError

MAVLINK2_OVERHEAD = 12  # bytes: 10 header + 2 CRC
#: full payload lengths (bytes) of the messages in the budget (MAVLink common.xml)
PAYLOAD = {
    "HEARTBEAT": 9, "ATTITUDE": 28, "LOCAL_POSITION_NED": 28,
    # 39 + the thrust_body extension (12), which MAVSDK leaves zero and MAVLink 2 cuts off
    "SET_ATTITUDE_TARGET": 39,
    "SET_ACTUATOR_CONTROL_TARGET": 43, "SET_POSITION_TARGET_LOCAL_NED": 53,
    "ESTIMATOR_STATUS": 42, "TIMESYNC": 18, "SYS_STATUS": 43, "EXTENDED_SYS_STATE": 2,
    "HOME_POSITION": 60, "GLOBAL_POSITION_INT": 28, "GPS_RAW_INT": 52, "BATTERY_STATUS": 54,
    "STATUSTEXT": 54,
}
MSG_ID = {"ATTITUDE": 30, "LOCAL_POSITION_NED": 32, "ESTIMATOR_STATUS": 230,
          "GLOBAL_POSITION_INT": 33, "GPS_RAW_INT": 24}
#: streams PX4 starts on an onboard link that the app does not read (mavlink_main.cpp,
#: MAVLINK_MODE_ONBOARD), switched off (interval -1) on a budgeted link: id -> name
UNUSED_STREAMS = {
    105: "HIGHRES_IMU", 331: "ODOMETRY", 31: "ATTITUDE_QUATERNION", 141: "ALTITUDE",
    74: "VFR_HUD", 62: "NAV_CONTROLLER_OUTPUT", 85: "POSITION_TARGET_LOCAL_NED",
    87: "POSITION_TARGET_GLOBAL_INT", 83: "ATTITUDE_TARGET", 36: "SERVO_OUTPUT_RAW",
    65: "RC_CHANNELS", 290: "ESC_INFO", 291: "ESC_STATUS", 231: "WIND_COV", 254: "DEBUG",
    350: "DEBUG_FLOAT_ARRAY", 250: "DEBUG_VECT", 251: "NAMED_VALUE_FLOAT", 132: "DISTANCE_SENSOR",
    106: "OPTICAL_FLOW_RAD", 360: "ORBIT_EXECUTION_STATUS", 265: "MOUNT_ORIENTATION",
    330: "OBSTACLE_DISTANCE", 111: "TIMESYNC", 241: "VIBRATION", 339: "RAW_RPM",
    147: "BATTERY_STATUS", 2: "SYSTEM_TIME", 380: "TIME_ESTIMATE_TO_TARGET",
}
#: streams kept at a low rate on a budgeted link (MAVSDK reads them): name -> Hz
KEPT_STREAMS = {"GLOBAL_POSITION_INT": 1.0, "GPS_RAW_INT": 1.0}

#: the vehicle's estimator publishes at 250 Hz (PX4 vehicle_attitude; the bundled vehicle's
#: 4 ms step), so a stream it sends has intervals of whole 4 ms steps: the rates that can be
#: had are 250/n Hz, and one asked between two rungs comes out at the slower one
SOURCE_HZ = 250.0
RATE_LADDER = tuple(SOURCE_HZ / n for n in range(1, 11))  # 250, 125, 83.3, ..., 25 Hz
MIN_ATTITUDE_HZ = SOURCE_HZ / 3  # 83.3 Hz: 12 ms intervals, see the module docstring
MIN_POSITION_HZ = SOURCE_HZ / 10  # 25 Hz
#: a measured rate counts as its rung down to this fraction (vCPU stalls, the vehicle's own
#: scheduling: PX4 SITL streams ~200 of 250 Hz asked over UDP)
MEASURED_FRACTION = 0.9
MAX_TELEMETRY_HZ = 250.0  # the control rate: more telemetry than this buys nothing
#: fraction of the capacity the plan may fill (framing gaps, commands, parameter and mission
#: traffic, a GCS sharing the line)
MARGIN = 0.75
#: share of the line PX4 sends by default on a serial link (-r / MAV_x_RATE 0: baud / 20)
PX4_DEFAULT_SHARE = 0.5
#: estimator status on a budgeted link, Hz (the runtime's estimator check; 50 Hz on UDP)
ESTIMATOR_HZ = 5.0
#: always-on downlink besides the planned streams, B/s: HEARTBEAT 1 Hz, SYS_STATUS 5 Hz,
#: EXTENDED_SYS_STATE 5 Hz, HOME_POSITION 0.5 Hz, the kept streams at 1 Hz, STATUSTEXT ~1 Hz,
#: the probe's TIMESYNC replies (20 Hz)
PROBE_HZ = 20.0
#: s: a re-send of an unchanged setpoint sooner than this after the last send is dropped
KEEPALIVE = 0.05
#: s of telemetry measured after asking for the rates
MEASURE_TIME = 2.0
#: a measured ATTITUDE rate below this fraction of the plan is the vehicle sending less than
#: asked (the refusal then names the vehicle's own limit, not the baud)
DELIVERED_FRACTION = 0.7

SETPOINT_MESSAGE = {"rates": "SET_ATTITUDE_TARGET", "actuator": "SET_ACTUATOR_CONTROL_TARGET",
                    "position": "SET_POSITION_TARGET_LOCAL_NED"}


def frame(name: str) -> int:
    """Bytes on the wire of one MAVLink 2 message (upper bound)."""
    return PAYLOAD[name] + MAVLINK2_OVERHEAD


def _fixed_down() -> float:
    return (1 * frame("HEARTBEAT") + 5 * frame("SYS_STATUS") + 5 * frame("EXTENDED_SYS_STATE")
            + 0.5 * frame("HOME_POSITION") + 1 * frame("STATUSTEXT")
            + sum(hz * frame(n) for n, hz in KEPT_STREAMS.items())
            + PROBE_HZ * frame("TIMESYNC") + ESTIMATOR_HZ * frame("ESTIMATOR_STATUS"))


def _fixed_up() -> float:
    return 1 * frame("HEARTBEAT") + PROBE_HZ * frame("TIMESYNC")


class LinkKind(str, Enum):
    SERIAL = "serial"
    NETWORK = "network"  # UDP / TCP: no byte budget (the app's rates as they were)


def serial_baud(url: str) -> int | None:
    """The baud of a MAVSDK serial URL (serial:///dev/ttyAMA0:921600), None for other URLs.
    ConfigError if a serial URL has no baud."""
    if not url.startswith("serial://"):
        return None
    m = re.search(r":(\d+)$", url)
    if not m:
        raise ConfigError(f"--connect {url}: a serial URL ends in :BAUD "
                          "(serial:///dev/ttyAMA0:921600)")
    return int(m.group(1))


@dataclass
class BudgetPlan:
    """Stream rates for one link. Rates Hz, capacities and loads B/s (per direction)."""

    kind: LinkKind
    baud: int | None
    line: float  # B/s each way (inf on a network link)
    vehicle_share: float  # B/s the vehicle may send (PX4: half the line unless configured)
    attitude_hz: float
    position_hz: float
    setpoint_hz: float
    down_load: float
    up_load: float
    output: str = "rates"

    @property
    def fits(self) -> bool:
        return self.attitude_hz >= MIN_ATTITUDE_HZ and self.position_hz >= MIN_POSITION_HZ \
            and self.up_load <= MARGIN * self.line

    def describe(self) -> str:
        if self.kind is LinkKind.NETWORK:
            return (f"link budget: network link, no byte limit: ATTITUDE and LOCAL_POSITION_NED "
                    f"at {self.attitude_hz:g} Hz")
        return (f"link budget: {self.baud} baud = {self.line:.0f} B/s each way (vehicle sends "
                f"<= {self.vehicle_share:.0f} B/s): ATTITUDE {self.attitude_hz:.0f} Hz, "
                f"LOCAL_POSITION_NED {self.position_hz:.0f} Hz, "
                f"{SETPOINT_MESSAGE[self.output]} {self.setpoint_hz:.0f} Hz; down "
                f"{self.down_load:.0f} B/s, up {self.up_load:.0f} B/s (margin {MARGIN:.0%}; "
                f"controller needs ATTITUDE >= {MIN_ATTITUDE_HZ:.1f} Hz, position >= "
                f"{MIN_POSITION_HZ:g} Hz)")

    def refusal(self, measured: tuple[float, float] | None = None) -> str:
        """One line: why the app will not arm on this link."""
        got = ""
        hint = "use a faster baud, e.g. 921600"
        if measured is not None and self.kind is LinkKind.SERIAL and measured[0] < \
                DELIVERED_FRACTION * self.attitude_hz:
            hint = (f"the vehicle sends less than asked: PX4 keeps to baud/20 = "
                    f"{PX4_DEFAULT_SHARE * self.line:.0f} B/s unless MAV_x_RATE (mavlink -r) is "
                    f"set, e.g. {self.line:.0f}")
        if measured is not None:
            got = (f"; measured ATTITUDE {measured[0]:.0f} Hz, LOCAL_POSITION_NED "
                   f"{measured[1]:.0f} Hz")
        return (f"link budget: {self.baud} baud carries {self.line:.0f} B/s each way: at most "
                f"ATTITUDE {self.attitude_hz:.0f} Hz + LOCAL_POSITION_NED "
                f"{self.position_hz:.0f} Hz down and {SETPOINT_MESSAGE[self.output]} "
                f"{self.setpoint_hz:.0f} Hz up ({self.up_load:.0f} B/s) fit{got}; the "
                f"controller needs ATTITUDE >= {MIN_ATTITUDE_HZ:.1f} Hz, LOCAL_POSITION_NED >= "
                f"{MIN_POSITION_HZ:g} Hz: not arming ({hint})")


def plan(url: str, output: str = "rates", vehicle_rate: float | None = None,
         line_baud: int | None = None) -> BudgetPlan:
    """The rates to ask for on `url`. vehicle_rate: B/s the vehicle sends at most on this link
    (PX4: MAV_x_RATE or `-r`; None: the whole line, which PX4 sends only when configured so:
    by default it keeps to half of it, and then the measurement in apply_budget finds less
    than planned and the refusal says to raise MAV_x_RATE). line_baud: budget a network URL as
    the serial line of that baud behind it (mavlink-router between the app and the UART)."""
    baud = serial_baud(url) or line_baud
    if baud is None:
        return BudgetPlan(LinkKind.NETWORK, None, math.inf, math.inf, MAX_TELEMETRY_HZ,
                          MAX_TELEMETRY_HZ, MAX_TELEMETRY_HZ, 0.0, 0.0, output)
    line = baud / 10.0
    share = min(vehicle_rate, line) if vehicle_rate else line
    sp = frame(SETPOINT_MESSAGE[output])
    a, p = frame("ATTITUDE"), frame("LOCAL_POSITION_NED")
    down_room = MARGIN * share - _fixed_down()
    up_room = MARGIN * line - _fixed_up()
    # attitude first (it clocks the controller and, one setpoint per sample, the uplink), the
    # fastest rung that fits both directions with the minimum position rate beside it;
    # position then the fastest rung, at most the attitude rate, in what is left
    fits_att = [hz for hz in RATE_LADDER if hz * sp <= up_room
                and hz * a + MIN_POSITION_HZ * p <= down_room]
    att = fits_att[0] if fits_att else next(
        (hz for hz in RATE_LADDER if hz * sp <= up_room and hz * a <= down_room), 0.0)
    pos = next((hz for hz in RATE_LADDER if hz <= att and att * a + hz * p <= down_room), 0.0)
    setpoint = att  # the keep-alive only runs while no sample arrives
    down = att * a + pos * p + _fixed_down()
    up = setpoint * sp + _fixed_up()
    return BudgetPlan(LinkKind.SERIAL, baud, line, share, att, pos, setpoint, down, up, output)


class SetpointFilter:
    """Installed as the link's send filter: True to send. Drops a re-send of the setpoint last
    sent (same values) less than `keepalive` s after it; a new setpoint always goes."""

    def __init__(self, keepalive: float = KEEPALIVE) -> None:
        self.keepalive = keepalive
        self._last: tuple | None = None
        self._t = -math.inf
        self.sent = 0
        self.dropped = 0

    def __call__(self, values: tuple) -> bool:
        now = time.perf_counter()
        if values == self._last and now - self._t < self.keepalive:
            self.dropped += 1
            return False
        self._last, self._t = values, now
        self.sent += 1
        return True


class LinkBudgetRefused(LinkError):
    """The link cannot carry what the controller needs (str: one line naming baud and rates)."""


@dataclass(frozen=True)
class StreamCount:
    """Where the ATTITUDE and LOCAL_POSITION_NED streams stood at one instant: samples received,
    the wall clock (perf_counter, s) and the vehicle's clock (the newest ATTITUDE's time_boot,
    s; 0 when it sends none)."""

    attitude: int
    position: int
    wall: float
    vehicle: float

    @classmethod
    def of(cls, link) -> StreamCount:
        a = link.attitude.sample
        return cls(link.attitude.seq, link.posvel.seq, time.perf_counter(),
                   a.value.t if a is not None else 0.0)

    def rates_since(self, start: StreamCount) -> tuple[float, float]:
        """(ATTITUDE, LOCAL_POSITION_NED) samples per second of the vehicle's clock since
        `start`. A rate asked with SET_MESSAGE_INTERVAL is in the vehicle's clock: on an
        autopilot it is the wall clock; PX4 SITL's lockstep SIH runs behind it when the host
        is short of CPU (0.65-0.75 x real time on these 2-core machines, their hypervisor
        taking a third of the CPU while PX4 runs), and sends its streams per second of its own
        clock, as it runs its physics, estimator and timeouts. Falls back to the wall clock
        when the vehicle's clock does not advance (time_boot_ms left at 0)."""
        span = self.vehicle - start.vehicle
        wall = self.wall - start.wall
        dt = span if 0.2 * wall < span < 5.0 * wall else wall
        return (self.attitude - start.attitude) / dt, (self.position - start.position) / dt


async def measure_rates(link, seconds: float = MEASURE_TIME) -> tuple[float, float]:
    """ATTITUDE and LOCAL_POSITION_NED samples per second (of the vehicle's clock, see
    StreamCount) arriving over `seconds` s."""
    start = StreamCount.of(link)
    await asyncio.sleep(seconds)
    return StreamCount.of(link).rates_since(start)


async def apply_budget(link, url: str, output: str = "rates", ev=None,
                       vehicle_rate: float | None = None,
                       line_baud: int | None = None) -> BudgetPlan:
    """Ask the vehicle for the rates that fit `url` and check what arrives; what fly calls in
    place of link.set_rates(250). On a network link: link.set_rates(250) as before. On a serial
    link: the unused streams off, ATTITUDE / LOCAL_POSITION_NED / ESTIMATOR_STATUS at the plan's
    rates, the setpoint filter installed, MEASURE_TIME s measured. ev: event callback (one
    line each); line_baud: see plan() (a router's UDP URL in front of a UART). Raises
    LinkBudgetRefused before anything is armed when it cannot fly."""
    say = ev or (lambda _m: None)
    pl = plan(url, output, vehicle_rate, line_baud)
    if pl.kind is LinkKind.NETWORK:
        await link.set_rates(MAX_TELEMETRY_HZ)
        say(pl.describe())
        return pl
    say(pl.describe())
    if not pl.fits:
        raise LinkBudgetRefused(pl.refusal())
    for mid in UNUSED_STREAMS:
        # interval 1e6 / hz = -1 us: "disable" (MAVLink; PX4 stops any negative interval)
        link.request_message_rate(mid, -1e6, copies=1)
        await asyncio.sleep(0.002)  # let the line drain between commands
    for name, hz in KEPT_STREAMS.items():
        link.request_message_rate(MSG_ID[name], hz, copies=1)
    link.request_message_rate(MSG_ID["ATTITUDE"], pl.attitude_hz)
    link.request_message_rate(MSG_ID["LOCAL_POSITION_NED"], pl.position_hz)
    link.request_message_rate(MSG_ID["ESTIMATOR_STATUS"], ESTIMATOR_HZ)
    link.send_filter = SetpointFilter()
    await asyncio.sleep(0.5)  # the requests reach the vehicle, its streams settle
    att, pos = await measure_rates(link)
    say(f"link budget: measured ATTITUDE {att:.0f} Hz, LOCAL_POSITION_NED {pos:.0f} Hz over "
        f"{MEASURE_TIME:g} s (asked {pl.attitude_hz:.0f} / {pl.position_hz:.0f} Hz)")
    if att < MEASURED_FRACTION * MIN_ATTITUDE_HZ or pos < MEASURED_FRACTION * MIN_POSITION_HZ:
        raise LinkBudgetRefused(pl.refusal((att, pos)))
    return pl
