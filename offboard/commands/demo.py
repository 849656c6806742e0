"""`offboard demo`: the first thing a new user sees.

Starts the bundled PX4-like vehicle in real time in its own process (mean wind 3.2 m/s with
Dryden gusts, fixed seed: config/sim/windy.yaml), flies missions/hold_circle_hold.yaml (the
paper's Section 6.4 experiment) with EHGO-RLS-DI through MAVSDK at 250 Hz (actuator output,
which the bundled vehicle accepts), then prints a Table 2 style per-axis RMSe with the paper's
hardware values beside ours, the loop timing against its targets, and writes the log, the
.tlog and the Fig. 6 style plot to runs/<UTC time>-demo/.
"""

from __future__ import annotations

import argparse
import json
import sys

from offboard.app.authority import Start
from offboard.app.flight import FlyOptions, exit_code, new_run_dir, run_flight
from offboard.app.output import CONTROL_OUTPUTS

DEMO_SEED = 7
DEMO_SIM = "windy"
DEMO_MISSION = "hold_circle_hold"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from offboard.control.factory import FLIGHT_CONTROLLERS as CONTROLLERS
    from offboard.vehicles import VEHICLES, add_px4_param_argument

    p.add_argument("--vehicle", default="bundled", choices=VEHICLES,
                   help="bundled (default): our PX4-like simulator; px4: PX4 SITL with its SIH "
                        "quad ($PX4_SITL or ../shared/px4-sitl/run), calm air, rates output")
    p.add_argument("--controller", default="ehgo-rls-di", choices=CONTROLLERS)
    add_px4_param_argument(p)
    p.add_argument("--output", default="actuator", choices=CONTROL_OUTPUTS,
                   help="bundled vehicle only (PX4 v1.14+ flies rates)")
    p.add_argument("--mission", default=DEMO_MISSION, help="mission (default hold_circle_hold)")
    p.add_argument("--sim", default=DEMO_SIM, help="vehicle environment in config/sim/ "
                   "(default windy: 3.2 m/s mean wind + Dryden gusts)")
    p.add_argument("--seed", type=int, default=DEMO_SEED, help="wind seed")
    p.add_argument("--log", dest="log_dir", default=None, metavar="DIR")
    p.add_argument("--no-dashboard", action="store_true")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="SCHED_FIFO priority N for the app and the vehicle (needs root)")
    p.add_argument("--no-plot", action="store_true", help=argparse.SUPPRESS)


def run(args) -> int:
    from rich.console import Console

    from offboard.app.flight import set_rt_priority, use_dashboard
    from offboard.app.results import plot_flight, print_rmse_table, print_timing
    from offboard.vehicles import px4_params_from_args

    px4_params = px4_params_from_args(args)  # bad input before anything starts
    con = Console(stderr=True)
    run_dir = new_run_dir(args.log_dir, tag="demo")
    dash = use_dashboard(args)
    note = set_rt_priority(args.rt_priority)  # before the vehicle starts: it inherits it
    if note and not args.json:
        con.print(note)
    from offboard.vehicles import open_vehicle

    px4 = args.vehicle == "px4"
    where = ("PX4 SITL (PX4's own flight stack, SIH quad, calm air)" if px4 else
             f"the bundled PX4-like vehicle (real time, {args.sim} environment, seed {args.seed})")
    if not args.json:
        con.print(f"[bold]offboard demo[/]: {where} flies [bold]{args.mission}[/] with "
                  f"[bold]{args.controller}[/] through MAVSDK. About 90 s: takeoff, mission, "
                  "landing.")
    with open_vehicle(args.vehicle, run_dir, sim=args.sim, seed=args.seed,
                      px4_params=px4_params, px4_instances=args.px4_instance) as v:
        opts = FlyOptions(url=v.url, mission=args.mission, controller=args.controller,
                          output=v.output_for(args.controller, args.output),
                          airframe=v.airframe, gains=v.gains_for(args.controller),
                          log_dir=str(run_dir), echo_events=not dash and not args.json,
                          title="offboard demo", start=Start.AUTO,
                          fc_log=False)  # PX4 SITL's own log is read (vehicles.py)
        res = run_flight(opts, dash)
    gt = v.ground_truth(res.log) if res.rmse is not None else None
    plot = None
    if not args.no_plot and res.rmse is not None:
        from offboard.log import read_log

        plot = str(plot_flight(read_log(res.log), run_dir / "fig6.png",
                               f"{args.controller}, {args.mission}, "
                               + ("PX4 SITL" if px4 else f"{args.sim} seed {args.seed}")))
    if args.json:
        print(json.dumps({**res.summary_json(), "plot": plot, "vehicle": args.vehicle,
                          "rmse_ground_truth": gt["gt"] if gt else None,
                          "hover_thrust": gt.get("hover_thrust") if gt else None}))
        return exit_code(res)
    out = Console()
    if not out.is_terminal:
        out = Console(width=120)
    air = "PX4 SITL, calm" if px4 else f"{args.sim} air"
    print_rmse_table(res.rmse, title=f"RMSe, {args.controller}, {air} "
                     "| paper Table 2 (hardware)", console=out)
    if gt is not None:
        from offboard.ulog import format_report

        out.print(format_report(gt))
    print_timing(res.timing, console=out)
    if res.failsafe:
        out.print(f"[red]failsafe: {res.failsafe}[/]")
    out.print(f"log: {res.log}\ntlog: {res.tlog}\nplot: {plot}\n"
              f"next: offboard report {res.log} --plot fig.png | offboard compare --mission "
              f"{args.mission} --controllers ehgo-rls-di,ehgo-fl,pid")
    sys.stdout.flush()
    return exit_code(res)
