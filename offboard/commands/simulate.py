"""`offboard simulate`: fly a mission offline against the sim/ plant (offboard.simulate) and
print its RMSe beside the paper's."""

from __future__ import annotations

import argparse
import json

from offboard.cli import UserError, json_safe
from offboard.simulate import PAPER_TABLE1, SIM_OUTPUTS, SimResult, simulate


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mission", required=True, help="missions/X.yaml or a bundled name")
    p.add_argument("--controller", required=True,
                   help="ehgo-rls-di | ehgo-fl | dob-csmc | pid")
    p.add_argument("--airframe", default="paper_hw", help="config/airframes file or name")
    p.add_argument("--gains", default=None, help="gains file or name (default: the controller's)")
    p.add_argument("--sim", default=None, metavar="FILE",
                   help="config/sim file or name (default: default, or paper_sim for absolute "
                        "missions)")
    p.add_argument("--wind", type=float, default=None, metavar="M/S",
                   help="mean wind speed (turns Dryden gusts on)")
    p.add_argument("--seed", type=int, default=0, help="wind and noise seed")
    p.add_argument("--output", choices=SIM_OUTPUTS, default="wrench")
    p.add_argument("--t-end", type=float, default=None, help="s (default: mission duration)")
    p.add_argument("--dt", type=float, default=0.004, help="control period, s")
    p.add_argument("--window", default=None, metavar="T0:T1",
                   help="RMSe window in s (default: the whole flight, 0:t_end)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--log", default=None, metavar="FILE", help="write the flight log CSV")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="Fig. 6 style plot")


def _paper_values(controller: str, mission: str) -> dict | None:
    if mission.startswith("hold_circle_hold"):
        from offboard.app.results import PAPER_TABLE2

        return PAPER_TABLE2.get(controller)
    if mission == "paper_sim" and isinstance(PAPER_TABLE1.get(controller), float):
        return {"total": PAPER_TABLE1[controller]}
    return None


def _print_table(res: SimResult) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console()
    paper = _paper_values(res.controller, res.mission)
    title = f"{res.controller} on {res.mission}: RMSe over {res.rmse_window[0]:g}-" \
            f"{res.rmse_window[1]:g} s"
    tab = Table(title=title)
    tab.add_column("axis")
    tab.add_column("ours (measured)", justify="right")
    tab.add_column("ours (truth)", justify="right")
    if paper:
        tab.add_column("paper", justify="right", style="dim")
    for ax in ("x", "y", "z", "psi", "total"):
        unit = {"psi": " rad", "total": ""}.get(ax, " m")
        cells = [f"{ax}{unit}", f"{res.rmse[ax]:.4f}", f"{res.rmse_true[ax]:.4f}"]
        if paper:
            v = paper.get(ax)
            cells.append(f"{v:.4f}" if isinstance(v, float) else "")
        tab.add_row(*cells)
    con.print(tab)
    con.print(f"environment: {res.environment}; seed {res.seed}; output {res.meta['output']}")
    if res.diverged:
        con.print(f"[red]DIVERGED: {res.reason}[/]")
    con.print(f"{res.steps} control steps in {res.wall_s:.2f} s: {res.steps_per_s:,.0f} steps/s, "
              f"{res.realtime_factor:.0f}x real time")


def run(args) -> int:
    from sim.environment import load_environment

    if args.wind is not None and args.wind < 0:
        raise UserError(f"--wind: expected a speed >= 0 m/s, got {args.wind}")
    if not args.dt > 0:
        raise UserError(f"--dt: expected a period > 0 s, got {args.dt}")
    from offboard.mission import load_mission

    window = None
    if args.window:
        try:
            a, b = args.window.split(":")
            window = (float(a) if a else None, float(b) if b else None)
        except ValueError:
            raise UserError(f"--window: expected T0:T1 in s, got {args.window!r}") from None
    mission = load_mission(args.mission)
    sim_name = args.sim or ("paper_sim" if mission.frame == "absolute" else "default")
    env = load_environment(sim_name, wind=args.wind, seed=None)
    try:
        res = simulate(args.controller, mission, args.airframe, env, t_end=args.t_end,
                       dt=args.dt, seed=args.seed, output=args.output, log=args.log,
                       gains=args.gains, rmse_window=window)
    except OSError as e:
        raise UserError(f"--log: cannot write {args.log}: {e.strerror}") from None
    if args.plot:
        from offboard.app.results import plot_flight

        plot_flight(res.arrays, args.plot, title=f"{res.controller} / {res.mission} (offline)")
    if args.json:
        d = res.as_dict()
        d["log"] = args.log
        d["plot"] = args.plot
        print(json.dumps(json_safe(d)))
    else:
        _print_table(res)
        if args.log:
            print(f"log: {args.log}")
        if args.plot:
            print(f"plot: {args.plot}")
    return 1 if res.diverged else 0
