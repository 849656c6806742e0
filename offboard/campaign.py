"""Fault campaigns (`offboard campaign`): fly one mission through the link fault injector
(tools/linkfault.py), once per fault and level, and tabulate how each flight ended.

Per case: a fresh vehicle (the bundled one in real time, or PX4 SITL instance 2), a fresh
LinkFaultProxy between it and the app, and `offboard fly` in a subprocess (so a hang is a
timeout, reported as "hang", not a stuck campaign). Continuous faults (loss, delay, bursts,
duplicates, reordering) act on the whole flight, arming and takeoff included, as a bad radio
would. Scheduled faults (outages, hostile wire input from tools/wire_hostile.py, PX4 failure
injection) start FAULT_AT s (5) of mission time after the app's "OFFBOARD active" event, which
the campaign watches in events.txt.

Columns (CSV, JSON and the printed table):
  fault, level; end (complete / failsafe: reason / link lost / error / hang); rmse (the paper's
  total over the tracking window, m + rad); react_s (s from the fault's start to the app's
  FAILSAFE or LINK LOST event, both on events.txt's clock; continuous faults: "-"; PX4
  estimate faults: from the first ESTIMATOR_STATUS that says local position is invalid, as the
  proxy saw it on the vehicle's raw downlink);
  vehicle (what the vehicle's own downlink said at the end, seen by the proxy before any
  fault: final mode, armed or not, altitude above where it armed); logs (flight.csv,
  events.txt and flight.tlog read back: csv via offboard.log.read_log, the tlog via pymavlink,
  and the tlog reaches within 1 s of the app's last non-HEARTBEAT datagram as the proxy saw it);
  vehicle_gap_ms (the longest silence of the vehicle itself, seen by the proxy before any
  fault: a starved vehicle process looks like an outage to the app); load (the
  host's 1-min load average at the flight's end: real-time flights on a shared 2-core machine
  also measure the machine); note (estimate faults: when the estimate went invalid after the
  injection, and when PX4 itself left OFFBOARD after that, from its ULog).
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from offboard.config import REPO_ROOT, ConfigError

if TYPE_CHECKING:  # sim/ is imported where a flight needs it (as tools.linkfault is)
    from tools.wire_hostile import WireRewriter

DEFAULT_MISSION = "linkfault"
FAULT_AT = 5.0  # s of mission time: the vehicle is flying the first line at 1 m/s
PX4_INSTANCE = 2


@dataclass
class FaultCase:
    """One row: name (the --faults key), fault and level as printed; per-direction faults as
    DirectionFaults keyword dicts; outage (duration s), PX4 failure (MAV_CMD_INJECT_FAILURE
    unit, type, instance) or PX4 parameter (name, int value) set FAULT_AT s into the
    mission. estimate: the fault takes PX4's position estimate away, so react_s is timed from
    the moment the estimate went invalid (ESTIMATOR_STATUS on the vehicle's downlink)."""

    name: str
    fault: str
    level: str
    faults: dict = field(default_factory=dict)  # both directions
    outage: float | None = None
    failure: tuple[int, int, int] | None = None
    param: tuple[str, int] | None = None
    wire: str | None = None  # tools/wire_hostile.py: a WireRewriter mode or "second"
    px4_only: bool = False
    estimate: bool = False

    @property
    def scheduled(self) -> bool:
        return any(x is not None for x in (self.outage, self.failure, self.param, self.wire))


# PX4 failure injection on SIH (PX4 main 02e73e3b6f48, read in its source): MAV_CMD_INJECT_FAILURE
# (420) reaches commander only when SYS_FAILURE_EN = 1 (as in SITL); for sensors only
# simulator_mavlink (Gazebo's bridge) acts on it, SIH and its sensor_gps_sim do not, and
# nobody ACKs it: GPS "off" (unit 4) is accepted silently and changes nothing. Motors (unit
# 101) go through commander's FailureInjector -> control_allocator's motor_stop_mask, which
# the allocator applies only when CA_FAILURE_MODE > 0 (default 0: ACKed, logged "motor 1
# off", no effect), so the motor case sets it first. GPS loss on SIH: sensor_gps_sim reports
# no fix when SIM_GPS_USED < 4 (read on every parameter update): EKF2 stops fusing GNSS,
# dead-reckons for EKF2_NOAID_TOUT (5 s), then declares local position invalid.
CASES: tuple[FaultCase, ...] = (
    FaultCase("clean", "clean", "-"),
    FaultCase("loss10", "loss + delay", "10 % each way, 20 +- 10 ms",
              {"loss": 0.10, "delay_ms": 20.0, "jitter_ms": 10.0}),
    # loss10 taken apart: which part costs the tracking
    FaultCase("loss10only", "loss", "10 % each way", {"loss": 0.10}),
    FaultCase("delay20", "delay", "20 ms each way", {"delay_ms": 20.0}),
    FaultCase("jitter20", "delay + jitter", "20 +- 10 ms each way",
              {"delay_ms": 20.0, "jitter_ms": 10.0}),
    FaultCase("loss30", "loss", "30 % each way", {"loss": 0.30}),
    FaultCase("burst", "burst loss", "GE p_enter 0.02, p_leave 0.1 (mean 10)",
              {"burst_enter": 0.02, "burst_leave": 0.1}),
    FaultCase("outage0.3", "outage", "0.3 s both ways", outage=0.3),
    FaultCase("outage2", "outage", "2 s both ways", outage=2.0),
    FaultCase("outage5", "outage", "5 s both ways", outage=5.0),
    FaultCase("dupreorder", "duplicate + reorder", "5 % dup, 5 % held 8 ms",
              {"dup": 0.05, "reorder": 0.05, "reorder_ms": 8.0}),
    FaultCase("nanpos", "hostile wire", "NaN in LOCAL_POSITION_NED x", wire="nan_position"),
    FaultCase("reboot", "hostile wire", "vehicle clock restarts (time_boot from 0.1 s)",
              wire="reboot"),
    FaultCase("second", "hostile wire", "second autopilot, same system id, 3 s",
              wire="second"),
    FaultCase("replay", "hostile wire", "every 4th ATTITUDE + one 0.2 s old", wire="replay"),
    FaultCase("gps", "PX4 GPS loss", "SIH GPS no fix (SIM_GPS_USED 0)",
              param=("SIM_GPS_USED", 0), px4_only=True, estimate=True),
    FaultCase("gps-inject", "PX4 failure injection", "GPS off (INJECT_FAILURE unit 4, type 1)",
              failure=(4, 1, 0), px4_only=True, estimate=True),
    FaultCase("motor", "PX4 failure injection",
              "motor 1 off (INJECT_FAILURE unit 101; CA_FAILURE_MODE 1)",
              failure=(101, 1, 1), param=("CA_FAILURE_MODE", 1), px4_only=True),
)


def select_cases(spec: str | None, vehicle: str) -> list[FaultCase]:
    """The cases of --faults (a comma list of CASES names; None: every case that applies to
    the vehicle); ConfigError (one line) for an unknown or PX4-only case on the bundled one."""
    cases = [c for c in CASES if vehicle == "px4" or not c.px4_only]
    if not spec:
        return cases
    by_name = {c.name: c for c in CASES}
    out = []
    for name in spec.split(","):
        name = name.strip()
        if name not in by_name:
            raise ConfigError(f"--faults: unknown case {name!r}; expected some of "
                              f"{', '.join(by_name)}")
        if by_name[name].px4_only and vehicle != "px4":
            raise ConfigError(f"--faults {name}: PX4 only (use --vehicle px4)")
        out.append(by_name[name])
    return out


# ----------------------------------------------------------------------------- reading back
_EVENT = re.compile(r"^\[\s*(-?\d+\.\d+) s\] (.*)$")


def read_events(path: Path) -> tuple[list[tuple[float, str]], bool]:
    """events.txt as (t s, message); ok is False when a line does not parse."""
    items, ok = [], True
    if not path.exists():
        return items, False
    for line in path.read_text().splitlines():
        m = _EVENT.match(line)
        if m is None:
            ok = False
            continue
        items.append((float(m.group(1)), m.group(2)))
    return items, ok


def _check_csv(csv: Path) -> dict:
    try:
        import numpy as np

        from offboard.log import read_log

        d = read_log(csv)
        rows = len(d["t"])
        # the last row parses and has its time; its values are what arrived (NaN when the
        # vehicle sent NaN: that is the log being faithful, not broken)
        last_ok = rows > 0 and math.isfinite(float(d["t"][-1]))
        return {"ok": bool(last_ok), "rows": rows,
                "tracking_rows": int(np.sum(d["phase"] == "tracking")),
                "last_failsafe": str(d["failsafe"][-1]) if rows else ""}
    except Exception as e:  # noqa: BLE001 - the point is to report an unreadable log
        return {"ok": False, "error": f"{type(e).__name__}: {e}"}


def check_logs(run_dir: Path, app_last_datagram: float | None) -> dict:
    """Read flight.csv, events.txt and flight.tlog back; each: ok + a few facts. An app that
    stopped before arming (a one-line error at start-up) has no flight.csv, and owes none."""
    out: dict = {}
    csv = run_dir / "flight.csv"
    items, ev_ok = read_events(run_dir / "events.txt")
    if not csv.exists() and ev_ok and items and not any(m == "armed" for _, m in items):
        out["csv"] = {"ok": True, "rows": 0, "no_flight": True}
    else:
        out["csv"] = _check_csv(csv)
    out["events"] = {"ok": ev_ok and bool(items), "lines": len(items),
                     "last": items[-1][1] if items else None}
    tlog = run_dir / "flight.tlog"
    try:
        from pymavlink import mavutil

        m = mavutil.mavlink_connection(str(tlog), dialect="common")
        n, last = 0, None
        while True:
            msg = m.recv_match(blocking=False)
            if msg is None:
                break
            n += 1
            last = getattr(msg, "_timestamp", last)
        m.close()
        gap = None if (last is None or app_last_datagram is None) else \
            round(app_last_datagram - last, 3)
        out["tlog"] = {"ok": n > 0 and (gap is None or gap <= 1.0), "messages": n,
                       "last_vs_app_last_datagram_s": gap}
    except Exception as e:  # noqa: BLE001
        out["tlog"] = {"ok": False, "error": f"{type(e).__name__}: {e}"}
    return out


# ----------------------------------------------------------------------------- one flight
@dataclass
class CaseResult:
    name: str
    fault: str
    level: str
    end: str
    rmse: float | None
    react_s: float | None
    vehicle: str
    logs_ok: bool
    logs: dict
    rc: int | None
    wall_s: float
    run_dir: str
    proxy: dict = field(default_factory=dict)
    failsafe: str | None = None
    fault_start_event_s: float | None = None
    load: float | None = None  # 1-min load average at the flight's end (2-core machine)
    note: str = ""


def _vehicle_end(watch: dict, z_home: float | None) -> str:
    mode, armed, z = watch.get("mode"), watch.get("armed"), watch.get("z")
    if mode is None:
        return "no heartbeat"
    up = None if (z is None or z_home is None) else round(z_home - z, 1) + 0.0  # no "-0.0"
    alt = "" if up is None else f", {up:.1f} m up"
    return f"{mode}, {'armed' if armed else 'disarmed'}{alt}"


def fly_case(case: FaultCase, vehicle: str, mission: str, out_dir: Path, seed: int,
             timeout: float, sim: str = "windy", sim_seed: int = 7,
             echo=print, px4_instances: Iterable[int] = (PX4_INSTANCE,),
             gains: str | None = None) -> CaseResult:
    """Fly `mission` once under `case` (fresh vehicle, fresh proxy); never raises for a flight
    that goes wrong: that is what the row reports. px4_instances: PX4 SITL instances to pick a
    free one from (the tests use their own range). gains: `offboard fly --gains` (default: fly's
    own on the bundled vehicle, px4_sih on PX4)."""
    from offboard.vehicles import LinkFaults, open_vehicle
    from tools.wire_hostile import WireRewriter

    run_dir = out_dir / case.name
    run_dir.mkdir(parents=True, exist_ok=True)
    rewriter = WireRewriter()
    t_wall = time.monotonic()
    faults = LinkFaults(up=case.faults, down=case.faults, seed=seed, down_transform=rewriter)
    with open_vehicle(vehicle, run_dir, sim=sim, seed=sim_seed, faults=faults,
                      px4_instances=px4_instances) as v:
        proxy, sysid = v.proxy, v.system_id
        fly_args = ["--airframe", v.airframe,
                    *(["--gains", g] if (g := v.gains_for("ehgo-rls-di", gains)) else [])]
        # where the vehicle stands before it arms: the altitude reference of the vehicle column
        t_end = time.monotonic() + 30.0
        while proxy.watch.snapshot()["z"] is None and time.monotonic() < t_end:
            time.sleep(0.05)
        z_home = proxy.watch.snapshot()["z"]
        cmd = [sys.executable, "-m", "offboard", "fly", "--connect", v.url, "--mission", mission,
               "--log", str(run_dir), "--no-dashboard", "--json", "--start", "auto",
               "--no-fc-log", *fly_args]
        env = {**os.environ, "PYTHONPATH": str(REPO_ROOT) + os.pathsep
               + os.environ.get("PYTHONPATH", "")}
        with open(run_dir / "fly.stdout", "w") as fo, open(run_dir / "fly.stderr", "w") as fe:
            proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, env=env, cwd=str(REPO_ROOT))
            try:
                fault_start_ev, wall_offset = _watch_flight(proc, case, proxy, run_dir,
                                                            timeout, sysid, rewriter)
            finally:
                hang = proc.poll() is None  # timed out (or the campaign was interrupted)
                if hang:
                    proc.kill()
                    proc.wait(10)
        # the app's last datagram other than a HEARTBEAT: the tlog closes before MAVSDK is
        # destroyed, and MAVSDK keeps its 1 Hz HEARTBEAT until then (3.3 s once on PX4)
        up_last_rx = proxy.stats()["up"]["last_rx_not_heartbeat"] or None
        # the vehicle's own end state: wait (on its raw downlink) until it has disarmed
        t_end = time.monotonic() + 45.0
        while time.monotonic() < t_end and proxy.watch.snapshot()["armed"]:
            time.sleep(0.1)
        watch = proxy.watch.snapshot()
        pstats = proxy.stats()
    res_path = run_dir / "result.json"
    result = json.loads(res_path.read_text()) if res_path.exists() else {}
    items, _ = read_events(run_dir / "events.txt")
    end, failsafe = _end(proc.returncode, hang, result, run_dir)
    react, note = None, ""
    t_from = fault_start_ev
    if case.estimate and fault_start_ev is not None and wall_offset is not None:
        # timed from the estimate going invalid (the vehicle's own ESTIMATOR_STATUS as the
        # proxy saw it, before any fault), not from the injection: EKF2 dead-reckons first
        t_inv = estimate_invalid_at(watch["est_transitions"], fault_start_ev + wall_offset)
        t_from = None if t_inv is None else t_inv - wall_offset
        note = ("estimate stayed valid" if t_from is None else
                f"estimate invalid {t_from - fault_start_ev:.1f} s after injection")
        ulogs = sorted(run_dir.glob("*.ulg"))
        if t_from is not None and ulogs:
            try:
                tl = px4_estimate_timeline(ulogs[-1])
                if tl["left_after_s"] is not None:
                    note += f"; PX4 left OFFBOARD {tl['left_after_s']:.2f} s after (ULog)"
            except Exception as e:  # noqa: BLE001 - a note, not the row
                note += f"; ULog unreadable ({type(e).__name__})"
    if t_from is not None:
        for t, msg in items:
            if t >= t_from and (msg.startswith("FAILSAFE") or msg.startswith("LINK LOST")):
                react = round(t - t_from, 3)
                break
    logs = check_logs(run_dir, up_last_rx)
    rmse = (result.get("rmse") or {}).get("total")
    row = CaseResult(case.name, case.fault, case.level, end, rmse, react,
                     _vehicle_end(watch, z_home),
                     all(v.get("ok") for v in logs.values()), logs,
                     None if hang else proc.returncode, round(time.monotonic() - t_wall, 1),
                     str(run_dir), pstats, failsafe, fault_start_ev,
                     round(os.getloadavg()[0], 1), note)
    echo(f"{case.name}: {end}; rmse {rmse}; react {react}; vehicle {row.vehicle}; logs "
         f"{'ok' if row.logs_ok else logs}")
    return row


