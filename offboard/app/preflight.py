"""Preflight check: is this vehicle set up so the app may fly it, and the pilot and PX4 stay in
charge? One table of PASS / WARN / FAIL rows, each with the value seen, what is expected and a
one-line fix. Any FAIL refuses the flight (`offboard check` exits 2; `fly` does not arm).

    report = await preflight(link, airframe, "rates", Start.PILOT, limits)
    report.print_table()            # or: await check_before_arming(...), which raises
    if report.failed:               # LinkError(report.summary()) for fly
        ...

Every rule is a pure function of the values read (row_* below, tested without a vehicle);
`preflight` reads them from an already-connected MavsdkLink: PX4 parameters (PARAM_REQUEST_READ),
AUTOPILOT_VERSION, SYS_STATUS, BATTERY_STATUS (MAVSDK battery), ESTIMATOR_STATUS, MAVSDK health,
ATTITUDE_TARGET, the ATTITUDE / LOCAL_POSITION_NED rates actually delivered after asking for
request_hz, and TIMESYNC round trips. Thresholds: config/app/preflight.yaml.

Parameter meanings are PX4 main 2026-03's (the SITL we run): commander_params.c, failsafe.cpp
(Failsafe::fromOffboardLossActParam, fromNavDllOrRclActParam, checkStateAndMode),
geofence_params.c, lib/battery/module.yaml, mavlink streams/SYS_STATUS.hpp.

MAVLink messages MAVSDK has no plugin for are read through the link's MavlinkDirect plugin
(link._direct), as offboard/app/link/mavsdk_link.py itself reads ESTIMATOR_STATUS and TIMESYNC.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from dataclasses import asdict, dataclass, field
from enum import Enum
from pathlib import Path

from offboard.app.authority import Start
from offboard.config import CONFIG_DIR, Section, resolve


class Status(str, Enum):
    PASS = "PASS"
    WARN = "WARN"
    FAIL = "FAIL"


@dataclass(frozen=True)
class Row:
    """One check: name (a PX4 parameter or a topic), status, seen (the value read, as text),
    expected (the rule), fix (one line; empty when nothing to do)."""

    check: str
    status: Status
    seen: str
    expected: str
    fix: str = ""

    def line(self) -> str:
        """One line for an event log: "preflight WARN NAV_DLL_ACT: 0 (Disabled) (expected
        ...); fix: ..."."""
        fix = f"; fix: {self.fix}" if self.fix else ""
        return f"preflight {self.status.value} {self.check}: {self.seen} (expected " \
               f"{self.expected}){fix}"


@dataclass
class PreflightReport:
    rows: list[Row] = field(default_factory=list)

    @property
    def failed(self) -> list[Row]:
        return [r for r in self.rows if r.status is Status.FAIL]

    @property
    def warned(self) -> list[Row]:
        return [r for r in self.rows if r.status is Status.WARN]

    def row(self, check: str) -> Row:
        """The row of that check (KeyError if absent)."""
        for r in self.rows:
            if r.check == check:
                return r
        raise KeyError(check)

    def summary(self) -> str:
        """One line: every failing check with what was seen (for a refusal), or the counts."""
        if not self.failed:
            return (f"preflight passed: {len(self.rows)} checks, {len(self.warned)} "
                    f"warning(s)")
        parts = "; ".join(f"{r.check} {r.seen} (expected {r.expected})" for r in self.failed)
        return f"preflight failed ({len(self.failed)}): {parts}"

    def to_json(self) -> dict:
        return {"ok": not self.failed, "summary": self.summary(),
                "rows": [{**asdict(r), "status": r.status.value} for r in self.rows]}

    def print_table(self, console=None, title: str = "preflight check") -> None:
        import sys

        from rich.console import Console
        from rich.table import Table

        # a pipe or a log gets the whole table unwrapped rather than rich's 80 columns
        con = console or (Console() if sys.stdout.isatty() else Console(width=200))
        t = Table(title=title)
        for col in ("check", "status", "seen", "expected", "fix"):
            t.add_column(col, overflow="fold")
        style = {Status.PASS: "green", Status.WARN: "yellow", Status.FAIL: "bold red"}
        for r in self.rows:
            t.add_row(r.check, f"[{style[r.status]}]{r.status.value}[/]", r.seen, r.expected,
                      r.fix)
        con.print(t)


# ------------------------------------------------------------------------------ thresholds
PREFLIGHT_FILE = CONFIG_DIR / "app" / "preflight.yaml"


@dataclass(frozen=True)
class PreflightConfig:
    """config/app/preflight.yaml: of_loss_max s; battery fractions 0..1 and cell voltage V;
    stream_margin (x the lowest usable rate); sample_time / settle_time / arm_wait s;
    request_hz Hz;
    rtt_warn_ms / rtt_fail_ms (median round trip); hover_warn / hover_fail (relative hover
    thrust difference); hover_speed m/s."""

    of_loss_max: float = 1.5
    min_remaining: float = 0.30
    warn_remaining: float = 0.50
    min_cell_voltage: float = 3.70
    stream_margin: float = 1.2
    sample_time: float = 2.0
    settle_time: float = 0.5
    arm_wait: float = 10.0
    request_hz: float = 250.0
    rtt_warn_ms: float = 40.0
    rtt_fail_ms: float = 100.0
    hover_warn: float = 0.10
    hover_fail: float = 0.25
    hover_speed: float = 0.3
    source: str = ""


