"""`offboard bench`: controller step time and offline closed-loop simulation speed, measured in
one process (offboard.benchmarks says what each number is)."""

from __future__ import annotations

import json

from offboard.app.bench_shadow import time_shadow_decode
from offboard.benchmarks import (
    TARGET_STEP_US,
    TARGET_STEPS_PER_S,
    time_controller,
    time_simulation,
)
from offboard.control.factory import CONTROLLERS


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--steps", type=int, default=5000,
                   help="timed controller steps per controller (default 5000)")
    p.add_argument("--controllers", default=",".join(CONTROLLERS),
                   help="comma-separated controller names")
    p.add_argument("--airframe", default="paper_hw")
    p.add_argument("--gains", default="paper_hw", help="gains for the EHGO controllers")
    p.add_argument("--mission", default="hold_circle_hold")
    p.add_argument("--sim", default="windy", help="config/sim file for the closed-loop run")
    p.add_argument("--no-sim", action="store_true", help="skip the closed-loop simulation")


def run_bench(args) -> dict:
    from offboard.airframe import load_airframe

    af = load_airframe(args.airframe)
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    step_us = {}
    for n in names:
        step_us[n] = time_controller(n, af, args.gains, steps=args.steps)
    out: dict = {"step_us": step_us, "sim_steps_per_s": None, "mission_realtime_factor": None,
                 "targets": {"ehgo-rls-di_median_us": TARGET_STEP_US,
                             "sim_steps_per_s": TARGET_STEPS_PER_S},
                 "setup": {"airframe": args.airframe, "gains": args.gains, "dt_s": 0.004,
                           "steps": args.steps, "mission": args.mission, "sim": args.sim}}
    rls = step_us.get("ehgo-rls-di") or time_controller("ehgo-rls-di", af, args.gains,
                                                        steps=args.steps)
    out["shadow_decode"] = time_shadow_decode(af, rls["median"], n=args.steps)
    if not args.no_sim:
        sim = time_simulation(af, args.gains, args.mission, args.sim)
        out["sim_steps_per_s"] = sim["sim_steps_per_s"]
        out["mission_realtime_factor"] = sim["mission_realtime_factor"]
        out["simulation"] = sim
    return out


def format_bench(res: dict) -> str:
    lines = ["controller step time (update(), 250 Hz parameters), microseconds:",
             f"{'controller':<13}{'median':>9}{'p99':>9}{'mean':>9}"]
    for n, d in res["step_us"].items():
        lines.append(f"{n:<13}{d['median']:>9.1f}{d['p99']:>9.1f}{d['mean']:>9.1f}")
    lines.append(f"target: ehgo-rls-di median <= {TARGET_STEP_US:g} us")
    sd = res["shadow_decode"]
    lines.append(f"shadow streams per cycle (SERVO_OUTPUT_RAW {sd['servo_output_raw_us']:.1f} + "
                 f"ATTITUDE_TARGET {sd['attitude_target_us']:.1f} us, Python decode + handler): "
                 f"{sd['per_cycle_over_step']:.2f} x the ehgo-rls-di step")
    if res.get("sim_steps_per_s") is not None:
        s = res["simulation"]
        lines.append("")
        lines.append(f"offline closed loop (ehgo-rls-di, {res['setup']['mission']}, "
                     f"sim {res['setup']['sim']}): {s['control_steps']} control steps in "
                     f"{s['wall_s']:.2f} s")
        lines.append(f"  {res['sim_steps_per_s']:,.0f} control steps/s (target >= "
                     f"{TARGET_STEPS_PER_S:,.0f}), real-time factor "
                     f"{res['mission_realtime_factor']:.1f}x")
        c = s.get("components_us", {})
        if c:
            lines.append("  per step, median us: " + ", ".join(
                f"{k} {v:.1f}" for k, v in c.items() if v is not None)
                + f" (+ controller {res['step_us'].get('ehgo-rls-di', {}).get('median', 0):.1f}"
                  " in the table above)")
    return "\n".join(lines)


def run(args) -> int:
    res = run_bench(args)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(format_bench(res))
    return 0