def _watch_flight(proc, case: FaultCase, proxy, run_dir: Path, timeout: float,
                  sysid: int = 1, rewriter: WireRewriter | None = None):
    """Poll events.txt (5 ms) while the flight runs; start the scheduled fault FAULT_AT s after
    "OFFBOARD active". Returns (fault start on events.txt's clock s or None, wall clock offset
    time.time() - events clock s, an upper bound by one poll, or None)."""
    t_end = time.monotonic() + timeout
    ev_path = run_dir / "events.txt"
    wall_offset = None
    fault_start_ev = None
    scheduled = not case.scheduled
    pos = 0
    while proc.poll() is None and time.monotonic() < t_end:
        time.sleep(0.005)
        if scheduled or not ev_path.exists():
            continue
        with open(ev_path) as f:
            f.seek(pos)
            chunk = f.read()
        if not chunk.endswith("\n"):
            chunk = chunk[:chunk.rfind("\n") + 1]
        pos += len(chunk.encode())
        for line in chunk.splitlines():
            m = _EVENT.match(line)
            if m and m.group(2).startswith("OFFBOARD active"):
                t_ev = float(m.group(1))
                wall_offset = time.time() - t_ev
                start = proxy.now() + FAULT_AT  # the proxy's clock
                fault_start_ev = t_ev + FAULT_AT
                if case.outage is not None:
                    proxy.add_outage(start, case.outage)
                elif case.wire is not None:
                    _wire_at(proxy, rewriter, FAULT_AT, case.wire, sysid)
                else:
                    _px4_inject_at(proxy, start, case, sysid)
                scheduled = True
    return fault_start_ev, wall_offset


