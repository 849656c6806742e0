"""One conformance scenario for any PX4-class vehicle: what a MAVLink client sees.

Run against the bundled vehicle and against PX4 SITL, compare the two results with
`compare(a, b)`: where they disagree, PX4 is right (the bundled vehicle is our model of it).

    python -m tools.conformance --connect udpin://0.0.0.0:14544          # a running vehicle
    python -m tools.conformance --bundled                                  # spawn the bundled one
    python -m tools.conformance --bundled --connect udpin://0.0.0.0:14544 # both, side by side

The scenario (pymavlink only, so the client sends exactly what it says, nothing re-sent behind
its back; the commands are the ones MAVSDK sends for the same actions, see DESIGN.md):
  1. connect, wait for the vehicle to be ready to arm (SYS_STATUS pre-arm bit), read the mode it
     sits in on the ground and the parameters the later steps depend on (PARAM protocol);
  2. MAVLink FTP: OpenFileRO "@PARAM/param.pck" (what MAVProxy asks first) and ListDirectory "/"
     -> reply time, ACK/NAK and the NAK error code;
  3. SET_MESSAGE_INTERVAL for ATTITUDE and LOCAL_POSITION_NED at 50, 100, 250 Hz -> received rate;
  4. DO_SET_MODE offboard with no setpoint ever sent, disarmed -> COMMAND_ACK and the mode shown
     (PX4 accepts any mode while disarmed, as the user's intention), then arm (refused: its
     pre-arm check wants the offboard signal), then back to Hold;
  5. arm on the ground, takeoff to MIS_TAKEOFF_ALT -> ACKs, time until the vehicle holds; then
     offboard with still no setpoint ever sent, in flight -> must be refused;
  6. one SET_POSITION_TARGET_LOCAL_NED then DO_SET_MODE offboard (MAVSDK's own example) -> ACK;
     stream setpoints for `stream_s`, stop -> time until HEARTBEAT leaves OFFBOARD, and the modes
     that follow (COM_OF_LOSS_T, COM_OBL_RC_ACT, COM_FAIL_ACT_T);
  7. MAV_CMD_NAV_LAND -> ACK, time to landed (EXTENDED_SYS_STATE), then to disarmed (HEARTBEAT).
Times are wall-clock seconds measured at the client (time.monotonic). Modes come from HEARTBEAT,
which PX4 sends at 1 Hz: a mode change is seen up to 1 s after it happened there.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import struct
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as M

from sim.streams import mode_from_px4

__all__ = ["ConformanceResult", "Check", "run_scenario", "compare", "expectations", "table",
           "FTP_OPCODES", "FTP_ERRORS", "RATES_HZ", "PilotConformance", "run_pilot_scenario",
           "pilot_expectations", "compare_pilot"]

#: Stream rates asked for with SET_MESSAGE_INTERVAL, Hz.
RATES_HZ = (50, 100, 250)
RATE_MESSAGES = ("ATTITUDE", "LOCAL_POSITION_NED")
#: MAVLink FTP opcodes and NAK error codes (https://mavlink.io/en/services/ftp.html).
FTP_OPCODES = {0: "None", 1: "TerminateSession", 2: "ResetSessions", 3: "ListDirectory",
               4: "OpenFileRO", 5: "ReadFile", 6: "CreateFile", 7: "WriteFile", 8: "RemoveFile",
               9: "CreateDirectory", 10: "RemoveDirectory", 11: "OpenFileWO", 12: "TruncateFile",
               13: "Rename", 14: "CalcFileCRC32", 15: "BurstReadFile", 128: "ACK", 129: "NAK"}
FTP_ERRORS = {0: "None", 1: "Fail", 2: "FailErrno", 3: "InvalidDataSize", 4: "InvalidSession",
              5: "NoSessionsAvailable", 6: "EOF", 7: "UnknownCommand", 8: "FileExists",
              9: "FileProtected", 10: "FileNotFound"}
RESULTS = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED",
           4: "FAILED", 5: "IN_PROGRESS", 6: "CANCELLED"}
PARAMS = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_FAIL_ACT_T", "COM_DISARM_LAND",
          "MIS_TAKEOFF_ALT")
CLIENT_SYSID, CLIENT_COMPID = 245, 190  # MAVSDK's ground-station ids
# SET_POSITION_TARGET_LOCAL_NED type_mask: position + yaw only (ignore vel, acc, yaw rate)
POS_YAW_MASK = 0b0000_1101_1111_1000
SETPOINT_HZ = 20.0  # the streaming rate in step 6 (MAVSDK re-sends its setpoint at 20 Hz)


def result_name(r: int | None) -> str:
    return "no ACK" if r is None else RESULTS.get(r, str(r))


@dataclass
class FtpReply:
    """One FTP request's answer: reply time s (None: no answer), opcode and NAK error names."""

    request: str
    reply_s: float | None = None
    opcode: str = ""
    error: str = ""

    def summary(self) -> str:
        if self.reply_s is None:
            return "no answer"
        tail = f" {self.error}" if self.opcode == "NAK" else ""
        return f"{self.opcode}{tail} in {self.reply_s * 1e3:.0f} ms"