def load_preflight(path: str | Path = PREFLIGHT_FILE) -> PreflightConfig:
    """Load and validate a preflight file (ConfigError: one line naming file and key)."""
    p = resolve(path, CONFIG_DIR / "app")
    s = Section.from_file(p)
    ol = s.section("offboard_loss")
    of_max = ol.number("max_timeout", positive=True, max=60.0)
    ol.done()
    b = s.section("battery")
    rmin = b.number("min_remaining", min=0.0, max=1.0)
    rwarn = b.number("warn_remaining", min=0.0, max=1.0)
    b.check("warn_remaining", rwarn >= rmin, f"expected >= min_remaining ({rmin:g})")
    cell = b.number("min_cell_voltage", positive=True, max=5.0)
    b.done()
    rt = s.section("round_trip")
    rtt_w = rt.number("warn_ms", positive=True)
    rtt_f = rt.number("fail_ms", positive=True)
    rt.check("fail_ms", rtt_f >= rtt_w, f"expected >= warn_ms ({rtt_w:g})")
    rt.done()
    h = s.section("hover_thrust")
    hw = h.number("warn", positive=True, max=1.0)
    hf = h.number("fail", positive=True, max=1.0)
    h.check("fail", hf >= hw, f"expected >= warn ({hw:g})")
    hs = h.number("hover_speed", positive=True)
    h.done()
    cfg = PreflightConfig(
        of_loss_max=of_max, min_remaining=rmin, warn_remaining=rwarn, min_cell_voltage=cell,
        stream_margin=s.number("stream_margin", min=1.0, max=5.0),
        sample_time=s.number("sample_time", positive=True, max=30.0),
        settle_time=s.number("settle_time", min=0.0, max=10.0),
        arm_wait=s.number("arm_wait", min=0.0, max=120.0),
        request_hz=s.number("request_hz", positive=True, max=1000.0),
        rtt_warn_ms=rtt_w, rtt_fail_ms=rtt_f, hover_warn=hw, hover_fail=hf, hover_speed=hs,
        source=str(p))
    s.done()
    return cfg


# ------------------------------------------------------------------------ PX4's enum values
#: COM_OBL_RC_ACT (failsafe.cpp fromOffboardLossActParam; unknown values act as 0)
OBL_ACT = {0: "Position mode", 1: "Altitude mode", 2: "Stabilized", 3: "Return", 4: "Land",
           5: "Hold", 6: "Terminate", 7: "Disarm"}
#: NAV_DLL_ACT / NAV_RCL_ACT (fromNavDllOrRclActParam; unknown values: none)
DLL_ACT = {0: "Disabled", 1: "Hold", 2: "Return", 3: "Land", 5: "Terminate", 6: "Disarm"}
#: GF_ACTION (geofence_params.c)
GF_ACT = {0: "None", 1: "Warning", 2: "Hold", 3: "Return", 4: "Terminate", 5: "Land"}
#: COM_LOW_BAT_ACT (commander_params.c)
LOW_BAT_ACT = {0: "Warning", 2: "Land", 3: "Return at critical, land at emergency"}
#: COM_RCL_EXCEPT bit: RC loss ignored in Offboard
RCL_EXCEPT_OFFBOARD = 1 << 2
#: SYS_STATUS onboard_control_sensors_* bit for the RC receiver. PX4 sets it "present" when
#: manual_control_setpoint is valid, from an RC receiver or a MAVLink joystick (MANUAL_CONTROL)
MAV_SYS_STATUS_SENSOR_RC_RECEIVER = 0x10000
#: ESTIMATOR_STATUS flags that mean bad data (GPS_GLITCH, ACCEL_ERROR)
ESTIMATOR_BAD = {1024: "GPS glitch", 2048: "accelerometer error"}

PARAMS = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "NAV_RCL_ACT", "COM_RCL_EXCEPT", "NAV_DLL_ACT",
          "GF_ACTION", "GF_MAX_HOR_DIST", "GF_MAX_VER_DIST", "COM_LOW_BAT_ACT", "BAT_LOW_THR",
          "BAT_CRIT_THR", "BAT1_N_CELLS", "MPC_THR_HOVER")
QGC = "(QGroundControl > Parameters)"
#: MPC_THR_HOVER's default (mc_pos_control): a vehicle nobody tuned reports it
PX4_THR_HOVER_DEFAULT = 0.5


def _missing(name: str, fail: bool) -> Row:
    return Row(name, Status.FAIL if fail else Status.WARN, "not reported",
               "the autopilot answers PARAM_REQUEST_READ",
               f"read {name} on the vehicle; not a PX4 parameter set?")


def _int(v: float) -> int:
    return int(round(v))


