"""`offboard tune`: gains search for EHGO-RLS-DI on Dask, over a sweep's robustness grid
(offboard.sweep.tune: the spec, the candidates, the score, the gains file written).

    offboard tune [--spec tune] [--out runs/tune-<name>] [--workers N | --scheduler URL]
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from offboard.config import REPO_ROOT
from offboard.sweep.runner import add_cluster_arguments
from offboard.sweep.tune import TuneSpec, load_tune, plan, score, target, write_gains


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spec", default="tune", metavar="FILE",
                   help="config/sweep tune file or name (default: tune)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default runs/tune-<name>); rerun to resume")
    add_cluster_arguments(p)
    p.add_argument("--no-write", action="store_true",
                   help="search and report, but do not write config/gains/<name>.yaml")
    p.add_argument("--gains-dir", default=None, metavar="DIR",
                   help="write the tuned gains file here instead of config/gains/")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args) -> int:
    from offboard.cli import json_safe
    from offboard.sweep import runner
    from offboard.sweep.table import typed

    workers = runner.cluster_workers(args)
    spec = load_tune(args.spec)
    gains_dir = Path(args.gains_dir) if args.gains_dir else None
    if not args.no_write:
        target(spec, gains_dir)  # refuse before flying, not after
    grid, cands, comp = plan(spec)
    out = Path(args.out) if args.out else REPO_ROOT / "runs" / f"tune-{spec.name}"
    out.mkdir(parents=True, exist_ok=True)
    table = out / "flights.csv"
    everything = [f for c in cands for f in c[3]] + comp
    done = {r["key"] for r in runner.read_table(table)}
    todo = [f for f in everything if f.key not in done]
    interrupted = False
    wall = 0.0
    if todo:
        runner.sigterm_is_interrupt()
        client, cluster = runner.connect(args.scheduler, workers)
        writer = runner.TableWriter(table)
        try:
            with runner.progress_bar() as prog:
                task = prog.add_task(f"tune {spec.name}: {len(cands)} candidates",
                                     total=len(todo), rate="")
                _, wall = runner.run_flights(client, todo, writer,
                                      lambda r: prog.update(task, advance=1))
        except KeyboardInterrupt:
            interrupted = True
        finally:
            writer.close()
            client.close()
            if cluster is not None:
                cluster.close()
    rows = {r["key"]: typed(r) for r in runner.read_table(table)}
    results = []
    for i, fac, ov, fl in cands:
        results.append({"index": i, "factors": fac, "overrides": ov, **score(rows, fl)})
    base = results[0]
    feasible = [r for r in results if r["feasible"]]
    best = min(feasible, key=lambda r: r["median_rmse"]) if feasible else None
    baselines = {c: score(rows, [f for f in comp if f.controller == c]) for c in spec.compare}
    with open(out / "candidates.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["candidate", *spec.parameters, "median_rmse", "max_rmse", "diverged",
                    "errors", "flown", "feasible"])
        for r in results:
            w.writerow([r["index"], *(r["factors"][k] for k in spec.parameters),
                        r["median_rmse"], r["max_rmse"], r["diverged"], r["errors"],
                        r["flown"], r["feasible"]])
    written = None
    complete = not interrupted and all(r["flown"] == r["of"] for r in results)
    if best is not None and complete and not args.no_write:
        written = write_gains(spec, best, base, f"offboard tune --spec {args.spec}", gains_dir)
    result = {"spec": spec.file, "grid": spec.grid, "flights": len(everything),
              "flown_this_run": len(todo) if not interrupted else None, "wall_s": wall,
              "base": {k: base[k] for k in ("median_rmse", "max_rmse", "diverged", "feasible")},
              "best": None if best is None else {k: best[k] for k in (
                  "index", "factors", "median_rmse", "max_rmse")},
              "baselines": baselines, "written": str(written) if written else None,
              "candidates_csv": str(out / "candidates.csv"), "interrupted": interrupted}
    (out / "result.json").write_text(json.dumps(json_safe(result), indent=2) + "\n")
    if args.json:
        print(json.dumps(json_safe(result)))
    else:
        _print(result, spec)
    if interrupted:
        return 130
    return 0 if best is not None else 1


def _print(result: dict, spec: TuneSpec) -> None:
    from rich.console import Console
    from rich.table import Table

    def f(v):
        return "-" if v is None else f"{v:.4f}"

    tab = Table(title=f"tune {spec.name} on grid {spec.grid}: median total RMSe, no divergence")
    for h in ("controller / gains", "median RMSe", "max", "diverged"):
        tab.add_column(h)
    b = result["base"]
    tab.add_row(f"{spec.controller} {spec.base_gains} (candidate 0)", f(b["median_rmse"]),
                f(b["max_rmse"]), str(b["diverged"]))
    if result["best"]:
        bb = result["best"]
        tab.add_row(f"{spec.controller} tuned (candidate {bb['index']})", f(bb["median_rmse"]),
                    f(bb["max_rmse"]), "0")
    for c, s in result["baselines"].items():
        tab.add_row(c, f(s["median_rmse"]), f(s["max_rmse"]), str(s["diverged"]))
    con = Console()
    con.print(tab)
    if result["best"] is None:
        con.print("[red]no candidate flew the whole grid without divergence[/]")
    con.print(f"candidates: {result['candidates_csv']}"
              + (f"; gains written: {result['written']}" if result["written"] else ""))
