"""`python -m tools.cpu_profile`: the control loop on a small CPU, CPU per component.

A Raspberry Pi 4 core runs this Python code roughly 3x slower than one core of the 2-core x86
test host (Cortex-A72 at 1.5-1.8 GHz against a ~3 GHz x86; an assumption, not measured here).
So the app is confined to ONE core (sched_setaffinity, as `taskset -c 1`) and shares it with
`--load` busy processes pinned to the same core: with 2 of them the scheduler gives the app
about a third of the core, comparable to a Pi 4 core to itself. The bundled vehicle runs in its
own process, unconfined (it is the flight controller, not the companion).

One short real-time flight (fly(), as `offboard fly`), then CPU per component, from the
kernel's per-thread CPU time (/proc/self/task/*/stat, utime + stime) over the flight:
  - "threads": every thread but the asyncio one: MAVSDK's C++ receive/send threads and the
    Python telemetry callbacks they run (they take the GIL), the executor threads MAVSDK's
    actions run in, and the tlog forwarder (no thread has a name of its own to tell them
    apart: compare a run with --no-tlog);
  - "loop": the asyncio thread (the control loop: controller step, safety checks, setpoint
    send, log rows), split further by measured unit costs: "controller" = cycles x one
    Controller.update (timed here, same gains), "logging" = rows x one FlightLog row write;
  - "tlog_encoder": the raw-traffic recorder's encoder, a child process.
What a user can switch off when it is tight is printed with the numbers (--no-tlog, the
dashboard: `--no-dashboard`, which this profile never starts).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import resource
import sys
import time
from pathlib import Path

CORE = 1  # the core the app is confined to (the last of the two on the test host)
LOAD_DEFAULT = 2
MISSION = """name: cpu_profile_line
frame: relative
start_altitude: 2.5
segments:
  - {type: hold, duration: 2.0}
  - {type: line, by: [2.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 4.0}
"""


def _busy(core: int) -> None:
    os.sched_setaffinity(0, {core})
    while True:
        pass


def thread_cpu() -> dict[tuple[int, str], float]:
    """CPU s per (thread id, name) of this process (utime + stime from /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[tuple[int, str], float] = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            stat = Path(f"/proc/self/task/{tid}/stat").read_text()
            comm = Path(f"/proc/self/task/{tid}/comm").read_text().strip()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        name = "main" if int(tid) == os.getpid() else comm
        out[(int(tid), name)] = (int(fields[11]) + int(fields[12])) / tick
    return out


async def _sampled(coro, seen: dict, period: float = 0.25):
    """Run coro while recording each thread's newest CPU time every `period` s: MAVSDK's
    threads end with the link (before the flight returns), so their CPU is read while they
    live."""
    async def sample():
        while True:
            seen.update(thread_cpu())
            await asyncio.sleep(period)
    task = asyncio.create_task(sample())
    try:
        return await coro
    finally:
        task.cancel()
        seen.update(thread_cpu())


def _classify(name: str) -> str:
    # CPython 3.11 and MAVSDK leave every thread named after the binary ("python"), so the
    # asyncio thread is told apart by its id and all others are counted together
    return "loop" if name == "main" else "threads"


def unit_costs(tmp: Path, n: int = 2000) -> dict[str, float]:
    """s per Controller.update (flight gains, paper_hw) and per FlightLog row, on this CPU
    (measured inside the confined process, so under the same share of the core)."""
    from offboard.airframe import load_airframe
    from offboard.benchmarks import measurement_sequence
    from offboard.control import build_controller
    from offboard.control.factory import FLIGHT_GAINS
    from offboard.log import FlightLog

    af = load_airframe("paper_hw")
    ctl = build_controller("ehgo-rls-di", af, FLIGHT_GAINS, dt=0.004)
    seq = measurement_sequence(n, 0.004)
    t0 = time.process_time()
    for meas, ref in seq:
        ctl.update(meas, ref)
    step = (time.process_time() - t0) / n
    # a row as the control loop writes it (offboard.app.runtime ControlLoop._record): ~30 floats
    extra = ["t_vehicle", "sp_p", "sp_q", "sp_r", "sp_thrust", "period_ms", "compute_ms",
             "latency_ms", "phase", "failsafe"]
    names = ["x", "y", "z", "xr", "yr", "zr", "vxr", "vyr", "vzr", "phi", "theta", "psi",
             "psir", "thrust", "tau_x", "tau_y", "tau_z", "phi_v", "theta_v", "p_sp", "q_sp",
             "r_sp", *extra[:-2]]
    t0 = time.process_time()
    with FlightLog(tmp / "unit.csv", extra_columns=extra, meta={}) as log:
        for i in range(n):
            row = {k: 0.1234567 * i for k in names}
            log.write_row({**row, "t": i * 0.004, "segment": "hold", "phase": "tracking",
                           "failsafe": ""})
    return {"controller_s": step, "log_row_s": (time.process_time() - t0) / n}


def profile(load: int = LOAD_DEFAULT, tlog: bool = True, out_dir: str | None = None) -> dict:
    """Fly the profile mission on the bundled vehicle with this process on CORE and `load`
    busy processes beside it; returns the numbers (see the module docstring)."""
    import tempfile

    from offboard.app.flight import FlyOptions, fly
    from offboard.log import read_log
    from sim.vehicle import spawn_vehicle

    tmp = Path(out_dir or tempfile.mkdtemp(prefix="cpu-profile-"))
    tmp.mkdir(parents=True, exist_ok=True)
    mission = tmp / "mission.yaml"
    mission.write_text(MISSION)
    core = min(CORE, os.cpu_count() - 1)
    with spawn_vehicle(["--seed", "3"]) as ep:  # started before confining: not on our core
        os.sched_setaffinity(0, {core})
        ctx = mp.get_context("fork")
        hogs = [ctx.Process(target=_busy, args=(core,), daemon=True) for _ in range(load)]
        for h in hogs:
            h.start()
        try:
            units = unit_costs(tmp)
            c0, w0 = thread_cpu(), time.perf_counter()
            ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            c1: dict = {}
            res = asyncio.run(_sampled(fly(FlyOptions(
                url=ep.offboard_url, mission=str(mission), output="rates",
                log_dir=str(tmp / "run"), echo_events=False, tlog=tlog)), c1))
            wall = time.perf_counter() - w0
            ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        finally:
            for h in hogs:
                h.kill()
            os.sched_setaffinity(0, set(range(os.cpu_count())))
    by: dict[str, float] = {}
    for key, v in c1.items():
        k = _classify(key[1])
        by[k] = by.get(k, 0.0) + v - c0.get(key, 0.0)
    children = (ch1.ru_utime + ch1.ru_stime) - (ch0.ru_utime + ch0.ru_stime)
    log = read_log(res.log)
    rows = len(log["t"])
    cycles = int(res.timing.get("cycles", 0))
    ctl = cycles * units["controller_s"]
    logging = rows * units["log_row_s"]
    loop_rest = max(by.get("loop", 0.0) - ctl - logging, 0.0)
    pct = {k: round(100 * v / wall, 1) for k, v in (
        ("threads", by.get("threads", 0.0)), ("controller", ctl), ("logging", logging),
        ("loop_other", loop_rest), ("tlog_encoder", children))}
    t = res.timing
    return {
        "load": load, "core": core, "tlog": tlog, "end": res.end, "failsafe": res.failsafe,
        "rmse_total": (res.rmse or {}).get("total"), "wall_s": round(wall, 1),
        "cpu_percent_of_one_core": pct,
        "app_total_percent": round(sum(pct.values()), 1),
        "unit_us": {k: round(v * 1e6, 1) for k, v in units.items()},
        "loop": {k: t.get(k) for k in ("rate_hz", "period_err_p99_ms", "latency_p99_ms",
                                       "compute_p99_ms", "overruns", "stale_cycles")},
        "log": res.log,
    }


def format_profile(r: dict) -> str:
    p = r["cpu_percent_of_one_core"]
    lines = [f"cpu profile: app on core {r['core']} with {r['load']} busy processes on it "
             f"(~1/{r['load'] + 1} of the core), tlog {'on' if r['tlog'] else 'off'}: "
             f"{r['end']}{' (' + r['failsafe'] + ')' if r['failsafe'] else ''}, RMSe total "
             f"{r['rmse_total']}",
             "  CPU, % of one core over the flight: " + ", ".join(f"{k} {v}" for k, v in
                                                                   p.items())
             + f"; total {r['app_total_percent']}",
             f"  unit costs: controller step {r['unit_us']['controller_s']} us, log row "
             f"{r['unit_us']['log_row_s']} us (measured on the confined core)",
             "  loop: " + ", ".join(f"{k} {v}" for k, v in r["loop"].items()),
             "  when it is tight: --no-tlog (the tlog row above), --no-dashboard (a process of "
             "its own), --rt-priority N (SCHED_FIFO for the loop)"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.cpu_profile",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--load", type=int, default=LOAD_DEFAULT,
                   help=f"busy processes sharing the app's core (default {LOAD_DEFAULT})")
    p.add_argument("--no-tlog", action="store_true", help="fly without the tlog recorder")
    p.add_argument("--out", default=None, help="directory for the flight (default: a temp dir)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if args.load < 0:
        print("cpu_profile: --load: expected >= 0", file=sys.stderr)
        return 2
    r = profile(args.load, not args.no_tlog, args.out)
    print(json.dumps(r) if args.json else format_profile(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