# ------------------------------------------------------------------------------- the rules
def row_offboard_loss_timeout(params: dict, cfg: PreflightConfig, stale_hold: float) -> Row:
    """COM_OF_LOSS_T s: how long PX4 flies without offboard setpoints before COM_OBL_RC_ACT.
    It must be longer than the app's own stale hold (the app leaves offboard first, its way)
    and short (a long one keeps flying the last setpoint into whatever is ahead)."""
    name = "COM_OF_LOSS_T"
    if name not in params:
        return _missing(name, fail=True)
    v = params[name]
    expected = f"{stale_hold:g} s (stale.hold_time) < value <= {cfg.of_loss_max:g} s"
    if v <= 0.0:
        return Row(name, Status.FAIL, f"{v:g} s", expected, f"set {name} to 1.0 s {QGC}")
    if v <= stale_hold:
        # PX4's offboard-loss failsafe then acts before the app's own stale handling: PX4 in
        # charge, so not unsafe, but the app's Hold/Land on stale telemetry never comes first
        # (the lockstep safety file's 1.5 s hold against the simulator's 1 s does this)
        return Row(name, Status.WARN, f"{v:g} s", expected,
                   f"set {name} above the safety file's stale.hold_time {QGC}, or shorten "
                   "the hold, so the app leaves offboard its way first")
    if v > cfg.of_loss_max:
        return Row(name, Status.FAIL, f"{v:g} s", expected,
                   f"set {name} to 1.0 s {QGC}: PX4 would fly the last setpoint {v:g} s "
                   "after the app stopped")
    return Row(name, Status.PASS, f"{v:g} s", expected)


def row_offboard_loss_action(params: dict, start: Start) -> Row:
    """COM_OBL_RC_ACT: PX4's action when offboard setpoints stop. Terminate and Disarm cut
    the motors in the air: FAIL. Position / Altitude / Stabilized hand the vehicle to the
    sticks (PX4 falls back to NAV_RCL_ACT when no manual control is present): right with a
    safety pilot; Stabilized (no position or altitude hold) is WARN. Without a pilot, a
    stick mode is only the NAV_RCL_ACT fallback: WARN, prefer Hold or Land."""
    name = "COM_OBL_RC_ACT"
    if name not in params:
        return _missing(name, fail=True)
    v = _int(params[name])
    what = OBL_ACT.get(v, f"{v} (unknown: PX4 acts as Position mode)")
    seen = f"{v} ({what})" if v in OBL_ACT else what
    fix = f"set {name} to 5 (Hold) or 4 (Land) {QGC}"
    if v in (6, 7):
        return Row(name, Status.FAIL, seen, "not 6 Terminate / 7 Disarm (motors off in the air)",
                   fix)
    if start is Start.PILOT:
        if v == 2:
            return Row(name, Status.WARN, seen, "0 Position / 1 Altitude (pilot) or 4 Land / "
                       "5 Hold", f"set {name} to 0 (Position) {QGC}: Stabilized holds nothing")
        return Row(name, Status.PASS, seen, "0-5 (the pilot's sticks, or Hold / Land / Return)")
    if v in (0, 1, 2) or v not in OBL_ACT:
        rcl = params.get("NAV_RCL_ACT")
        then = DLL_ACT.get(_int(rcl), "?") if rcl is not None else "unknown"
        return Row(name, Status.WARN, f"{seen}; no sticks: NAV_RCL_ACT {then}",
                   "3 Return / 4 Land / 5 Hold without a pilot", fix)
    return Row(name, Status.PASS, seen, "3 Return / 4 Land / 5 Hold")


def row_rc_loss_exceptions(params: dict, start: Start) -> Row:
    """COM_RCL_EXCEPT bit 2 (Offboard): PX4 ignores the loss of RC / joystick in offboard, so a
    pilot whose transmitter drops out is not noticed and PX4 keeps flying the app's setpoints:
    the pilot has lost authority and nothing acts on it."""
    name = "COM_RCL_EXCEPT"
    if name not in params:
        return _missing(name, fail=start is Start.PILOT)
    v = _int(params[name])
    ignores = bool(v & RCL_EXCEPT_OFFBOARD)
    seen = f"{v} (offboard {'ignores' if ignores else 'acts on'} RC loss)"
    expected = "bit 2 (Offboard) clear"
    if not ignores:
        return Row(name, Status.PASS, seen, expected)
    if start is Start.PILOT:
        return Row(name, Status.FAIL, seen, expected + ": RC loss must end offboard",
                   f"clear bit 2 of {name} (value {v & ~RCL_EXCEPT_OFFBOARD}) {QGC}")
    return Row(name, Status.PASS, seen, "any (no pilot: start auto)")


def _loss_action(params: dict, name: str, instead: str) -> tuple[int, str, Row | None]:
    """(value, seen, a FAIL row or None) of a link-loss action (NAV_RCL_ACT, NAV_DLL_ACT):
    5 Terminate / 6 Disarm drop the vehicle out of the air when a link fades."""
    v = _int(params[name])
    seen = f"{v} ({DLL_ACT.get(v, 'unknown: none')})"
    if v in (5, 6):
        return v, seen, Row(name, Status.FAIL, seen, "not 5 Terminate / 6 Disarm",
                            f"set {name} to {instead} {QGC}")
    return v, seen, None