@dataclass
class ConformanceResult:
    """What the client saw. ACK fields are MAV_RESULT values (None: no ACK); times in s (None:
    did not happen within the step's timeout); rates in Hz keyed by message name then asked Hz;
    modes are PX4 mode names ("AUTO.LOITER", "OFFBOARD", ...)."""

    label: str
    url: str = ""
    ready_s: float | None = None          # connect -> pre-arm checks pass
    boot_mode: str = ""
    params: dict[str, float] = field(default_factory=dict)
    ftp: list[FtpReply] = field(default_factory=list)
    rates: dict[str, dict[int, float]] = field(default_factory=dict)
    rate_windows: dict[int, int] = field(default_factory=dict)  # windows measured per asked Hz
    rate_acks: dict[str, dict[int, int | None]] = field(default_factory=dict)
    ack_offboard_ground: int | None = None   # disarmed, no setpoint ever sent
    mode_after_offboard_ground: str = ""      # HEARTBEAT mode 1.5 s after that
    ack_arm_offboard_ground: int | None = None  # arming then (no setpoint: refused)
    ack_offboard_no_setpoint: int | None = None  # in flight (holding), no setpoint ever sent
    ack_arm: int | None = None
    ack_takeoff: int | None = None
    takeoff_s: float | None = None        # takeoff ACK -> HEARTBEAT shows the hold after it
    mode_after_takeoff: str = ""
    takeoff_alt_m: float | None = None    # height above the arming point when holding
    ack_offboard_one_setpoint: int | None = None
    mode_after_offboard: str = ""
    offboard_loss_s: float | None = None  # last setpoint -> HEARTBEAT leaves OFFBOARD
    offboard_loss_mode: str = ""
    offboard_loss_modes: list[tuple[float, str]] = field(default_factory=list)
    ack_land: int | None = None
    landed_s: float | None = None         # land ACK -> EXTENDED_SYS_STATE ON_GROUND
    disarm_after_landed_s: float | None = None  # ON_GROUND -> HEARTBEAT disarmed
    timeline: list[tuple[float, str, bool]] = field(default_factory=list)  # (t, mode, armed)
    multi_acks: list[str] = field(default_factory=list)  # commands answered more than once
    statustexts: list[tuple[float, str]] = field(default_factory=list)
    #: the first BATTERY_STATUS (on the ground, disarmed): the fields PX4 SITL fills
    battery: dict[str, object] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    duration_s: float = 0.0

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _mavutil_url(url: str) -> str:
    """MAVSDK form (udpin://host:port) -> pymavlink form (udpin:host:port)."""
    for scheme in ("udpin", "udpout", "udp", "tcp"):
        if url.startswith(scheme + "://"):
            return f"{scheme}:{url[len(scheme) + 3:]}"
    return url


