"""`offboard compare`: fly several controllers against the bundled vehicle under the same wind
seed and print a Table 2 style comparison with improvement percentages, paper values beside.

Each controller gets a fresh vehicle process with the same environment and seed. By default
the vehicle runs in lockstep (it advances one 4 ms step per setpoint), which is deterministic
for a seed and faster than real time; --speed F runs it paced at F x real time instead.
Improvement of the first controller over each other one: 100 (baseline - ours) / baseline,
as in the paper (EHGO-RLS-DI vs EHGO-FL: 38.1 % total in Table 2).
"""

from __future__ import annotations

import argparse
import json

from offboard.app.authority import Start
from offboard.app.flight import CONTROLLERS, FlyOptions, new_run_dir, run_flight
from offboard.app.output import CONTROL_OUTPUTS
from offboard.app.results import AXES, PAPER_TABLE2
from offboard.vehicles import VEHICLES, add_px4_param_argument, px4_params_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mission", default="hold_circle_hold")
    p.add_argument("--controllers", default="ehgo-rls-di,ehgo-fl,pid",
                   help="comma-separated; the first is compared with each other one")
    p.add_argument("--seed", type=int, default=7, help="wind seed (the same for every flight)")
    p.add_argument("--sim", default="windy", help="vehicle environment in config/sim/")
    p.add_argument("--output", default="actuator", choices=CONTROL_OUTPUTS,
                   help="bundled vehicle only (on PX4 every controller flies rates; px4-native "
                        "always flies position setpoints)")
    p.add_argument("--vehicle", default="bundled", choices=VEHICLES,
                   help="bundled (default, lockstep) or px4: PX4 SITL in real time, calm air, "
                        "a fresh PX4 per controller")
    p.add_argument("--speed", type=float, default=None,
                   help="real-time factor instead of lockstep (e.g. 2)")
    p.add_argument("--airframe", default=None,
                   help="airframe YAML or name for every controller (default: the vehicle's, "
                        "px4_sih on PX4, paper_hw on the bundled vehicle)")
    p.add_argument("--gains", default=None,
                   help="gains YAML or name for the EHGO controllers (default: the vehicle's; "
                        "the baselines keep their own)")
    add_px4_param_argument(p)
    p.add_argument("--log", dest="log_dir", default=None, metavar="DIR")
    p.add_argument("--json", action="store_true")


def _improvement(ours: float, base: float) -> float:
    from offboard.metrics import improvement

    return improvement(ours, base)


def run(args) -> int:
    names, px4_params = _checked_inputs(args)
    base_dir = new_run_dir(args.log_dir, tag="compare")
    results, ground_truth = _fly_each(args, names, px4_params, base_dir)
    summary = _summary(args, names, results, ground_truth, px4_params)
    (base_dir / "compare.json").write_text(json.dumps(summary, indent=1))
    if args.json:
        print(json.dumps(summary))
    else:
        _print_table(args, names, results, ground_truth, summary, base_dir)
    return 0 if all(r.end == "complete" for r in results.values()) else 1


def _checked_inputs(args) -> tuple[list[str], dict | None]:
    """(the controller names, the --px4-param values); ConfigError on a bad name or file,
    before any vehicle starts."""
    from offboard.config import ConfigError

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    for n in names:
        if n not in CONTROLLERS:
            raise ConfigError(f"--controllers: expected names from {', '.join(CONTROLLERS)}, "
                              f"got {n!r}")
    if len(names) < 2:
        raise ConfigError("--controllers: give at least two controllers")
    px4_params = px4_params_from_args(args)
    if args.airframe is not None:  # bad files before any vehicle starts
        from offboard.airframe import load_airframe

        load_airframe(args.airframe)
    if args.gains is not None:
        from offboard.control.gains import load_gains

        load_gains(args.gains)
    return names, px4_params


def _clock(args) -> tuple[bool, bool]:
    """(flying PX4 SITL, the bundled vehicle in lockstep)."""
    px4 = args.vehicle == "px4"
    return px4, args.speed is None and not px4