def row_rc_loss_action(params: dict) -> Row:
    """NAV_RCL_ACT: PX4's action on RC / joystick loss (and, in a stick mode, on offboard loss
    without sticks). Terminate / Disarm drop the vehicle on a transmitter glitch: FAIL."""
    name = "NAV_RCL_ACT"
    if name not in params:
        return _missing(name, fail=False)
    v, seen, refused = _loss_action(params, name, "2 (Return) or 3 (Land)")
    return refused or Row(name, Status.PASS, seen, "1 Hold / 2 Return / 3 Land")


def row_datalink_loss(params: dict, start: Start) -> Row:
    """NAV_DLL_ACT: action on ground-station link loss (the app is a GCS to PX4). Terminate /
    Disarm drop the vehicle when a radio fades: FAIL. Disabled: fine with a pilot on RC;
    without one, nothing acts when the app's link goes while PX4 is not in offboard (WARN)."""
    name = "NAV_DLL_ACT"
    if name not in params:
        return _missing(name, fail=False)
    v, seen, refused = _loss_action(params, name, "1 (Hold) or 3 (Land)")
    if refused:
        return refused
    if v not in (1, 2, 3) and start is Start.AUTO:
        return Row(name, Status.WARN, seen, "1 Hold / 2 Return / 3 Land without a pilot",
                   f"set {name} to 3 (Land) {QGC} when no pilot has RC")
    return Row(name, Status.PASS, seen, "not Terminate / Disarm")


def row_geofence(params: dict, mission_extent: tuple[float, float] | None = None) -> Row:
    """GF_ACTION (PX4's fence: GF_MAX_HOR_DIST / GF_MAX_VER_DIST from home, 0 = off).
    Terminate: FAIL. None / Warning: WARN (only the app's own fence, and only in offboard).
    mission_extent: (horizontal m from home, height m above home) the mission reaches; a PX4
    fence inside it would trigger mid-mission: FAIL."""
    name = "GF_ACTION"
    if name not in params:
        return _missing(name, fail=False)
    v = _int(params[name])
    hor, ver = params.get("GF_MAX_HOR_DIST", 0.0), params.get("GF_MAX_VER_DIST", 0.0)
    fence = f"fence {hor:g} m / {ver:g} m" if (hor or ver) else "no fence distances"
    seen = f"{v} ({GF_ACT.get(v, '?')}), {fence}"
    if v == 4:
        return Row(name, Status.FAIL, seen, "not 4 Terminate",
                   f"set {name} to 2 (Hold) or 3 (Return) {QGC}")
    if mission_extent is not None and v in (2, 3, 5):
        h, z = mission_extent
        if (hor > 0 and hor < h) or (ver > 0 and ver < z):
            return Row(name, Status.FAIL, seen, f"fence beyond the mission ({h:.1f} m, "
                       f"{z:.1f} m up)", "raise GF_MAX_HOR_DIST / GF_MAX_VER_DIST or fly "
                       "a smaller mission")
    if v in (0, 1):
        return Row(name, Status.WARN, seen, "2 Hold / 3 Return / 5 Land",
                   f"set {name} to 2 (Hold) {QGC} and GF_MAX_HOR_DIST to the flying area")
    return Row(name, Status.PASS, seen, "2 Hold / 3 Return / 5 Land")


def row_low_battery_action(params: dict) -> Row:
    """COM_LOW_BAT_ACT: 0 only warns at critical battery."""
    name = "COM_LOW_BAT_ACT"
    if name not in params:
        return _missing(name, fail=False)
    v = _int(params[name])
    seen = f"{v} ({LOW_BAT_ACT.get(v, '?')})"
    if v in (2, 3):
        return Row(name, Status.PASS, seen, "2 Land / 3 Return")
    return Row(name, Status.WARN, seen, "2 Land / 3 Return",
               f"set {name} to 3 {QGC}: PX4 only warns at critical battery")


def row_battery(remaining: float | None, voltage: float | None, params: dict,
                cfg: PreflightConfig) -> Row:
    """Battery: remaining fraction 0..1 (BATTERY_STATUS battery_remaining) against
    max(min_remaining, BAT_LOW_THR) and warn_remaining; voltage V per cell (BAT1_N_CELLS)
    against min_cell_voltage."""
    name = "battery"
    if remaining is None or not math.isfinite(remaining):
        return Row(name, Status.FAIL, "no battery telemetry", "BATTERY_STATUS",
                   "check the power module / battery monitor (BAT1_SOURCE)")
    low = max(cfg.min_remaining, params.get("BAT_LOW_THR", 0.0))
    cells = _int(params.get("BAT1_N_CELLS", 0))
    cell_v = voltage / cells if (voltage and cells > 0 and math.isfinite(voltage)) else None
    seen = f"{remaining:.0%}" + (f", {cell_v:.2f} V/cell ({cells}S)" if cell_v else "")
    expected = f">= {cfg.warn_remaining:.0%} (fail < {low:.0%}), >= {cfg.min_cell_voltage:g} V/cell"
    if remaining < low or (cell_v is not None and cell_v < cfg.min_cell_voltage):
        return Row(name, Status.FAIL, seen, expected, "charge or change the battery")
    if remaining < cfg.warn_remaining:
        return Row(name, Status.WARN, seen, expected, "start a first flight on a full pack")
    return Row(name, Status.PASS, seen, expected)