class _Client:
    """A minimal single-threaded MAVLink client: pump() reads everything, keeps the newest state
    and the mode timeline, counts messages per type (for rates), and sends the 1 Hz GCS
    heartbeat and the optional setpoint stream while it waits."""

    def __init__(self, url: str, result: ConformanceResult) -> None:
        self.res = result
        self.conn = mavutil.mavlink_connection(_mavutil_url(url), source_system=CLIENT_SYSID,
                                               source_component=CLIENT_COMPID, dialect="common")
        self.mav = self.conn.mav
        self.t0 = time.monotonic()
        self.target = 0
        self.mode = ""
        self.armed = False
        self.landed_state: int | None = None
        self.sys_status = None
        self.pos: tuple[float, float, float] | None = None
        self.yaw = 0.0
        self.counts: dict[str, int] = {}
        self.acks: list[tuple[int, int]] = []
        self.params: dict[str, float] = {}
        self.ftp_replies: list[tuple[float, object]] = []
        self._hb_next = 0.0
        self.stream_setpoint: Callable[[], None] | None = None
        self._sp_next = 0.0
        self.last_setpoint_t = -math.inf
        self._hold: tuple[float, float, float, float] | None = None  # x, y, z m, yaw rad
        self._boot: tuple[float, float] | None = None  # newest time_boot s, wall s it came
        self._boot_offset = 0.0  # s: our clock minus the vehicle's time_boot

    def now(self) -> float:
        """Seconds on the vehicle's clock: its newest time_boot_ms, advanced by the wall clock
        since that message arrived (the wall clock since this client started, until the
        vehicle sends one; continuous where one clock takes over from the other). PX4 keeps
        its rates and timeouts (SET_MESSAGE_INTERVAL, COM_OF_LOSS_T, COM_DISARM_LAND) in its
        own clock, which in SITL runs behind the wall clock on a host short of CPU: its
        lockstep SIH ran at 0.65-0.75 x real time on these 2-core machines."""
        wall = time.monotonic() - self.t0
        if self._boot is None:
            return wall
        boot_s, at_wall = self._boot
        return self._boot_offset + boot_s + (wall - at_wall)

    def _vehicle_clock(self, msg) -> None:
        boot = getattr(msg, "time_boot_ms", None)
        if not boot:
            return
        boot_s, wall = boot * 1e-3, time.monotonic() - self.t0
        if self._boot is None:
            self._boot_offset = wall - boot_s
        elif boot_s < self._boot[0]:
            return  # an older message (reordered), or a restarted clock: keep ours monotonic
        self._boot = (boot_s, wall)

    def close(self) -> None:
        self.conn.close()

    def _housekeeping(self) -> None:
        t = self.now()
        if t >= self._hb_next:
            self._hb_next = t + 1.0
            self.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0,
                                    M.MAV_STATE_ACTIVE)
        if self.stream_setpoint is not None and t >= self._sp_next:
            self._sp_next = t + 1.0 / SETPOINT_HZ
            self.stream_setpoint()

    def pump(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Handle messages for up to `seconds`; True as soon as until() holds."""
        end = time.monotonic() + seconds
        while True:
            self._housekeeping()
            if until is not None and until():
                return True
            remaining = end - time.monotonic()
            if remaining <= 0:
                return False
            msg = self.conn.recv_match(blocking=True, timeout=min(remaining, 0.01))
            while msg is not None:
                self._on(msg)
                msg = self.conn.recv_match(blocking=False)

    def _on(self, msg) -> None:
        typ = msg.get_type()
        if typ == "BAD_DATA":
            return
        src = msg.get_srcSystem()
        if typ == "HEARTBEAT":
            if msg.autopilot == M.MAV_AUTOPILOT_INVALID or msg.type == M.MAV_TYPE_GCS:
                return  # another ground station or a companion, not the vehicle
            if msg.get_srcComponent() != 1:
                return
            if not self.target:
                self.target = src
            cm = int(msg.custom_mode)
            mode = mode_from_px4((cm >> 16) & 0xFF, (cm >> 24) & 0xFF) or f"0x{cm:08x}"
            armed = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            if (mode, armed) != (self.mode, self.armed):
                self.res.timeline.append((round(self.now(), 3), mode, armed))
            self.mode, self.armed = mode, armed
        if self.target and src != self.target:
            return
        self.counts[typ] = self.counts.get(typ, 0) + 1
        self._vehicle_clock(msg)
        if typ == "COMMAND_ACK":
            self.acks.append((int(msg.command), int(msg.result)))
        elif typ == "PARAM_VALUE":
            name = msg.param_id.split("\x00", 1)[0] if isinstance(msg.param_id, str) else ""
            value = float(msg.param_value)
            if msg.param_type in (M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_UINT32,
                                  M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_UINT8,
                                  M.MAV_PARAM_TYPE_INT16, M.MAV_PARAM_TYPE_UINT16):
                # PX4 sends integers bytewise in the float field
                value = float(struct.unpack("<i", struct.pack("<f", value))[0])
            self.params[name] = value
        elif typ == "EXTENDED_SYS_STATE":
            self.landed_state = int(msg.landed_state)
        elif typ == "SYS_STATUS":
            self.sys_status = msg
        elif typ == "BATTERY_STATUS" and not self.res.battery:
            self.res.battery = battery_fields(msg)
        elif typ == "LOCAL_POSITION_NED":
            self.pos = (float(msg.x), float(msg.y), float(msg.z))
        elif typ == "ATTITUDE":
            self.yaw = float(msg.yaw)
        elif typ == "FILE_TRANSFER_PROTOCOL":
            self.ftp_replies.append((self.now(), msg))
        elif typ == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else ""
            self.res.statustexts.append((round(self.now(), 3), text.split("\x00", 1)[0]))

    # --- requests ---------------------------------------------------------------------------
    def command(self, cmd: int, *p: float, timeout: float = 3.0, retries: int = 1
                ) -> int | None:
        """COMMAND_LONG -> MAV_RESULT of its COMMAND_ACK (None: no ACK)."""
        params = list(p) + [0.0] * (7 - len(p))
        for attempt in range(retries + 1):
            self.acks = [a for a in self.acks if a[0] != cmd]
            self.mav.command_long_send(self.target, 1, cmd, attempt, *params)
            def got() -> bool:
                return any(c == cmd and r != M.MAV_RESULT_IN_PROGRESS for c, r in self.acks)

            if self.pump(timeout, got):
                # PX4 answers DO_SET_MODE twice, ~5 ms apart: ACCEPTED, then commander's
                # verdict; the last ACK is the result (MAVSDK takes the first one)
                self.pump(0.1)
                found = [r for c, r in self.acks if c == cmd and r != M.MAV_RESULT_IN_PROGRESS]
                if len(found) > 1:
                    self.res.multi_acks.append(f"{cmd}: " + ",".join(map(result_name, found)))
                return found[-1]
        return None

    def set_mode(self, main: int, sub: int = 0) -> int | None:
        return self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                            main, sub)

    def read_param(self, name: str, timeout: float = 1.0) -> float | None:
        for _ in range(3):
            self.mav.param_request_read_send(self.target, 1, name.encode(), -1)
            if self.pump(timeout, lambda: name in self.params):
                return self.params[name]
        return None

    def ftp(self, opcode: int, path: str, seq: int, timeout: float = 2.0) -> FtpReply:
        """One FTP request (session 0, offset 0); the reply time, opcode and error."""
        payload = list(ftp_request(opcode, path, seq))
        out = FtpReply(f"{FTP_OPCODES.get(opcode, opcode)} {path}")
        self.ftp_replies.clear()
        t_sent = self.now()
        self.mav.file_transfer_protocol_send(0, self.target, 1, payload)
        if self.pump(timeout, lambda: bool(self.ftp_replies)):
            t, msg = self.ftp_replies[0]
            raw = bytes(msg.payload)
            op, size = raw[3], raw[4]
            out.reply_s = round(t - t_sent, 4)
            out.opcode = FTP_OPCODES.get(op, str(op))
            if op == 129 and size >= 1:
                out.error = FTP_ERRORS.get(raw[12], str(raw[12]))
        return out

    def send_hold_setpoint(self) -> None:
        """SET_POSITION_TARGET_LOCAL_NED: hold the current position and heading."""
        if self._hold is None:  # the position when the first setpoint went out
            x, y, z = self.pos or (0.0, 0.0, 0.0)
            self._hold = (x, y, z, self.yaw)
        hx, hy, hz, hyaw = self._hold
        self.mav.set_position_target_local_ned_send(
            int(self.now() * 1e3) & 0xFFFFFFFF, self.target, 1, M.MAV_FRAME_LOCAL_NED,
            POS_YAW_MASK, hx, hy, hz, 0, 0, 0, 0, 0, 0, hyaw, 0)
        self.last_setpoint_t = self.now()


def _measure_rates(c: _Client, res: ConformanceResult, window: float, settle: float,
                   windows: int = 3) -> None:
    """Each asked rate over `window` s; where a rate falls short, up to `windows` windows in
    all, keeping each message's highest, per second of the vehicle's clock (_Client.now). A
    busy host slows this client for seconds at a time. A vehicle
    that streams too slowly does so in every window; one that streams too fast is caught by the
    highest window too."""
    for hz in RATES_HZ:
        for name in RATE_MESSAGES:
            mid = getattr(M, f"MAVLINK_MSG_ID_{name}")
            ack = c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 1e6 / hz, timeout=1.0)
            res.rate_acks.setdefault(name, {})[hz] = ack
        c.pump(settle)
        for k in range(1, windows + 1):
            before = {n: c.counts.get(n, 0) for n in RATE_MESSAGES}
            t0 = c.now()  # the vehicle's clock: the one it keeps its rates in
            c.pump(window)
            span = c.now() - t0
            for name in RATE_MESSAGES:
                got = round((c.counts.get(name, 0) - before[name]) / span, 1)
                rates = res.rates.setdefault(name, {})
                rates[hz] = max(got, rates.get(hz, 0.0))
            res.rate_windows[hz] = k
            if all(res.rates[n][hz] >= _rate_floor(n, hz) for n in RATE_MESSAGES):
                break
    for name in RATE_MESSAGES:  # back to the vehicle's defaults
        c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, getattr(M, f"MAVLINK_MSG_ID_{name}"), 0,
                  timeout=1.0)


def run_scenario(url: str, label: str = "", *, ready_timeout: float = 60.0,
                 rate_window: float = 2.0, stream_s: float = 2.0,
                 failsafe_watch_s: float | None = None) -> ConformanceResult:
    """Run the whole scenario against the vehicle at `url` (MAVSDK or pymavlink form; the client
    listens there). failsafe_watch_s: how long to watch modes after the offboard loss (default
    COM_FAIL_ACT_T + 2 s, to see the action that follows the hold). Never raises for a
    vehicle's misbehaviour: what went wrong is in result.errors."""
    res = ConformanceResult(label=label or url, url=url)
    c = _Client(url, res)
    wall0 = time.monotonic()
    try:
        _scenario(c, res, ready_timeout, rate_window, stream_s, failsafe_watch_s)
    except _Abort as e:
        res.errors.append(str(e))
    finally:
        try:
            if c.armed:  # leave a landed, disarmed vehicle whatever happened
                c.stream_setpoint = None
                c.command(M.MAV_CMD_NAV_LAND, timeout=1.0)
                c.pump(30.0, lambda: not c.armed)
        finally:
            c.close()
        res.duration_s = round(time.monotonic() - wall0, 1)
    return res


class _Abort(Exception):
    pass


def _scenario(c: _Client, res: ConformanceResult, ready_timeout: float, rate_window: float,
              stream_s: float, failsafe_watch_s: float | None) -> None:
    if not c.pump(ready_timeout, lambda: bool(c.target)):
        raise _Abort(f"no HEARTBEAT within {ready_timeout:g} s")

    def ready() -> bool:
        s = c.sys_status
        bit = M.MAV_SYS_STATUS_PREARM_CHECK
        return (s is not None and bool(s.onboard_control_sensors_health & bit)
                and c.pos is not None)

    c.pump(1.5)  # a full heartbeat period, so the mode is the one it settled in
    res.boot_mode = c.mode
    if not c.pump(ready_timeout, ready):
        raise _Abort(f"pre-arm checks did not pass within {ready_timeout:g} s")
    res.ready_s = round(c.now(), 2)
    for name in PARAMS:
        v = c.read_param(name)
        if v is None:
            res.errors.append(f"param {name}: no PARAM_VALUE")
        else:
            res.params[name] = v

    # FTP: MAVProxy opens the packed parameter file first and falls back to PARAM_REQUEST_LIST
    # only when that fails, so a vehicle that never answers costs every client a timeout
    res.ftp.append(c.ftp(4, "@PARAM/param.pck?withdefaults=1", seq=1))
    res.ftp.append(c.ftp(3, "/", seq=3))

    _measure_rates(c, res, rate_window, settle=0.4)

    # offboard with no setpoint ever sent (this client has sent none so far), on the ground:
    # PX4 accepts any mode while disarmed as the user's intention and displays the fallback
    # (Hold) while offboard is unavailable; arming is then refused, so go back to Hold
    res.ack_offboard_ground = c.set_mode(6)
    c.pump(1.5)
    res.mode_after_offboard_ground = c.mode
    res.ack_arm_offboard_ground = c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    if c.armed or res.ack_arm_offboard_ground == M.MAV_RESULT_ACCEPTED:
        c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
    c.set_mode(4, 3)
    if not c.pump(5.0, ready):
        raise _Abort("pre-arm checks did not pass again in Hold")

    res.ack_arm = c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    if res.ack_arm != M.MAV_RESULT_ACCEPTED:
        raise _Abort(f"arm: {result_name(res.ack_arm)}")
    c.pump(2.0, lambda: c.armed)
    z0 = c.pos[2] if c.pos else 0.0
    t_cmd = c.now()
    res.ack_takeoff = c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                                math.nan)
    if res.ack_takeoff != M.MAV_RESULT_ACCEPTED:
        raise _Abort(f"takeoff: {result_name(res.ack_takeoff)}")
    alt = res.params.get("MIS_TAKEOFF_ALT", 2.5)
    seen_takeoff: list[bool] = []

    def holding() -> bool:
        if c.mode == "AUTO.TAKEOFF":
            seen_takeoff.append(True)
        up = z0 - (c.pos[2] if c.pos else z0)
        return bool(seen_takeoff) and c.mode != "AUTO.TAKEOFF" and up > 0.6 * alt
    if not c.pump(30.0, holding):
        raise _Abort(f"takeoff: not holding after 30 s (mode {c.mode})")
    res.takeoff_s = round(c.now() - t_cmd, 2)
    res.mode_after_takeoff = c.mode
    c.pump(1.0)
    res.takeoff_alt_m = round(z0 - (c.pos[2] if c.pos else z0), 2)
    # in flight the mode must be able to run: offboard with no setpoint is refused
    res.ack_offboard_no_setpoint = c.set_mode(6)
    c.pump(0.5)
    if c.mode == "OFFBOARD":
        res.errors.append("offboard with no setpoint: the vehicle switched")

    # offboard as in MAVSDK's example: ONE setpoint, then start
    c.send_hold_setpoint()
    res.ack_offboard_one_setpoint = c.set_mode(6)
    if res.ack_offboard_one_setpoint == M.MAV_RESULT_ACCEPTED:
        c.stream_setpoint = c.send_hold_setpoint
        c.pump(stream_s)
        res.mode_after_offboard = c.mode
        c.stream_setpoint = None
        t_last = c.last_setpoint_t
        loss_t = res.params.get("COM_OF_LOSS_T", 1.0)
        if c.pump(loss_t + 5.0, lambda: c.mode != "OFFBOARD"):
            res.offboard_loss_s = round(c.now() - t_last, 2)
            res.offboard_loss_mode = c.mode
            watch = (failsafe_watch_s if failsafe_watch_s is not None
                     else res.params.get("COM_FAIL_ACT_T", 5.0) + 2.0)
            n0 = len(res.timeline)
            c.pump(watch)
            res.offboard_loss_modes = [(round(t - t_last, 2), m)
                                       for t, m, _ in res.timeline[n0 - 1:]]
        else:
            res.errors.append("offboard loss: still OFFBOARD")
    else:
        res.mode_after_offboard = c.mode

    t_cmd = c.now()
    res.ack_land = c.command(M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
    if c.pump(40.0, lambda: c.landed_state == M.MAV_LANDED_STATE_ON_GROUND):
        t_landed = c.now()
        res.landed_s = round(t_landed - t_cmd, 2)
        if c.pump(20.0, lambda: not c.armed):
            res.disarm_after_landed_s = round(c.now() - t_landed, 2)
        else:
            res.errors.append("land: still armed 20 s after landing")
    else:
        res.errors.append("land: not on the ground after 40 s")


def battery_fields(m) -> dict[str, object]:
    """The BATTERY_STATUS fields a client reads, as PX4 SITL fills them (measured: the pack
    voltage in voltages[0], the other cells 65535, no current sensor -100 cA, no temperature)."""
    return {"function": int(m.battery_function), "type": int(m.type),
            "cells reported": sum(v != 65535 for v in m.voltages),
            "current cA": int(m.current_battery), "temperature": int(m.temperature),
            "charge state": int(m.charge_state), "remaining %": int(m.battery_remaining)}


#: BATTERY_STATUS of a full, disarmed PX4 SITL battery (fields as battery_fields names them)
PX4_BATTERY_ON_GROUND = {"function": M.MAV_BATTERY_FUNCTION_ALL, "type": M.MAV_BATTERY_TYPE_LIPO,
                         "cells reported": 1, "current cA": -100, "temperature": 32767,
                         "charge state": M.MAV_BATTERY_CHARGE_STATE_OK, "remaining %": 100}


def ftp_request(opcode: int, path: str, seq: int) -> bytes:
    """An FTP request payload (251 bytes: session 0, offset 0, the path as its data)."""
    data = path.encode()
    header = struct.pack("<HBBBBBBI", seq, 0, opcode, len(data), 0, 0, 0, 0)
    return header + data + bytes(251 - len(header) - len(data))


# --- comparison ---------------------------------------------------------------------------------
@dataclass
class Check:
    """One row of a comparison. kind: "exact" (must be equal), "tolerance" (|a - b| <= tol),
    "documented" (a known, documented difference: reported, never fails) or "expect" (one
    vehicle against the expectation both must meet). ok None: not applicable."""

    name: str
    a: object
    b: object
    kind: str
    ok: bool | None
    note: str = ""


#: Known differences between the bundled vehicle and PX4 SITL, by check name
#: (docs/px4.md lists them).
DOCUMENTED = {
    "landed time": "land starts wherever the offboard-loss failsafe left each vehicle (PX4's RTL "
                   "may be climbing or already descending): 1.0-6.7 s measured on PX4; both must "
                   "land within 25 s (an expectation)",
    "ftp ListDirectory /": "the bundled vehicle has no file system: NAK EOF (an empty root)",
    "offboard loss mode": "PX4: COM_OBL_RC_ACT 0 without RC -> NAV_RCL_ACT (Return), at once; "
                          "the bundled vehicle's default is 4: Hold, then Land after "
                          "COM_FAIL_ACT_T (with COM_OBL_RC_ACT 0 it returns at once too)",
    "offboard loss: modes after": "see the row above",
    "param COM_OBL_RC_ACT": "bundled 4 (hold, land), so the app's tests land where the loss "
                            "happened; 0-3 behave as on PX4",
    "double DO_SET_MODE ACK": "PX4 ACKs DO_SET_MODE twice (ACCEPTED, then the verdict)",
    "takeoff time": "PX4's jerk-limited takeoff ramp vs the bundled trapezoid",
    "ready time": "PX4 waits for EKF2 to converge; the bundled vehicle is ready at once",
}
DOCUMENTED.update({
    f"{name} @ {hz} Hz": "both held to the expectation (never above the asked rate, >= 85 % up "
                         "to 100 Hz); PX4's rates drop with host load (45 of 50 Hz, 187 of 250 "
                         "on a busy machine), the bundled vehicle's do not"
    for name in RATE_MESSAGES for hz in RATES_HZ})


def _rate_ok(name: str, asked: int, got: float | None) -> bool:
    """Never above the asked rate (5 % for the client's timing), and not far below it: at least
    85 % up to 100 Hz; at 250 Hz PX4 delivers its topics' rates through its 1.5 ms mavlink
    loop, ~200 Hz ATTITUDE (250 Hz topic) and ~120 Hz LOCAL_POSITION_NED (125 Hz EKF output)."""
    if got is None:
        return False
    cap = 1.05 * asked if asked <= 100 else (255.0 if name == "ATTITUDE" else 130.0)
    return _rate_floor(name, asked) <= got <= cap


def _rate_floor(name: str, asked: int) -> float:
    return 0.85 * asked if asked <= 100 else (150.0 if name == "ATTITUDE" else 100.0)


def expectations(r: ConformanceResult) -> list[Check]:
    """What every PX4-conformant vehicle must show (both vehicles are held to these)."""
    acc = M.MAV_RESULT_ACCEPTED
    p = r.params
    loss_t = p.get("COM_OF_LOSS_T", 1.0)
    dis_t = p.get("COM_DISARM_LAND", 2.0)
    ftp0 = r.ftp[0] if r.ftp else FtpReply("")
    rows = [
        ("no errors", r.errors, not r.errors, ""),
        ("boot mode", r.boot_mode, r.boot_mode == "AUTO.LOITER", "PX4 sits in Hold"),
        ("battery status", r.battery, r.battery == PX4_BATTERY_ON_GROUND,
         "full and disarmed, as PX4 SITL reports it"),
        ("params read", sorted(p), all(n in p for n in PARAMS), ""),
        ("ftp param.pck", ftp0.summary(), ftp0.reply_s is not None and ftp0.reply_s < 0.5
         and ftp0.opcode == "NAK", "answered at once: clients fall back to PARAM"),
        ("offboard, no setpoint, disarmed", result_name(r.ack_offboard_ground),
         r.ack_offboard_ground == acc, "PX4: any mode is accepted while disarmed"),
        ("mode shown after it", r.mode_after_offboard_ground,
         r.mode_after_offboard_ground == "OFFBOARD", "disarmed: no failsafe"),
        ("arm then", result_name(r.ack_arm_offboard_ground),
         r.ack_arm_offboard_ground == M.MAV_RESULT_TEMPORARILY_REJECTED,
         "pre-arm check: no offboard signal"),
        ("offboard, no setpoint, flying", result_name(r.ack_offboard_no_setpoint),
         r.ack_offboard_no_setpoint not in (None, acc), "must be refused"),
        ("arm", result_name(r.ack_arm), r.ack_arm == acc, ""),
        ("takeoff", result_name(r.ack_takeoff), r.ack_takeoff == acc, ""),
        ("mode after takeoff", r.mode_after_takeoff, r.mode_after_takeoff == "AUTO.LOITER", ""),
        ("offboard, one setpoint", result_name(r.ack_offboard_one_setpoint),
         r.ack_offboard_one_setpoint == acc, "MAVSDK's example"),
        ("mode in offboard", r.mode_after_offboard, r.mode_after_offboard == "OFFBOARD", ""),
        ("offboard loss time", r.offboard_loss_s, r.offboard_loss_s is not None
         and loss_t - 0.1 <= r.offboard_loss_s <= loss_t + 1.6,
         "COM_OF_LOSS_T + up to one 1 Hz heartbeat"),
        ("offboard loss mode", r.offboard_loss_mode, r.offboard_loss_mode.startswith("AUTO."),
         "a failsafe mode"),
        ("land", result_name(r.ack_land), r.ack_land == acc, ""),
        ("landed time", r.landed_s, r.landed_s is not None and r.landed_s < 25.0, ""),
        ("auto-disarm after landed", r.disarm_after_landed_s,
         r.disarm_after_landed_s is not None and r.disarm_after_landed_s <= dis_t + 1.6,
         "COM_DISARM_LAND + up to one heartbeat"),
    ]
    for name in RATE_MESSAGES:
        for hz in RATES_HZ:
            got = r.rates.get(name, {}).get(hz)
            n = r.rate_windows.get(hz, 1)
            rows.append((f"{name} @ {hz} Hz", got, _rate_ok(name, hz, got),
                         f"highest of {n} windows" if n > 1 else ""))
    return [Check(n, v, None, "expect", ok, note) for n, v, ok, note in rows]


def compare(a: ConformanceResult, b: ConformanceResult) -> list[Check]:
    """Row by row: exact for ACK results and modes, tolerance for times and rates, documented
    for the known differences (DOCUMENTED). `a` is usually the bundled vehicle, `b` PX4."""
    rows: list[Check] = []

    def exact(name: str, x, y, note: str = "") -> None:
        rows.append(Check(name, x, y, "exact", x == y, note))

    def tol(name: str, x, y, t: float, note: str = "") -> None:
        ok = x is not None and y is not None and abs(x - y) <= t
        rows.append(Check(name, x, y, "tolerance", ok, note or f"+-{t:g}"))

    def doc(name: str, x, y) -> None:
        rows.append(Check(name, x, y, "documented", None, DOCUMENTED.get(name, "")))

    exact("boot mode", a.boot_mode, b.boot_mode)
    exact("battery status", a.battery, b.battery)
    for name in ("COM_OF_LOSS_T", "COM_FAIL_ACT_T", "COM_DISARM_LAND", "MIS_TAKEOFF_ALT"):
        exact(f"param {name}", a.params.get(name), b.params.get(name))
    doc("param COM_OBL_RC_ACT", a.params.get("COM_OBL_RC_ACT"), b.params.get("COM_OBL_RC_ACT"))
    for fa, fb in zip(a.ftp, b.ftp, strict=False):
        name = "ftp " + fa.request.split("?")[0].replace("OpenFileRO @PARAM/", "")
        pair = (f"{fa.opcode} {fa.error}".strip(), f"{fb.opcode} {fb.error}".strip())
        if name in DOCUMENTED:
            doc(name, *pair)
        else:
            exact(name, *pair)
        tol(name + " reply s", fa.reply_s, fb.reply_s, 0.2)
    exact("offboard, no setpoint, disarmed", result_name(a.ack_offboard_ground),
          result_name(b.ack_offboard_ground))
    exact("mode shown after it", a.mode_after_offboard_ground, b.mode_after_offboard_ground)
    exact("arm then", result_name(a.ack_arm_offboard_ground),
          result_name(b.ack_arm_offboard_ground))
    exact("offboard, no setpoint, flying", result_name(a.ack_offboard_no_setpoint),
          result_name(b.ack_offboard_no_setpoint))
    exact("arm", result_name(a.ack_arm), result_name(b.ack_arm))
    exact("takeoff", result_name(a.ack_takeoff), result_name(b.ack_takeoff))
    exact("mode after takeoff", a.mode_after_takeoff, b.mode_after_takeoff)
    doc("takeoff time", a.takeoff_s, b.takeoff_s)
    exact("offboard, one setpoint", result_name(a.ack_offboard_one_setpoint),
          result_name(b.ack_offboard_one_setpoint))
    exact("mode in offboard", a.mode_after_offboard, b.mode_after_offboard)
    tol("offboard loss time", a.offboard_loss_s, b.offboard_loss_s, 1.1,
        "+-1.1 s: PX4 shows the change at its next 1 Hz HEARTBEAT")
    doc("offboard loss mode", a.offboard_loss_mode, b.offboard_loss_mode)
    doc("offboard loss: modes after", _modes(a.offboard_loss_modes),
        _modes(b.offboard_loss_modes))
    doc("double DO_SET_MODE ACK", "; ".join(a.multi_acks) or "-", "; ".join(b.multi_acks) or "-")
    exact("land", result_name(a.ack_land), result_name(b.ack_land))
    doc("landed time", a.landed_s, b.landed_s)
    tol("auto-disarm after landed", a.disarm_after_landed_s, b.disarm_after_landed_s, 1.6,
        "+-1.6 s: 1 Hz HEARTBEAT and EXTENDED_SYS_STATE granularity (PX4 measured 2.8-3.2)")
    # both are held to _rate_ok (never above the asked rate, not far below); side by side the
    # rates are documented, not compared: PX4's fall with host load (45 Hz of 50 asked, 187 of
    # 250 on a busy CI machine) while the bundled vehicle's clock keeps them
    for name in RATE_MESSAGES:
        for hz in RATES_HZ:
            doc(f"{name} @ {hz} Hz", a.rates.get(name, {}).get(hz),
                b.rates.get(name, {}).get(hz))
    return rows


def _modes(seq: list[tuple[float, str]]) -> str:
    return " -> ".join(f"{m}@{t:g}s" for t, m in seq)


def table(rows: list[Check], heads: tuple[str, str] = ("a", "b")) -> str:
    """A plain-text table of checks (one line each)."""
    fmt = _fmt
    status = {True: "ok", False: "DIFF", None: "doc"}
    lines = [(r.name, fmt(r.a), fmt(r.b), r.kind,
              status[r.ok] if r.kind != "expect" else {True: "ok", False: "FAIL"}[bool(r.ok)],
              r.note) for r in rows]
    head = ("check", *heads, "kind", "", "note")
    w = [max(len(x[i]) for x in [head, *lines]) for i in range(5)]
    out = []
    for x in [head, *lines]:
        out.append("  ".join(x[i].ljust(w[i]) for i in range(5)) + "  " + x[5])
    return "\n".join(s.rstrip() for s in out)


def expectation_table(results: list[ConformanceResult]) -> str:
    """Each result's expectations side by side."""
    per = [expectations(r) for r in results]
    rows = []
    for i, chk in enumerate(per[0]):
        rows.append((chk.name, *[f"{_fmt(p[i].a)} {'ok' if p[i].ok else 'FAIL'}" for p in per],
                     chk.note))
    head = ("expectation", *[r.label for r in results], "note")
    n = len(head) - 1
    w = [max(len(str(x[i])) for x in [head, *rows]) for i in range(n)]
    return "\n".join(("  ".join(str(x[i]).ljust(w[i]) for i in range(n)) + "  " + x[n]).rstrip()
                     for x in [head, *rows])


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list):
        return ",".join(map(str, v)) or "-"
    return "-" if v is None or v == "" else str(v)


