"""`offboard campaign`: fly one mission through the link fault injector (sim/linkfault.py), once
per fault and level, and tabulate how each flight ended.

Per case: a fresh vehicle (the bundled one in real time, or PX4 SITL instance 2), a fresh
LinkFaultProxy between it and the app, and `offboard fly` in a subprocess (so a hang is a
timeout, reported as "hang", not a stuck campaign). Continuous faults (loss, delay, bursts,
duplicates, reordering) act on the whole flight, arming and takeoff included, as a bad radio
would. Scheduled faults (outages, PX4 failure injection) start `--fault-at` s (5) of mission
time after the app's "OFFBOARD active" event, which the campaign watches in events.txt.

Columns (CSV, JSON and the printed table):
  fault, level; end (complete / failsafe: reason / link lost / error / hang); rmse (the paper's
  total over the tracking window, m + rad); react_s (s from the fault's start to the app's
  FAILSAFE or LINK LOST event, both on events.txt's clock; continuous faults: "-");
  vehicle (what the vehicle's own downlink said at the end, seen by the proxy before any
  fault: final mode, armed or not, altitude above where it armed); logs (flight.csv,
  events.txt and flight.tlog read back: csv via offboard.log.read_log, the tlog via pymavlink,
  and the tlog reaches within 1 s of the app's last datagram as the proxy saw it);
  vehicle_gap_ms (the longest silence of the vehicle itself, seen by the proxy before any
  fault: a starved vehicle process looks like an outage to the app); load (the
  host's 1-min load average at the flight's end: real-time flights on a shared 2-core machine
  also measure the machine).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from offboard.config import REPO_ROOT, ConfigError

DEFAULT_MISSION = "linkfault"
FAULT_AT = 5.0  # s of mission time: the vehicle is flying the first line at 1 m/s
PX4_INSTANCE = 2


@dataclass
class FaultCase:
    """One row: name (the --faults key), fault and level as printed; per-direction faults as
    DirectionFaults keyword dicts; outage (duration s) or PX4 failure (unit, type) started
    FAULT_AT s into the mission."""

    name: str
    fault: str
    level: str
    faults: dict = field(default_factory=dict)  # both directions
    outage: float | None = None
    failure: tuple[int, int] | None = None
    px4_only: bool = False


# MAVLink FAILURE_UNIT_SENSOR_GPS = 4, FAILURE_TYPE_OFF = 1 (common.xml; PX4's commander
# handles MAV_CMD_INJECT_FAILURE = 420 when SYS_FAILURE_EN = 1, as in SITL)
CASES: tuple[FaultCase, ...] = (
    FaultCase("clean", "clean", "-"),
    FaultCase("loss10", "loss + delay", "10 % each way, 20 +- 10 ms",
              {"loss": 0.10, "delay_ms": 20.0, "jitter_ms": 10.0}),
    FaultCase("loss30", "loss", "30 % each way", {"loss": 0.30}),
    FaultCase("burst", "burst loss", "GE p_enter 0.02, p_leave 0.1 (mean 10)",
              {"burst_enter": 0.02, "burst_leave": 0.1}),
    FaultCase("outage0.3", "outage", "0.3 s both ways", outage=0.3),
    FaultCase("outage2", "outage", "2 s both ways", outage=2.0),
    FaultCase("outage5", "outage", "5 s both ways", outage=5.0),
    FaultCase("dupreorder", "duplicate + reorder", "5 % dup, 5 % held 8 ms",
              {"dup": 0.05, "reorder": 0.05, "reorder_ms": 8.0}),
    FaultCase("gps", "PX4 failure injection", "GPS off (unit 4, type 1)", failure=(4, 1),
              px4_only=True),
)


def _parse_faults(spec: str | None, vehicle: str) -> list[FaultCase]:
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


def check_logs(run_dir: Path, app_last_datagram: float | None) -> dict:
    """Read flight.csv, events.txt and flight.tlog back; each: ok + a few facts."""
    out: dict = {}
    csv = run_dir / "flight.csv"
    try:
        import numpy as np

        from offboard.log import read_log

        d = read_log(csv)
        rows = len(d["t"])
        last_ok = rows > 0 and math.isfinite(float(d["t"][-1])) and \
            math.isfinite(float(d["x"][-1]))
        out["csv"] = {"ok": bool(last_ok), "rows": rows,
                      "tracking_rows": int(np.sum(d["phase"] == "tracking")),
                      "last_failsafe": str(d["failsafe"][-1]) if rows else ""}
    except Exception as e:  # noqa: BLE001 - the point is to report an unreadable log
        out["csv"] = {"ok": False, "error": f"{type(e).__name__}: {e}"}
    items, ev_ok = read_events(run_dir / "events.txt")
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


def _vehicle_end(watch: dict, z_home: float | None) -> str:
    mode, armed, z = watch.get("mode"), watch.get("armed"), watch.get("z")
    if mode is None:
        return "no heartbeat"
    up = None if (z is None or z_home is None) else round(z_home - z, 1) + 0.0  # no "-0.0"
    alt = "" if up is None else f", {up:.1f} m up"
    return f"{mode}, {'armed' if armed else 'disarmed'}{alt}"


def fly_case(case: FaultCase, vehicle: str, mission: str, out_dir: Path, seed: int,
             timeout: float, sim: str = "windy", sim_seed: int = 7,
             echo=print) -> CaseResult:
    """Fly `mission` once under `case` (fresh vehicle, fresh proxy); never raises for a flight
    that goes wrong: that is what the row reports."""
    import contextlib

    from sim.linkfault import DirectionFaults, LinkFaultProxy
    from sim.vehicle import free_udp_port

    run_dir = out_dir / case.name
    run_dir.mkdir(parents=True, exist_ok=True)
    app_port = free_udp_port()
    faults = DirectionFaults(**case.faults)
    t_wall = time.monotonic()
    with contextlib.ExitStack() as stack:
        if vehicle == "bundled":
            from sim.vehicle import spawn_vehicle

            proxy = stack.enter_context(LinkFaultProxy(
                0, app_port, up=DirectionFaults(**case.faults), down=faults, seed=seed))
            stack.enter_context(spawn_vehicle(["--config", sim, "--seed", str(sim_seed),
                                               "--airframe", "paper_hw", "--port-offboard",
                                               str(proxy.vehicle_port)]))
            fly_args = ["--airframe", "paper_hw"]
        else:
            from offboard.px4_sitl import find_px4_sitl, instance_ports, px4_sitl

            launcher = find_px4_sitl()
            if launcher is None:
                raise ConfigError("--vehicle px4: no PX4 SITL found (PX4_SITL)")
            stack.enter_context(px4_sitl(instance=PX4_INSTANCE, launcher=launcher,
                                         ulog_dest=run_dir, keep_workdir=False))
            # PX4 sends to 14540+N: the proxy takes that port once PX4 checked it was free
            proxy = stack.enter_context(LinkFaultProxy(
                instance_ports(PX4_INSTANCE)[0], app_port, up=DirectionFaults(**case.faults),
                down=faults, seed=seed))
            fly_args = ["--airframe", "px4_sih", "--gains", "px4_sih"]
        # where the vehicle stands before it arms: the altitude reference of the vehicle column
        t_end = time.monotonic() + 30.0
        while proxy.watch.snapshot()["z"] is None and time.monotonic() < t_end:
            time.sleep(0.05)
        z_home = proxy.watch.snapshot()["z"]
        cmd = [sys.executable, "-m", "offboard", "fly", "--connect",
               f"udpin://0.0.0.0:{app_port}", "--mission", mission, "--log", str(run_dir),
               "--no-dashboard", "--json", *fly_args]
        env = {**os.environ, "PYTHONPATH": str(REPO_ROOT) + os.pathsep
               + os.environ.get("PYTHONPATH", "")}
        with open(run_dir / "fly.stdout", "w") as fo, open(run_dir / "fly.stderr", "w") as fe:
            proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, env=env, cwd=str(REPO_ROOT))
            try:
                fault_start_ev, _ = _watch_flight(proc, case, proxy, run_dir, timeout)
            finally:
                hang = proc.poll() is None  # timed out (or the campaign was interrupted)
                if hang:
                    proc.kill()
                    proc.wait(10)
        up_last_rx = proxy.up.stats.last_rx or None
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
    react = None
    if fault_start_ev is not None:
        for t, msg in items:
            if t >= fault_start_ev and (msg.startswith("FAILSAFE") or
                                        msg.startswith("LINK LOST")):
                react = round(t - fault_start_ev, 3)
                break
    logs = check_logs(run_dir, up_last_rx)
    rmse = (result.get("rmse") or {}).get("total")
    row = CaseResult(case.name, case.fault, case.level, end, rmse, react,
                     _vehicle_end(watch, z_home),
                     all(v.get("ok") for v in logs.values()), logs,
                     None if hang else proc.returncode, round(time.monotonic() - t_wall, 1),
                     str(run_dir), pstats, failsafe, fault_start_ev,
                     round(os.getloadavg()[0], 1))
    echo(f"{case.name}: {end}; rmse {rmse}; react {react}; vehicle {row.vehicle}; logs "
         f"{'ok' if row.logs_ok else logs}")
    return row


def _watch_flight(proc, case: FaultCase, proxy, run_dir: Path, timeout: float):
    """Poll events.txt (5 ms) while the flight runs; start the scheduled fault FAULT_AT s after
    "OFFBOARD active". Returns (fault start on events.txt's clock s or None, clock offset)."""
    t_end = time.monotonic() + timeout
    ev_path = run_dir / "events.txt"
    offset = None  # proxy clock - events clock, s (upper bound by one poll)
    fault_start_ev = None
    scheduled = case.outage is None and case.failure is None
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
                offset = proxy.now() - t_ev
                start = t_ev + FAULT_AT + offset
                fault_start_ev = t_ev + FAULT_AT
                if case.outage is not None:
                    proxy.add_outage(start, case.outage)
                else:
                    _inject_failure_at(proxy, start, *case.failure)
                scheduled = True
    return fault_start_ev, offset


def _inject_failure_at(proxy, start: float, unit: int, ftype: int) -> None:
    """MAV_CMD_INJECT_FAILURE (420) to the vehicle at proxy time `start`, sent from the proxy's
    vehicle socket (the vehicle takes it for the app's; the app never sees the ACK's meaning,
    it only sees what the vehicle does next). Sent 3 times 0.1 s apart (COMMAND_LONG over UDP)."""
    import threading

    from pymavlink.dialects.v20 import common as mavlink

    def send() -> None:
        time.sleep(max(start - proxy.now(), 0.0))
        mav = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
        sysid = 1 + PX4_INSTANCE
        for i in range(3):
            msg = mav.command_long_encode(sysid, 1, 420, i, unit, ftype, 0, 0, 0, 0, 0)
            proxy.send_to_vehicle(msg.pack(mav))
            time.sleep(0.1)

    threading.Thread(target=send, daemon=True).start()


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
           "load")