def row_estimator(flags: int | None, local_position_ok: bool | None) -> Row:
    """ESTIMATOR_STATUS flags: attitude, velocity, horizontal position and altitude valid
    (offboard.app.safety.ESTIMATOR_REQUIRED) and no GPS glitch / accelerometer error. Without the
    message (not every autopilot sends it), MAVSDK's health (SYS_STATUS) is the fallback."""
    from offboard.app.safety import ESTIMATOR_REQUIRED

    name = "estimator"
    expected = "valid " + ", ".join(ESTIMATOR_REQUIRED.values())
    if flags is None:
        if local_position_ok:
            return Row(name, Status.WARN, "no ESTIMATOR_STATUS; MAVSDK: local position ok",
                       expected, "stream ESTIMATOR_STATUS (PX4 does)")
        return Row(name, Status.FAIL, "no ESTIMATOR_STATUS; MAVSDK: no local position",
                   expected, "wait for the position estimate (GPS fix / vision); check EKF2")
    missing = [n for bit, n in ESTIMATOR_REQUIRED.items() if not flags & bit]
    bad = [n for bit, n in ESTIMATOR_BAD.items() if flags & bit]
    seen = f"flags 0x{flags:x}" + (f": no {', '.join(missing)}" if missing else "") + \
        (f": {', '.join(bad)}" if bad else "")
    if missing or bad:
        return Row(name, Status.FAIL, seen, expected,
                   "wait for the estimate to converge; check GPS / EKF2 in QGroundControl")
    return Row(name, Status.PASS, seen, expected)


def row_arming(armable: bool | None, armed: bool, problems: list[str] | None = None) -> Row:
    """PX4's own arming checks (SYS_STATUS pre-arm bit, MAVSDK health.is_armable); problems:
    PX4's reasons (its health-and-arming-checks report), None when it sent none."""
    name = "arming checks"
    if armed:
        return Row(name, Status.PASS, "armed", "PX4 can arm")
    if armable:
        return Row(name, Status.PASS, "armable", "PX4 can arm")
    seen = "PX4 refuses to arm" if armable is not None else "unknown"
    if problems:
        seen += ": " + "; ".join(problems)
    return Row(name, Status.FAIL, seen, "PX4 can arm",
               "read PX4's arming messages (QGroundControl > Messages); "
               "a joystick that stopped streaming also blocks arming")


def row_manual_control(present: bool | None, start: Start) -> Row:
    """RC or joystick: SYS_STATUS RC_RECEIVER present bit (PX4 sets it while manual control is
    valid: an RC receiver or MANUAL_CONTROL from a ground station's joystick). Required for a
    pilot start: the pilot takes off and takes over with it."""
    name = "RC / joystick"
    seen = "unknown (no SYS_STATUS)" if present is None else \
        ("present" if present else "absent")
    if start is Start.PILOT:
        if present:
            return Row(name, Status.PASS, seen, "present (start pilot)")
        return Row(name, Status.FAIL, seen, "present (start pilot)",
                   "switch the RC transmitter on (or stream a joystick from the ground "
                   "station); the pilot needs it to take over")
    return Row(name, Status.PASS, seen, "any (start auto)")


def lowest_rates() -> tuple[float, float]:
    """Lowest usable (ATTITUDE, LOCAL_POSITION_NED) rates, Hz: the link budget's, defined
    once in offboard.app.link.budget (attitude: the 12 ms longest step the controllers integrate,
    83.3 Hz; position: 25 Hz, held between samples by the runtime, whose stale-position
    check allows 0.5 s). The app's stale limit (stale.cycles x 4 ms) is on ATTITUDE."""
    from offboard.app.link.budget import MIN_ATTITUDE_HZ, MIN_POSITION_HZ

    return MIN_ATTITUDE_HZ, MIN_POSITION_HZ


def row_stream(name: str, hz: float, lowest: float, asked: float, margin: float) -> Row:
    """A telemetry stream's measured rate (Hz) against its lowest usable rate (Hz)."""
    seen = f"{hz:.0f} Hz (asked {asked:g})"
    expected = f">= {lowest:.1f} Hz"
    if hz < lowest:
        return Row(name, Status.FAIL, seen, expected,
                   "a faster link (baud) or fewer other streams (MAVLink mode onboard)")
    if hz < margin * lowest:
        return Row(name, Status.WARN, seen, expected + f" with margin x{margin:g}",
                   "little margin: a faster link or fewer other streams")
    return Row(name, Status.PASS, seen, expected)