def _wire_at(proxy, rewriter: WireRewriter, after: float, mode: str, sysid: int) -> None:
    """Start hostile wire input `after` s from now: the rewriter's mode, or ("second") a second
    autopilot with the vehicle's system id for 3 s."""
    import threading

    from tools.wire_hostile import SecondAutopilot

    if mode == "second":
        second = SecondAutopilot(proxy.send_to_app, sysid=sysid, position=(5.0, 5.0, -8.0))
        threading.Timer(after, second.start).start()
        threading.Timer(after + 3.0, second.stop).start()
    else:
        threading.Timer(after, rewriter.start, (mode,)).start()


def px4_fault_messages(case: FaultCase, sysid: int) -> list[bytes]:
    """The datagram(s) that start `case`'s PX4 fault, in order: PARAM_SET (an INT32, encoded
    bytewise as PX4 does: the float field carries the integer's bytes), then COMMAND_LONG
    MAV_CMD_INJECT_FAILURE (420: unit, type, instance)."""
    import struct

    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    out = []
    if case.param is not None:
        name, value = case.param
        as_float = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        out.append(mav.param_set_encode(sysid, 1, name.encode(), as_float,
                                        mavlink.MAV_PARAM_TYPE_INT32).pack(mav))
    if case.failure is not None:
        unit, ftype, inst = case.failure
        out.append(mav.command_long_encode(sysid, 1, 420, 0, unit, ftype, inst, 0, 0, 0, 0)
                   .pack(mav))
    return out


