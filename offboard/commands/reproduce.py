"""`offboard reproduce table1|discrete`: the paper's simulation results, paper beside ours.

    offboard reproduce table1 [--json] [--plot FILE.png] [--no-sweep] [--check-accuracy]
                              [--placements NAME,...] [--placement-sweep P1,P2,...]
    offboard reproduce discrete [--json] [--plot FILE.png]
    offboard reproduce hardware [--json] [--jobs N]

Settings (every assumption with its reason) are in config/reproduce/table1.yaml,
discrete.yaml and hardware.yaml; --settings FILE uses another file. The work is in offboard/repro/.
"""

from __future__ import annotations

import json
import math
from pathlib import Path


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="which", metavar="WHICH", required=True)
    t = sub.add_parser("table1", help="Section 5 / Table 1: continuous-time controllers compared",
                       description="Section 5 / Table 1: EHGO-RLS-DI vs EHGO-FL vs DOB-CSMC "
                                   "under one input-Jacobian perturbation, then a sweep")
    t.add_argument("--settings", default="table1", help="config/reproduce file (default table1)")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.add_argument("--plot", metavar="FILE.png",
                   help="write Fig. 4 style comparison to FILE.png and Fig. 3 style panels "
                        "of EHGO-RLS-DI to FILE_fig3.png (first 0.5 s: FILE_fig3_start.png)")
    t.add_argument("--no-sweep", action="store_true", help="only the headline perturbation")
    t.add_argument("--check-accuracy", action="store_true",
                   help="also re-run the headline with rtol/atol halved and report the change")
    t.add_argument("--perturbation", type=float, default=None,
                   help="override the headline relative perturbation p (effectiveness 1 + p)")
    t.add_argument("--gains", default=None, metavar="FILE",
                   help="gains file for the EHGO controllers (default: the settings' "
                        "paper_sim), e.g. a variant with rls_di.p_law: discrete")
    t.add_argument("--sweep", default=None, metavar="P1,P2,...",
                   help="override the sweep's relative perturbations (each > -1)")
    t.add_argument("--jobs", type=int, default=None, help="worker processes (default: 2)")
    t.add_argument("--placements", default=None, metavar="NAME,...",
                   help="where the perturbation sits: names from the settings' placements "
                        "or 'all' (default: its default_placements; the first is the headline)")
    t.add_argument("--placement-sweep", default=None, metavar="P1,P2,...",
                   help="sweep of every placement but the first (default: the settings' "
                        "placement_sweep)")
    h = sub.add_parser("hardware", help="Table 2 setting: which vehicle-vs-model differences "
                                        "separate RLS-DI from FL",
                       description="EHGO-RLS-DI vs EHGO-FL on the Table 2 setting offline, "
                                   "one vehicle-vs-model difference at a time "
                                   "(config/reproduce/hardware.yaml)")
    h.add_argument("--settings", default="hardware", help="config/reproduce file")
    h.add_argument("--json", action="store_true", help="print one JSON object")
    h.add_argument("--jobs", type=int, default=None, help="worker processes (default: 2)")
    d = sub.add_parser("discrete", help="Section 6.1: discrete controller step response",
                       description="Section 6.1: rise, peak and settling times at T = 0.004 s")
    d.add_argument("--settings", default="discrete", help="config/reproduce file")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.add_argument("--plot", metavar="FILE.png", help="write the step responses to FILE.png")