def _fly_each(args, names: list[str], px4_params, base_dir):
    """Each controller on a fresh vehicle: (name -> FlightResult, name -> ground-truth RMSe
    where the vehicle has it)."""
    from rich.console import Console

    from offboard.control.factory import EHGO_CONTROLLERS
    from offboard.vehicles import open_vehicle

    err = Console(stderr=True)
    results = {}
    px4, lockstep = _clock(args)
    ground_truth = {}
    for n in names:
        if not args.json:
            how = "PX4 SITL, real time" if px4 else (
                f"{args.sim}, seed {args.seed}, "
                + ("lockstep" if lockstep else f"{args.speed:g}x"))
            err.print(f"[bold]{n}[/]: flying {args.mission} ({how}) ...")
        with open_vehicle(args.vehicle, base_dir / n, sim=args.sim, seed=args.seed,
                          speed=args.speed, lockstep=lockstep, airframe=args.airframe,
                          px4_params=px4_params,
                          px4_instances=args.px4_instance) as v:
            gains = v.gains_for(n, args.gains if n in EHGO_CONTROLLERS else None)
            opts = FlyOptions(url=v.url, mission=args.mission, controller=n,
                              output=v.output_for(n, args.output), airframe=v.airframe,
                              gains=gains, log_dir=str(base_dir / n),
                              safety="lockstep" if lockstep else "default",
                              echo_events=False, start=Start.AUTO,
                              fc_log=False)  # PX4 SITL's own log is read (vehicles.py)
            res = run_flight(opts, dashboard=False)
        results[n] = res
        gt = v.ground_truth(res.log) if res.rmse is not None else None
        if gt is not None:
            ground_truth[n] = gt["gt"]
        if not args.json:
            r = res.rmse or {}
            err.print(f"  {res.end}{': ' + res.failsafe if res.failsafe else ''}; total RMSe "
                      f"{r.get('total', float('nan')):.4f}"
                      + (f" (ground truth {gt['gt']['total']:.4f})" if gt else ""))
    return results, ground_truth


def _summary(args, names: list[str], results, ground_truth, px4_params) -> dict:
    """compare.json (and --json): the setting, each flight, the first's improvements."""
    px4, lockstep = _clock(args)
    first = names[0]
    summary = {
        "mission": args.mission, "vehicle": args.vehicle,
        "sim": None if px4 else args.sim, "seed": None if px4 else args.seed,
        "clock": "real time" if px4 else ("lockstep" if lockstep else f"{args.speed:g}x"),
        "airframe": args.airframe, "gains": args.gains, "px4_params": px4_params,
        "controllers": {n: {"rmse": r.rmse, "rmse_ground_truth": ground_truth.get(n),
                            "end": r.end, "failsafe": r.failsafe,
                            "log": r.log} for n, r in results.items()},
        "improvement_pct": {}, "paper": PAPER_TABLE2,
    }
    r0 = results[first].rmse
    for n in names[1:]:
        rn = results[n].rmse
        if r0 and rn:
            summary["improvement_pct"][f"{first} vs {n}"] = {
                ax: round(_improvement(r0[ax], rn[ax]), 1) for ax in AXES}
    return summary


def _print_table(args, names: list[str], results, ground_truth, summary: dict,
                 base_dir) -> None:
    """The Table 2 style comparison on stdout, the paper's values beside."""
    from rich.console import Console
    from rich.table import Table

    px4, _ = _clock(args)
    first = names[0]
    where = "PX4 SITL (SIH, calm)" if px4 else (f"bundled vehicle in {args.sim} air (seed "
                                                 f"{args.seed})")
    t = Table(title=f"RMSe, {args.mission}, {where} -- Table 2 style")
    t.add_column("RMSe")
    for n in names:
        t.add_column(n, justify="right")
    for n in names[1:]:
        t.add_column(f"impr. vs {n}", justify="right")
    t.add_column("paper RLS-DI", justify="right", style="dim")
    t.add_column("paper FL", justify="right", style="dim")
    t.add_column("paper impr.", justify="right", style="dim")
    pr, pf = PAPER_TABLE2["ehgo-rls-di"], PAPER_TABLE2["ehgo-fl"]
    for ax in AXES:
        row = [ax]
        for n in names:
            rn = results[n].rmse
            row.append(f"{rn[ax]:.4f}" if rn else "-")
        for n in names[1:]:
            imp = summary["improvement_pct"].get(f"{first} vs {n}")
            row.append(f"{imp[ax]:+.1f} %" if imp else "-")
        row += [f"{pr[ax]:.4f}", f"{pf[ax]:.4f}", f"{_improvement(pr[ax], pf[ax]):+.1f} %"]
        t.add_row(*row)
    if ground_truth:  # PX4: the same flights against the ULog's ground truth
        for ax in AXES:
            row = [f"{ax} (ground truth)"]
            row += [f"{ground_truth[n][ax]:.4f}" if n in ground_truth else "-" for n in names]
            g0 = ground_truth.get(first)
            for n in names[1:]:
                gn = ground_truth.get(n)
                row.append(f"{_improvement(g0[ax], gn[ax]):+.1f} %" if g0 and gn else "-")
            t.add_row(*row, "", "", "")
    out = Console()
    if not out.is_terminal:
        out = Console(width=140)
    out.print(t)
    out.print(f"improvement = 100 (baseline - {first}) / baseline; paper: EHGO-RLS-DI vs "
              f"EHGO-FL, hardware, gusts averaging 3.2 m/s\nlogs: {base_dir}")