def _px4_inject_at(proxy, start: float, case: FaultCase, sysid: int) -> None:
    """Send the fault's datagrams to the vehicle at proxy time `start`, from the proxy's
    vehicle socket (the vehicle takes them for the app's; the app only sees what the vehicle
    does next). 3 copies 0.1 s apart (UDP, no retries: injection and PARAM_SET are idempotent)."""
    import threading

    msgs = px4_fault_messages(case, sysid)

    def send() -> None:
        time.sleep(max(start - proxy.now(), 0.0))
        for _ in range(3):
            for m in msgs:
                proxy.send_to_vehicle(m)
            time.sleep(0.1)

    threading.Thread(target=send, daemon=True).start()


ESTIMATOR_POS_HORIZ_REL = 8


def estimate_invalid_at(est_transitions: list[tuple[float, int]], after: float) -> float | None:
    """Time (the transitions' clock) of the first ESTIMATOR_STATUS at or after `after` whose
    flags say the local horizontal position is invalid (PX4: vehicle_local_position.xy_valid)."""
    for t, flags in est_transitions:
        if t >= after and not flags & ESTIMATOR_POS_HORIZ_REL:
            return t
    return None


def px4_estimate_timeline(ulog_path: Path) -> dict:
    """From PX4's ULog (its own clock, s): when local position became invalid in the air
    (vehicle_local_position.xy_valid falling) and when the vehicle first left OFFBOARD
    (vehicle_status.nav_state no longer 14; left_after_s < 0: before the estimate went
    invalid); None where it did not happen."""
    from offboard.ulog import load, topic

    u = load(ulog_path, ["vehicle_local_position", "vehicle_status"])
    lp, vs = topic(u, "vehicle_local_position"), topic(u, "vehicle_status")
    t_invalid = None
    valid = lp["xy_valid"].astype(bool)
    for i in range(1, len(valid)):
        if valid[i - 1] and not valid[i]:
            t_invalid = float(lp["t"][i])
            break
    # the first exit from OFFBOARD (the flight has one offboard period; PX4 shows OFFBOARD
    # again once disarmed, its pre-failsafe mode): before t_invalid when the app left first
    t_left = None
    was_off = False
    for t, n in zip(vs["t"], vs["nav_state"].astype(int), strict=True):
        if n == 14:
            was_off = True
        elif was_off:
            t_left = float(t)
            break
    return {"t_invalid": t_invalid, "t_left_offboard": t_left,
            "left_after_s": None if (t_invalid is None or t_left is None)
            else round(t_left - t_invalid, 3)}