def failures(r: ConformanceResult) -> list[str]:
    """Names and values of the expectations `r` misses (empty: conformant)."""
    return [f"{c.name}: {_fmt(c.a)}" for c in expectations(r) if not c.ok]


# --- the pilot's scenario ----------------------------------------------------------------------
@dataclass
class PilotConformance:
    """What a pilot on the GCS link (tools/pilot.py) saw while this module's client flew OFFBOARD
    on the offboard link: ACKs (MAV_RESULT), modes after each step, and whether the mode held.
    Times in s, wall clock at the client."""

    label: str
    ack_posctl_no_joystick: int | None = None
    mode_after_refusal: str = ""
    ack_posctl: int | None = None
    posctl_s: float | None = None            # ACK -> HEARTBEAT shows POSCTL
    posctl_held: list[str] = field(default_factory=list)  # other modes seen while holding
    ack_hold: int | None = None
    hold_held: list[str] = field(default_factory=list)
    stick_override_mode: str = ""            # the mode after a stick moved in Hold
    texts: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)


def run_pilot_scenario(app_url: str, pilot, label: str = "", hold_s: float = 10.0,
                       ready_timeout: float = 60.0) -> PilotConformance:
    """Take off (the pilot), fly OFFBOARD (this module's client, streaming a hold setpoint),
    then the pilot: POSCTL without a joystick, with one (held hold_s), Hold (held hold_s), a
    stick moved in Hold, and Land with the joystick still live (a silent one would start PX4's
    manual-control-loss failsafe). `pilot` is a started tools.pilot.Pilot on the same vehicle."""
    import concurrent.futures

    r = PilotConformance(label or app_url)
    c = _Client(app_url, ConformanceResult(label=r.label, url=app_url))
    pool = concurrent.futures.ThreadPoolExecutor(1)
    t_texts = time.monotonic()

    def pilot_call(fn, *args):
        """Run a blocking pilot call while the client keeps streaming setpoints."""
        fut = pool.submit(fn, *args)
        c.pump(10.0, fut.done)
        return fut.result() if fut.done() else None

    def held(mode: str) -> list[str]:
        seen: list[str] = []
        end = time.monotonic() + hold_s
        while time.monotonic() < end:
            c.pump(0.2)
            if pilot.mode != mode:
                seen.append(str(pilot.mode))
        return seen

    try:
        if not (c.pump(ready_timeout, lambda: bool(c.target) and c.pos is not None)
                and pilot.wait_heartbeat(5.0)):
            raise _Abort("no vehicle")
        c.pump(ready_timeout, lambda: c.sys_status is not None and bool(
            c.sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK))
        if pilot_call(pilot.arm) != M.MAV_RESULT_ACCEPTED:
            raise _Abort("the pilot's arm was refused")
        pilot_call(pilot.takeoff, 2.5)
        if not c.pump(30.0, lambda: c.mode == "AUTO.TAKEOFF") or not c.pump(
                30.0, lambda: c.mode == "AUTO.LOITER"):
            raise _Abort(f"takeoff: not holding (mode {c.mode})")
        c.pump(1.0)
        c.send_hold_setpoint()
        if c.set_mode(6) != M.MAV_RESULT_ACCEPTED:
            raise _Abort("offboard refused")
        c.stream_setpoint = c.send_hold_setpoint
        c.pump(2.0)
        r.ack_posctl_no_joystick = pilot_call(pilot.set_mode, "POSCTL")
        c.pump(1.5)
        r.mode_after_refusal = str(pilot.mode)
        pilot.joystick(True)
        c.pump(1.0)
        t0 = time.monotonic()
        r.ack_posctl = pilot_call(pilot.set_mode, "POSCTL")
        if c.pump(3.0, lambda: pilot.mode == "POSCTL"):
            r.posctl_s = round(time.monotonic() - t0, 2)
        r.posctl_held = held("POSCTL")
        r.ack_hold = pilot_call(pilot.set_mode, "AUTO.LOITER")
        c.pump(3.0, lambda: pilot.mode == "AUTO.LOITER")
        r.hold_held = held("AUTO.LOITER")
        pilot.sticks(y=300)
        c.pump(3.0, lambda: pilot.mode == "POSCTL")
        r.stick_override_mode = str(pilot.mode)
        pilot.sticks()
        c.pump(1.0)
        c.stream_setpoint = None
        pilot_call(pilot.set_mode, "AUTO.LAND")
        if not c.pump(40.0, lambda: not pilot.armed):
            r.errors.append("land: still armed after 40 s")
    except _Abort as e:
        r.errors.append(str(e))
    finally:
        pilot.joystick(False)
        pool.shutdown(wait=True)
        c.close()
        r.texts = pilot.texts_since(t_texts)
    return r


