"""`python -m tools.jitter [SECONDS] [--json]`: the timing floor of this host for a 250 Hz loop.

Runs the vehicle's pacing with no work at all (absolute 4 ms deadlines, select() sleeps, late
steps caught up at once, as in Vehicle.run) and reports the same figures the app's targets use
(|period - 4 ms| p99, periods over 8 ms, wake-up lateness). Then it spins for a second window
and splits every gap of more than 1 ms in the clock into time the thread was charged as its own
CPU time (the virtual CPU itself was not running: host preemption, invisible to the guest's
scheduler and to SCHED_FIFO) and time it was descheduled by the guest. If this no-work loop
already misses the targets, neither the vehicle nor the app can meet them on this host.
"""

from __future__ import annotations

import json
import select
import sys
import time

import numpy as np

PERIOD = 0.004


def paced(seconds: float) -> dict:
    """A no-work 250 Hz loop paced like the vehicle's real-time loop."""
    pc = time.perf_counter
    n = max(2, int(seconds / PERIOD))
    late = np.empty(n)
    t0 = pc()
    for k in range(n):
        deadline = t0 + (k + 1) * PERIOD
        while True:
            remaining = deadline - pc()
            if remaining <= 0:
                break
            select.select([], [], [], remaining)
        late[k] = pc() - deadline
    return figures(late)


def figures(late: np.ndarray) -> dict:
    """The loop's figures from each cycle's wake-up lateness s past its absolute deadline."""
    n = len(late)
    period = np.diff(late) + PERIOD
    err = np.abs(period - PERIOD) * 1e3
    return {"cycles": n, "period_err_p50_ms": round(float(np.median(err)), 3),
            "period_err_p99_ms": round(float(np.percentile(err, 99)), 3),
            "period_err_max_ms": round(float(err.max()), 2),
            "period_err_over_0_5ms": int((err > 0.5).sum()),
            "periods_over_8ms": int((period > 0.008).sum()),
            "late_over_1ms": int((late > 0.001).sum()),
            "late_max_ms": round(float(late.max() * 1e3), 2)}


def stalls(seconds: float) -> dict:
    """Gaps > 1 ms in a spinning thread, split into CPU-charged and descheduled time."""
    pc, tt = time.perf_counter, time.thread_time
    end = pc() + seconds
    last, last_cpu = pc(), tt()
    charged: list[float] = []
    desched: list[float] = []
    while True:
        now, cpu = pc(), tt()
        gap = now - last
        if gap > 0.001:
            (charged if cpu - last_cpu > 0.8 * gap else desched).append(gap)
        last, last_cpu = now, cpu
        if now > end:
            break
    return {"seconds": seconds,
            "cpu_charged_gaps": len(charged), "cpu_charged_ms": round(sum(charged) * 1e3, 1),
            "cpu_charged_max_ms": round(max(charged, default=0.0) * 1e3, 2),
            "cpu_charged_over_8ms": sum(g > 0.008 for g in charged),
            "descheduled_gaps": len(desched), "descheduled_ms": round(sum(desched) * 1e3, 1),
            "descheduled_max_ms": round(max(desched, default=0.0) * 1e3, 2)}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in argv
    rest = [a for a in argv if a != "--json"]
    seconds = float(rest[0]) if rest else 30.0
    res = {"paced": paced(seconds), "stalls": stalls(min(seconds, 10.0))}
    if as_json:
        print(json.dumps(res))
    else:
        p, s = res["paced"], res["stalls"]
        print(f"no-work 250 Hz loop, {p['cycles']} cycles: |period - 4 ms| p50/p99/max "
              f"{p['period_err_p50_ms']}/{p['period_err_p99_ms']}/{p['period_err_max_ms']} ms, "
              f"{p['period_err_over_0_5ms']} over 0.5 ms, {p['periods_over_8ms']} periods over "
              f"8 ms, {p['late_over_1ms']} wake-ups late > 1 ms (max {p['late_max_ms']} ms)\n"
              f"spinning {s['seconds']:g} s: {s['cpu_charged_gaps']} gaps > 1 ms charged as "
              f"own CPU time ({s['cpu_charged_ms']} ms, max {s['cpu_charged_max_ms']} ms, "
              f"{s['cpu_charged_over_8ms']} over 8 ms: the virtual CPU was not running), "
              f"{s['descheduled_gaps']} descheduled ({s['descheduled_ms']} ms, max "
              f"{s['descheduled_max_ms']} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
