"""`offboard reproduce table1|discrete`: the paper's simulation results, paper beside ours.

    offboard reproduce table1 [--json] [--plot FILE.png] [--no-sweep] [--check-accuracy]
    offboard reproduce discrete [--json] [--plot FILE.png]

Settings (every assumption with its reason) are in config/reproduce/table1.yaml and
discrete.yaml; --settings FILE uses another file. The work is in offboard/repro/.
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
        from offboard.cli import UserError

        try:
            vals = [float(v) for v in args.sweep.split(",") if v.strip()]
        except ValueError:
            raise UserError(f"--sweep: expected comma-separated numbers, got {args.sweep!r}")\
                from None
        if not vals or any(not v > -1 for v in vals):
            raise UserError("--sweep: expected numbers > -1")
        s = replace(s, sweep=vals)
    res, trajs = run_table1(s, sweep=not args.no_sweep, check_accuracy=args.check_accuracy,
                            jobs=args.jobs)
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


def run(args) -> int:
    if args.which == "table1":
        return _run_table1(args)
    return _run_discrete(args)