def _clean(o):
    """JSON-safe: NaN / inf -> None, numpy scalars -> float."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if hasattr(o, "item") and not isinstance(o, (str, bytes)):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _numbers(flag: str, text: str) -> list[float]:
    """Comma-separated relative perturbations, each > -1 (one-line UserError otherwise)."""
    from offboard.cli import UserError

    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UserError(f"{flag}: expected comma-separated numbers, got {text!r}") from None
    if not vals or any(not v > -1 for v in vals):
        raise UserError(f"{flag}: expected numbers > -1")
    return vals


def _run_table1(args) -> int:
    from dataclasses import replace

    from offboard.repro.settings import load_table1
    from offboard.repro.table1 import format_table1, run_table1

    s = load_table1(args.settings)
    if args.jobs is not None and args.jobs < 1:
        from offboard.cli import UserError

        raise UserError("--jobs: expected an integer >= 1")
    if args.perturbation is not None:
        if not args.perturbation > -1:
            from offboard.cli import UserError

            raise UserError("--perturbation: expected a number > -1")
        s = replace(s, perturbation=float(args.perturbation))
    if args.gains is not None:
        from offboard.control.gains import load_gains

        load_gains(args.gains)  # validate up front: one-line error before any worker starts
        s = replace(s, gains=str(args.gains))
    if args.sweep is not None:
        s = replace(s, sweep=_numbers("--sweep", args.sweep))
    pl_sweep = (_numbers("--placement-sweep", args.placement_sweep)
                if args.placement_sweep is not None else None)
    placements = None
    if args.placements is not None:
        from offboard.cli import UserError

        placements = ([*s.placements] if args.placements.strip() == "all" else
                      [v.strip() for v in args.placements.split(",") if v.strip()])
        bad = [v for v in placements if v not in s.placements]
        if not placements or bad:
            raise UserError(f"--placements: expected names from {', '.join(s.placements)}, "
                            f"got {args.placements!r}")
    res, trajs = run_table1(s, sweep=not args.no_sweep, check_accuracy=args.check_accuracy,
                            jobs=args.jobs, placements=placements, placement_sweep=pl_sweep)
    if args.plot:
        from offboard.plots import fig3, fig4

        out = Path(args.plot)
        fig4(list(trajs.values()), out, title=f"Fig. 4 style: perturbation x{1 + s.perturbation:g}"
             f" on B_d, sigma_X = -3 sin 2t, sigma_Theta = cos t")
        plots = [str(out)]
        if "ehgo-rls-di" in trajs and trajs["ehgo-rls-di"].t.size:
            f3 = out.with_name(out.stem + "_fig3" + (out.suffix or ".png"))
            fig3(trajs["ehgo-rls-di"], f3, title="Fig. 3 style: EHGO-RLS-DI (Section 5)")
            f3s = out.with_name(out.stem + "_fig3_start" + (out.suffix or ".png"))
            fig3(trajs["ehgo-rls-di"], f3s, t_max=0.5,
                 title="Fig. 3 style, first 0.5 s enlarged (observer peaking, tilt limit)")
            plots += [str(f3), str(f3s)]
        res["plots"] = plots
    if args.json:
        print(json.dumps(_clean(res), indent=2))
    else:
        print(format_table1(res))
        if args.plot:
            print("\nplots: " + ", ".join(res["plots"]))
    return 0


def _run_discrete(args) -> int:
    from offboard.repro.discrete import format_discrete, run_discrete
    from offboard.repro.settings import load_discrete

    s = load_discrete(args.settings)
    res, curves = run_discrete(s)
    if args.plot:
        from offboard.plots import step_plot

        res["plots"] = [str(step_plot(curves, args.plot,
                                      title="Section 6.1 step responses (T = 0.004 s)"))]
    if args.json:
        print(json.dumps(_clean(res), indent=2))
    else:
        print(format_discrete(res))
        if args.plot:
            print("\nplot: " + res["plots"][0])
    return 0


def _run_hardware(args) -> int:
    from offboard.repro.hardware import format_hardware, load_hardware, run_hardware

    if args.jobs is not None and args.jobs < 1:
        from offboard.cli import UserError

        raise UserError("--jobs: expected an integer >= 1")
    res = run_hardware(load_hardware(args.settings), jobs=args.jobs)
    print(json.dumps(_clean(res), indent=2) if args.json else format_hardware(res))
    return 0


def run(args) -> int:
    if args.which == "table1":
        return _run_table1(args)
    if args.which == "hardware":
        return _run_hardware(args)
    return _run_discrete(args)
