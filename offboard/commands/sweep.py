"""`offboard sweep`: fly a grid of scenarios x controllers x seeds offline, on Dask.

    offboard sweep [--spec default] [--out runs/sweep-<name>] [--workers N | --scheduler URL]

Writes into --out: flights.csv (one row per flight, appended as flights finish), summary.json,
divergence.md (the divergence table) and heatmap_<controller>.png. A rerun with the same --out
flies only the flights not yet in flights.csv. Ctrl-C keeps every finished flight, writes the
summary of what is there and exits 130.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from offboard.config import REPO_ROOT
from offboard.sweep.runner import add_cluster_arguments


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spec", default="default", metavar="FILE",
                   help="config/sweep file or name (default: default)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default runs/sweep-<spec name>); rerun to resume")
    add_cluster_arguments(p)
    p.add_argument("--json", action="store_true", help="print summary.json instead of a table")


def run(args) -> int:
    from offboard.cli import UserError, json_safe
    from offboard.sweep import runner
    from offboard.sweep.plots import heatmaps
    from offboard.sweep.spec import load_sweep
    from offboard.sweep.table import markdown, spec_rows, summarize

    workers = runner.cluster_workers(args)
    spec = load_sweep(args.spec)
    out = Path(args.out) if args.out else REPO_ROOT / "runs" / f"sweep-{spec.name}"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out: cannot create {out}: {e.strerror}") from None
    table = out / "flights.csv"
    done = {r["key"] for r in runner.read_table(table)}
    flights = spec.flights()
    todo = [f for f in flights if f.key not in done]
    run_info: dict = {"this_run": {"flights": 0, "skipped": len(flights) - len(todo)}}
    interrupted = False
    if todo:
        from rich.console import Console

        runner.sigterm_is_interrupt()
        client, cluster = runner.connect(args.scheduler, workers)
        n_workers = len(client.scheduler_info()["workers"])
        writer = runner.TableWriter(table)
        diverged = 0
        t0 = time.perf_counter()
        try:
            with runner.progress_bar() as prog:
                task = prog.add_task(f"sweep {spec.name}: {n_workers} workers", total=len(todo),
                                     rate="")

                def on_row(row: dict) -> None:
                    nonlocal diverged
                    diverged += bool(row.get("diverged"))
                    k = prog.tasks[task].completed + 1
                    dt = time.perf_counter() - t0
                    prog.update(task, advance=1, rate=f"{k / dt:.2f} flights/s, "
                                f"{diverged} diverged")

                def on_start() -> None:
                    nonlocal t0
                    t0 = time.perf_counter()

                _, wall = runner.run_flights(client, todo, writer, on_row, on_start)
        except KeyboardInterrupt:
            interrupted = True
            wall = time.perf_counter() - t0
        finally:
            writer.close()
            client.close()
            if cluster is not None:
                cluster.close()
        kept = len({r["key"] for r in runner.read_table(table)} - done)
        run_info["this_run"] = {
            "flights": kept, "skipped": len(flights) - len(todo), "wall_s": wall,
            "flights_per_s": kept / wall if wall > 0 else None, "workers": n_workers,
            "scheduler": args.scheduler or f"LocalCluster({workers})",
            "interrupted": interrupted}
        if interrupted:
            Console(stderr=True).print(f"interrupted: {kept} finished flights kept in {table}; "
                                       "rerun with the same --out to fly the rest")
    # runs: every run that flew something, oldest first (a resume with nothing left to fly
    # keeps the throughput of the runs that did)
    runs = []
    try:
        runs = json.loads((out / "summary.json").read_text()).get("runs", [])
    except (OSError, ValueError, AttributeError):
        pass
    if run_info["this_run"].get("flights"):
        runs.append(run_info["this_run"])
    run_info["runs"] = runs
    rows = spec_rows(runner.read_table(table), spec)
    summary = summarize(rows, spec, run_info)
    pngs = heatmaps(rows, spec, out)
    summary["heatmaps"] = [str(p) for p in pngs]
    summary["table"] = str(table)
    (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2) + "\n")
    (out / "divergence.md").write_text(markdown(summary))
    if args.json:
        print(json.dumps(json_safe(summary)))
    else:
        _print(summary, out)
    return 130 if interrupted else 0


def _print(summary: dict, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    from offboard.sweep.table import DIVERGENCE_HEADER, divergence_rows

    con = Console()
    tab = Table(title=f"sweep {summary['name']}: {summary['done']} of {summary['flights']} "
                      f"flights, {summary['mission']}")
    for h in DIVERGENCE_HEADER:
        tab.add_column(h)
    for r in divergence_rows(summary):
        tab.add_row(*r)
    con.print(tab)
    tr = summary.get("this_run", {})
    if tr.get("flights"):
        con.print(f"this run: {tr['flights']} flights in {tr['wall_s']:.1f} s on "
                  f"{tr['workers']} workers: {tr['flights_per_s']:.3f} flights/s "
                  f"({tr['skipped']} already done)")
    elif tr.get("skipped"):
        con.print(f"all {tr['skipped']} flights already in the table (nothing flown)")
    con.print(f"written: {out}/flights.csv, summary.json, divergence.md"
              + (f", {len(summary['heatmaps'])} heat maps" if summary["heatmaps"] else ""))