def _end(rc: int | None, hang: bool, result: dict, run_dir: Path) -> tuple[str, str | None]:
    if hang:
        return "hang", None
    failsafe = result.get("failsafe")
    end = result.get("end")
    if end == "complete":
        return "complete", None
    if end == "link_lost":
        return f"link lost: {failsafe}", failsafe
    if end in ("failsafe", "interrupted"):
        return f"failsafe: {failsafe}", failsafe
    err = (run_dir / "fly.stderr").read_text().strip().splitlines() if (
        run_dir / "fly.stderr").exists() else []
    last = next((ln for ln in reversed(err) if ln.strip()), "")
    return f"error (exit {rc}): {last[-160:]}", None


# ----------------------------------------------------------------------------- the table
COLUMNS = ("fault", "level", "end", "rmse", "react_s", "vehicle", "logs", "vehicle_gap_ms",
           "load", "note")


def table_rows(rows: list[CaseResult]) -> list[dict]:
    out = []
    for r in rows:
        bad = [k for k, v in r.logs.items() if not v.get("ok")]
        out.append({"fault": r.fault, "level": r.level, "end": r.end,
                    "rmse": "-" if r.rmse is None else f"{r.rmse:.4f}",
                    "react_s": "-" if r.react_s is None else f"{r.react_s:.3f}",
                    "vehicle": r.vehicle,
                    "logs": ("BAD: " + ", ".join(bad) if bad else
                             "no flight (stopped before arming)"
                             if r.logs.get("csv", {}).get("no_flight") else "intact"),
                    "vehicle_gap_ms": str(round((r.proxy.get("down") or {}).get(
                        "rx_gap_max_ms", 0.0))),
                    "load": "-" if r.load is None else f"{r.load:.1f}", "note": r.note})
    return out


def write_table(rows: list[CaseResult], out_dir: Path, title: str) -> None:
    import csv

    from rich.console import Console
    from rich.table import Table

    flat = table_rows(rows)
    with open(out_dir / "campaign.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[*COLUMNS, "name", "rc", "wall_s", "run_dir"])
        w.writeheader()
        for r, t in zip(rows, flat, strict=True):
            w.writerow({**t, "name": r.name, "rc": r.rc, "wall_s": r.wall_s,
                        "run_dir": r.run_dir})
    (out_dir / "campaign.json").write_text(json.dumps(
        {"title": title, "rows": [asdict(r) for r in rows]}, indent=1, default=str))
    t = Table(title=title)
    for c in COLUMNS:
        t.add_column(c, overflow="fold")
    for r in flat:
        t.add_row(*(r[c] for c in COLUMNS))
    con = Console()
    if not con.is_terminal:
        con = Console(width=160)
    con.print(t)


def markdown_table(rows: list[CaseResult]) -> str:
    flat = table_rows(rows)
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(r[c] for c in COLUMNS) + " |" for r in flat]
    return "\n".join(lines)