def table_rows(rows: list[CaseResult]) -> list[dict]:
    out = []
    for r in rows:
        bad = [k for k, v in r.logs.items() if not v.get("ok")]
        out.append({"fault": r.fault, "level": r.level, "end": r.end,
                    "rmse": "-" if r.rmse is None else f"{r.rmse:.4f}",
                    "react_s": "-" if r.react_s is None else f"{r.react_s:.2f}",
                    "vehicle": r.vehicle,
                    "logs": "intact" if not bad else "BAD: " + ", ".join(bad),
                    "vehicle_gap_ms": str(round((r.proxy.get("down") or {}).get(
                        "rx_gap_max_ms", 0.0))),
                    "load": "-" if r.load is None else f"{r.load:.1f}"})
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


# ----------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vehicle", default="bundled",
                   help="bundled (default; real time, windy, seed 7) or px4 (PX4 SITL "
                        f"instance {PX4_INSTANCE})")
    p.add_argument("--mission", default=DEFAULT_MISSION,
                   help=f"mission (default {DEFAULT_MISSION}, ~21 s tracking)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default runs/<time>-campaign)")
    p.add_argument("--faults", default=None, metavar="CASES",
                   help="comma list of " + ", ".join(c.name for c in CASES) + " (default all "
                        "that apply to the vehicle)")
    p.add_argument("--seed", default="1", metavar="N", help="fault injector seed (default 1)")
    p.add_argument("--timeout", default="150", metavar="S",
                   help="per flight; a flight still running then is a 'hang' (default 150)")