def pilot_expectations(r: PilotConformance) -> list[Check]:
    """What PX4 SITL does (measured, tests/e2e/test_px4_pilot.py); both vehicles are held to it."""
    acc = M.MAV_RESULT_ACCEPTED
    rows = [
        ("no errors", r.errors, not r.errors, ""),
        ("POSCTL, no joystick", result_name(r.ack_posctl_no_joystick),
         r.ack_posctl_no_joystick == M.MAV_RESULT_TEMPORARILY_REJECTED, "refused"),
        ("mode after the refusal", r.mode_after_refusal, r.mode_after_refusal == "OFFBOARD", ""),
        ("refusal text", "Switching to Position is currently not available" in " ".join(
            r.texts), "Switching to Position is currently not available" in " ".join(r.texts),
         ""),
        ("POSCTL, 20 Hz joystick", result_name(r.ack_posctl), r.ack_posctl == acc,
         "mid-offboard, the app streaming"),
        ("POSCTL shown", r.posctl_s, r.posctl_s is not None and r.posctl_s <= 2.5,
         "within one 1 Hz HEARTBEAT"),
        ("POSCTL held", r.posctl_held, r.posctl_held == [], "while the app streams"),
        ("Hold", result_name(r.ack_hold), r.ack_hold == acc, ""),
        ("Hold held", r.hold_held, r.hold_held == [], ""),
        ("stick moved in Hold", r.stick_override_mode, r.stick_override_mode == "POSCTL",
         "COM_RC_OVERRIDE bit 0"),
    ]
    return [Check(n, v, None, "expect", ok, note) for n, v, ok, note in rows]