def row_round_trip(sent: int, rtts_ms: list[float], max_loss: float,
                   cfg: PreflightConfig) -> Row:
    """TIMESYNC round trips (ms): median against rtt_warn_ms / rtt_fail_ms; the share lost
    against the safety file's link_quality.max_loss."""
    name = "link round trip"
    if sent == 0:
        return Row(name, Status.WARN, "not measured", "TIMESYNC answered", "")
    lost = 1.0 - len(rtts_ms) / sent
    if not rtts_ms:
        return Row(name, Status.FAIL, f"0 of {sent} TIMESYNC answered", "answers",
                   "the autopilot does not answer TIMESYNC; the app's link check would fail")
    rtts = sorted(rtts_ms)
    med = rtts[len(rtts) // 2]
    seen = f"median {med:.1f} ms, max {rtts[-1]:.1f} ms, {lost:.0%} of {sent} lost"
    expected = f"median < {cfg.rtt_warn_ms:g} ms, loss < {max_loss:.0%}"
    if med >= cfg.rtt_fail_ms or lost >= max_loss:
        return Row(name, Status.FAIL, seen, expected, "a faster, cleaner link (wired UART)")
    if med >= cfg.rtt_warn_ms:
        return Row(name, Status.WARN, seen, expected,
                   "beyond the delay the attitude loop was tested with")
    return Row(name, Status.PASS, seen, expected)


def row_version(version: tuple[int, int, int] | None, output: str) -> Row:
    """The output chosen against what this flight software follows in offboard
    (offboard.app.output.followed_outputs: PX4 >= 1.14 ignores actuator setpoints)."""
    from offboard.app.output import followed_outputs

    name = "PX4 version"
    seen = ".".join(map(str, version)) if version else "not reported"
    ok = followed_outputs(version)
    expected = f"follows --output {output} ({', '.join(ok)})"
    if output in ok:
        return Row(name, Status.PASS if version else Status.WARN, seen, expected,
                   "" if version else "the autopilot sends no AUTOPILOT_VERSION")
    return Row(name, Status.FAIL, seen, expected,
               "use --output rates (PX4 >= 1.14 ignores SET_ACTUATOR_CONTROL_TARGET)")


def row_hover_thrust(px4_hover: float | None, measured: float | None, airframe,
                     cfg: PreflightConfig) -> Row:
    """The airframe file against the vehicle: its predicted hover thrust m g / (4 f_max)
    against the thrust PX4 commands in a hover (ATTITUDE_TARGET.thrust, measured) or, on the
    ground, PX4's MPC_THR_HOVER. Relative difference against hover_warn / hover_fail: the
    controller's thrust normalisation (and so its altitude loop) depends on it.
    MPC_THR_HOVER at PX4's default 0.5 is no measurement (PX4's hover-thrust estimator adapts
    in flight without writing it back), so on the ground with 0.5 a mismatch is only WARN."""
    name = "hover thrust"
    ours = float(airframe.hover_thrust)
    src, v = (("ATTITUDE_TARGET in hover", measured) if measured is not None
              else ("MPC_THR_HOVER", px4_hover))
    expected = (f"airframe {airframe.name}: {ours:.3f} within {cfg.hover_warn:.0%}")
    if v is None or not v > 0:
        return Row(name, Status.WARN, "not reported", expected, "")
    d = (v - ours) / ours
    default = measured is None and abs(v - PX4_THR_HOVER_DEFAULT) < 1e-6
    seen = f"{src} {v:.3f}{' (PX4 default)' if default else ''} ({d:+.0%})"
    fix = (f"--airframe for this vehicle (mass, rotor max_thrust); or set MPC_THR_HOVER "
           f"after a hover {QGC}")
    if abs(d) > cfg.hover_fail and not default:
        return Row(name, Status.FAIL, seen, expected, fix)
    if default and abs(d) > cfg.hover_warn:
        return Row(name, Status.WARN, seen, expected, "check in a hover (start pilot) or "
                   "after a shadow flight; " + fix)
    if abs(d) > cfg.hover_warn:
        return Row(name, Status.WARN, seen, expected, fix)
    return Row(name, Status.PASS, seen, expected)


def evaluate(params: dict, *, start: Start, output: str, airframe, stale_hold: float,
             max_loss: float, cfg: PreflightConfig,
             version: tuple[int, int, int] | None = None, battery: tuple | None = None,
             estimator_flags: int | None = None, local_position_ok: bool | None = None,
             armable: bool | None = None, armed: bool = False,
             arming_problems: list[str] | None = None, manual_control: bool | None = None,
             rates: tuple[float, float] | None = None,
             probes: tuple[int, list[float]] | None = None,
             hover_measured: float | None = None,
             mission_extent: tuple[float, float] | None = None) -> PreflightReport:
    """Every row from values already read (pure). battery: (remaining 0..1, voltage V);
    rates: measured (attitude, position) Hz; probes: (sent, round trips ms)."""
    rows = [
        row_offboard_loss_timeout(params, cfg, stale_hold),
        row_offboard_loss_action(params, start),
        row_rc_loss_exceptions(params, start),
        row_rc_loss_action(params),
        row_datalink_loss(params, start),
        row_geofence(params, mission_extent),
        row_low_battery_action(params),
        row_battery(*(battery or (None, None)), params, cfg),
        row_estimator(estimator_flags, local_position_ok),
        row_arming(armable, armed, arming_problems),
        row_manual_control(manual_control, start),
    ]
    if rates is not None:
        att_lo, pos_lo = lowest_rates()
        rows.append(row_stream("ATTITUDE rate", rates[0], att_lo, cfg.request_hz,
                               cfg.stream_margin))
        rows.append(row_stream("LOCAL_POSITION_NED rate", rates[1], pos_lo, cfg.request_hz,
                               cfg.stream_margin))
    if probes is not None:
        rows.append(row_round_trip(probes[0], probes[1], max_loss, cfg))
    rows.append(row_version(version, output))
    rows.append(row_hover_thrust(params.get("MPC_THR_HOVER"), hover_measured, airframe, cfg))
    return PreflightReport(rows)


# ------------------------------------------------------------------------ reading a vehicle
class _Watch:
    """Newest fields of one MAVLink message from the autopilot (MavlinkDirect), plus all
    values of one field if asked; unsubscribed by close()."""

    def __init__(self, link, name: str, keep: str | None = None) -> None:
        self.link, self.last, self.values, self.keep = link, None, [], keep
        self._h = link._direct.subscribe_message(name, self._on)

    def _on(self, m, _ud=None) -> None:
        if m.system_id != self.link._target or m.component_id != 1:
            return
        try:
            d = json.loads(m.fields_json)
        except ValueError:
            return
        self.last = d
        if self.keep is not None and self.keep in d:
            self.values.append(float(d[self.keep]))

    def close(self) -> None:
        self.link._direct.unsubscribe_message(self._h)


ATTITUDE_TARGET_ID = 83
BATTERY_STATUS_ID = 147


def _default_rate(link, msg_id: int, copies: int = 3) -> None:
    """MAV_CMD_SET_MESSAGE_INTERVAL with interval 0: the autopilot's default rate (PX4
    mavlink_receiver.cpp set_message_interval; the bundled vehicle alike)."""
    from offboard.app.link.mavsdk_link import MAV_CMD_SET_MESSAGE_INTERVAL

    f = json.dumps({"target_system": link._target, "target_component": 1,
                    "command": MAV_CMD_SET_MESSAGE_INTERVAL, "confirmation": 0,
                    "param1": msg_id, "param2": 0, "param3": 0, "param4": 0, "param5": 0,
                    "param6": 0, "param7": 0})
    for _ in range(copies):
        link._direct.send_message(link._MavlinkMessage("COMMAND_LONG", 0, 0, link._target, 1, f))


async def preflight(link, airframe, output: str, start: Start, limits,
                    config: PreflightConfig | None = None,
                    mission_extent: tuple[float, float] | None = None,
                    keep_rates: bool = False) -> PreflightReport:
    """Check the vehicle behind an already-connected MavsdkLink (takes about sample_time +
    settle_time + parameter reads, ~3-4 s on PX4). airframe: offboard.airframe.Airframe;
    output: "rates" | "actuator" | "position"; limits: offboard.app.safety.SafetyLimits;
    mission_extent: (horizontal m from home, height m above home) or None. Leaves the
    telemetry rates at config.request_hz (what fly asks for anyway). keep_rates: the rates are
    already set (a serial link's budget, offboard.app.link.budget): measure what arrives, ask
    nothing; config.request_hz is then what the budget asked for."""
    from offboard.app.link.budget import StreamCount
    from offboard.app.link.probe import LinkProbe

    cfg = config or load_preflight()
    start = Start(start)
    params = await link.get_params(PARAMS, timeout=1.5)
    version = await link.autopilot_version()
    sys_status = _Watch(link, "SYS_STATUS")
    target = _Watch(link, "ATTITUDE_TARGET", keep="thrust")
    batt: list = []
    h_batt = link._tel.subscribe_battery(lambda b, _ud: batt.append(b))
    probe = LinkProbe(rate=20.0, window=cfg.sample_time, reply_timeout=1.0)
    old_probe = link.probe
    # extra streams only while checking (ATTITUDE_TARGET at 50 Hz is ~2.5 kB/s: 40 % of a
    # 57600 baud link), back to the autopilot's default rate afterwards
    extra = {ATTITUDE_TARGET_ID: 50.0, BATTERY_STATUS_ID: 2.0}
    if not link.value("in_air", False):
        extra.pop(ATTITUDE_TARGET_ID)  # the hover thrust is measured in the air only
    try:
        if not keep_rates:
            await link.set_rates(cfg.request_hz)
        for msg_id, hz in extra.items():
            link.request_message_rate(msg_id, hz)
        await asyncio.sleep(cfg.settle_time)
        count0 = StreamCount.of(link)
        n_thr = len(target.values)
        link.start_probe(probe)
        while time.perf_counter() - count0.wall < cfg.sample_time:
            link.send_probe(time.perf_counter())
            await asyncio.sleep(0.01)
        rates = StreamCount.of(link).rates_since(count0)
        await asyncio.sleep(0.5)  # the last probes' answers
        rtts = list(probe._rtt)
        thrust = target.values[n_thr:]
        ss = sys_status.last
    finally:
        for msg_id in extra:
            _default_rate(link, msg_id)
        link.probe = old_probe
        sys_status.close()
        target.close()
        link._tel.unsubscribe_battery(h_batt)
    b = batt[-1] if batt else None
    battery = (None, None) if b is None or not math.isfinite(b.remaining_percent) else \
        (b.remaining_percent / 100.0, b.voltage_v)
    armable, problems = await _arming_readiness(link, cfg.arm_wait)
    health = link.value("health")
    est = link.value("estimator")
    pv = link.value("posvel")
    hovering = bool(link.value("in_air", False)) and pv is not None and \
        math.hypot(*pv.velocity) < cfg.hover_speed
    rc = None if ss is None else \
        bool(int(ss.get("onboard_control_sensors_present", 0)) & MAV_SYS_STATUS_SENSOR_RC_RECEIVER)
    return evaluate(
        params, start=start, output=output, airframe=airframe,
        stale_hold=limits.stale_hold_time,
        max_loss=limits.link_max_loss, cfg=cfg, version=version, battery=battery,
        estimator_flags=None if est is None else est.flags,
        local_position_ok=None if health is None else health.is_local_position_ok,
        armable=armable, armed=bool(link.value("armed", False)), arming_problems=problems,
        manual_control=rc, rates=rates,
        probes=(probe.sent, [x * 1e3 for x in rtts]),
        hover_measured=(sum(thrust) / len(thrust)) if (hovering and thrust) else None,
        mission_extent=mission_extent)


async def _arming_readiness(link, wait: float) -> tuple[bool | None, list[str] | None]:
    """(PX4 can arm, its reasons when it cannot). PX4's checks can fail for a few seconds
    after "Ready for takeoff!" (seen once in CI on a fresh SITL), after
    an estimator reset or a lost joystick: wait up to `wait` s for them to pass, as a pilot
    watching QGroundControl would, and only then refuse, naming PX4's reasons."""
    t_end = time.perf_counter() + wait
    while True:
        health = link.value("health")
        armable = None if health is None else bool(health.is_armable)
        if armable or link.value("armed", False) or time.perf_counter() >= t_end:
            break
        await asyncio.sleep(0.1)
    if armable is not False or link.value("armed", False):
        return armable, None
    # only now: MAVSDK's Events plugin first downloads PX4's events metadata, which on a
    # 57600 baud line would crowd out the streams the preflight has just measured
    return armable, await link.arming_problems(timeout=5.0)


def mission_extent(mission, samples: int = 1000) -> tuple[float, float]:
    """(largest horizontal distance m from home, largest height m above home) the mission's
    reference reaches, with a relative mission placed above home at its start altitude (the
    app places it where tracking starts: near there)."""
    m = mission.with_origin((0.0, 0.0, -mission.start_altitude)) \
        if mission.frame == "relative" else mission
    hor = ver = 0.0
    for k in range(samples + 1):
        p = m.reference(mission.duration * k / samples).position
        hor, ver = max(hor, math.hypot(p[0], p[1])), max(ver, -float(p[2]))
    return hor, ver


async def budgeted_preflight(link, url: str, airframe, output: str, start: Start, limits,
                             config: PreflightConfig | None = None,
                             mission_extent: tuple[float, float] | None = None,
                             log=None) -> PreflightReport:
    """What fly and `offboard check` both run: the link budget first (offboard.app.link.budget: on
    a serial line the stream rates that fit it; LinkBudgetRefused, one line, when nothing
    usable fits), then preflight() measuring the rates that really arrive, the budget as the
    report's first row. log: a callable taking one line (the budget's own events)."""
    import dataclasses

    from offboard.app.link.budget import LinkKind, apply_budget

    plan = await apply_budget(link, url, output, log)
    cfg = config or load_preflight()
    serial = plan.kind is not LinkKind.NETWORK
    if serial:
        cfg = dataclasses.replace(cfg, request_hz=plan.attitude_hz)
    report = await preflight(link, airframe, output, start, limits, cfg, mission_extent,
                             keep_rates=serial)
    report.rows.insert(0, Row("link budget", Status.PASS, plan.describe().split(": ", 1)[-1],
                              "the streams the controller needs fit the link"))
    return report


async def check_before_arming(link, url: str, airframe, output: str, start: Start, limits,
                              mission=None, log=None, config: PreflightConfig | None = None
                              ) -> PreflightReport:
    """The refusal `fly` needs before it arms (or waits for the pilot): budgeted_preflight(),
    every row to log (a callable taking one line, e.g. offboard.app.flight.Events), and on any FAIL
    (or a link that cannot carry the streams) the link closed and LinkError raised (one line:
    the CLI prints it, exit 2). mission: an offboard.mission Mission (its extent is checked
    against PX4's fence) or None."""
    from offboard.app.link.mavsdk_link import LinkError

    extent = mission_extent(mission) if mission is not None else None
    try:
        report = await budgeted_preflight(link, url, airframe, output, start, limits, config,
                                          extent, log)
    except LinkError:
        link.close()
        raise
    if log is not None:
        for r in report.rows:
            log(r.line())
    if report.failed:
        link.close()
        raise LinkError(f"refusing to arm: {report.summary()}")
    return report