def run(args) -> int:
    from offboard.fly import new_run_dir
    from offboard.mission import load_mission

    if args.vehicle not in ("bundled", "px4"):
        raise ConfigError(f"--vehicle: expected bundled or px4, got {args.vehicle!r}")
    try:
        seed, timeout = int(args.seed), float(args.timeout)
    except ValueError:
        raise ConfigError(f"--seed/--timeout: expected numbers, got {args.seed!r}, "
                          f"{args.timeout!r}") from None
    if not timeout > 0:
        raise ConfigError(f"--timeout: expected > 0 s, got {args.timeout}")
    cases = _parse_faults(args.faults, args.vehicle)
    load_mission(args.mission)  # a bad mission is one line before any vehicle starts
    out_dir = new_run_dir(args.out, tag="campaign")
    rows = []
    for case in cases:
        print(f"campaign: {case.name} ({case.fault}, {case.level}) ...", file=sys.stderr,
              flush=True)
        rows.append(fly_case(case, args.vehicle, args.mission, out_dir, seed, timeout,
                             echo=lambda s: print(s, file=sys.stderr, flush=True)))
    title = (f"offboard campaign --vehicle {args.vehicle} --mission {args.mission} --seed "
             f"{seed} (fault at mission t = {FAULT_AT:g} s)")
    write_table(rows, out_dir, title)
    (out_dir / "campaign.md").write_text(f"{title}\n\n{markdown_table(rows)}\n")
    print(f"table: {out_dir / 'campaign.csv'}, {out_dir / 'campaign.json'}")
    return 0