def compare_pilot(a: PilotConformance, b: PilotConformance) -> list[Check]:
    """The pilot's rows side by side: exact for ACKs and modes, documented for the time."""
    rows = []
    for ca, cb in zip(pilot_expectations(a), pilot_expectations(b), strict=True):
        if ca.name == "POSCTL shown":
            rows.append(Check(ca.name, ca.a, cb.a, "documented", None,
                              "PX4 shows it at its next 1 Hz HEARTBEAT, the bundled vehicle at "
                              "once"))
        elif ca.name != "no errors":
            rows.append(Check(ca.name, ca.a, cb.a, "exact", ca.a == cb.a, ca.note))
    return rows


# --- command line -----------------------------------------------------------------------------
def _started(kind: str) -> Iterator[str]:
    """The URL of a vehicle started for the check (offboard.vehicles.open_vehicle)."""
    from offboard.vehicles import open_vehicle

    with open_vehicle(kind, None, sim="default", seed=0) as v:
        yield v.url


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.conformance", description=__doc__.split(
        "\n", 1)[0])
    ap.add_argument("--connect", help="a running vehicle, e.g. udpin://0.0.0.0:14544 "
                    "(PX4 SITL instance 4's offboard link)")
    ap.add_argument("--bundled", action="store_true",
                    help="also spawn the bundled vehicle (python -m sim) and run against it")
    ap.add_argument("--px4", action="store_true",
                    help="also start PX4 SITL (offboard.px4_sitl) and run against it")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    if not (args.connect or args.bundled or args.px4):
        args.bundled = True
    results = []
    import contextlib
    for kind, wanted in (("bundled", args.bundled), ("px4", args.px4)):
        if wanted:
            with contextlib.contextmanager(_started)(kind) as url:
                results.append(run_scenario(url, kind))
    if args.connect:
        results.append(run_scenario(args.connect, "vehicle"))
    if args.json:
        import json
        print(json.dumps([r.as_dict() for r in results], indent=1, default=str))
        return 0
    print(expectation_table(results))
    if len(results) == 2:
        print()
        print(table(compare(*results), (results[0].label, results[1].label)))
    return 0 if all(not failures(r) for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
