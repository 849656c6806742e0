"""Tables of measured results in docs/ are generated from the stored result files in
docs/results/, so re-measuring changes a data file, never the prose around its table.

    python -m tools.doc_tables            rewrite every generated table in docs/ and README.md
    python -m tools.doc_tables --check    exit 1 naming each table that is out of date

A generated table sits between two markers in the markdown:

    <!-- table px4_compare digits=3 axes=estimate -->
    ...                                   (written by this script)
    <!-- end table -->

NAME is docs/results/NAME.yaml (runs of a comparison, as px4_compare.yaml) or NAME.json, a
command's own --json output stored as it is (a re-run replaces the file): the campaign.json
`offboard campaign` writes, or `offboard reproduce table1 --json`. For a
.yaml, options: digits (decimals of a total, default
3), axes ("all", "estimate" or "none": which rows show the per-axis values beside a total),
runs (a comma list of run ids: only those, in that order; default all). The ratio column
(first over second controller of the file's `ratio`) is computed here, never typed. For a
campaign .json: cols (a comma list of offboard.campaign.COLUMNS, default fault, level, end, rmse,
react_s, vehicle, logs, note), formatted as the campaign formats its own table. A stored
`offboard reproduce table1 --json` gives four views: view=table1 (the default); view=sweep, the
sweep over p; view=placements, each placement's headline (terms= a comma list of placements
whose x/y/z/psi terms show); view=placement_sweep, RLS-DI / FL at each swept p (placements= the
columns). `offboard reproduce discrete --json` gives the Section 6.1 step responses, `offboard
reproduce hardware --json` one mission's differences by gains pair (mission=NAME), `offboard
bench --json` the step times and the closed loop's speed.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
BLOCK = re.compile(r"(<!-- table (?P<name>[\w-]+)(?P<opts>[^>]*)-->\n)(?P<body>.*?)"
                   r"(<!-- end table -->)", re.S)
AXES = ("x", "y", "z", "psi")
CAMPAIGN_COLUMNS = ("fault", "level", "end", "rmse", "react_s", "vehicle", "logs", "note")


def _cell(r: dict | None, digits: int, axes: bool) -> str:
    if not r:
        return ""
    s = f"{r['total']:.{digits}f}"
    parts = [f"{a} {r[a]:.3f}" for a in AXES if axes and a in r]
    return s + (f" ({', '.join(parts)})" if parts else "")


def render(data: dict, digits: int = 3, axes: str = "all", runs: tuple[str, ...] = ()) -> str:
    """The markdown table of one result file (docs/results/NAME.yaml, loaded)."""
    ctrls = list(data["controllers"])
    num, den = data["ratio"]
    head = ["run", "against", *ctrls, f"{num} / {den}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    by_id = {r["id"]: r for r in data["runs"]}
    for run in [by_id[i] for i in runs] if runs else data["runs"]:
        show = axes == "all" or (axes == "estimate" and run["against"] == "estimate")
        rm = run["rmse"]
        ratio = (f"{rm[num]['total'] / rm[den]['total']:.2f}"
                 if num in rm and den in rm else "")
        cells = [run["label"], run["against"], *(_cell(rm.get(c), digits, show) for c in ctrls),
                 ratio]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def render_campaign(data: dict, cols: tuple[str, ...] = CAMPAIGN_COLUMNS) -> str:
    """The markdown table of a stored campaign.json (offboard.campaign's own cell format)."""
    from offboard.campaign import CaseResult, table_rows

    flat = table_rows([CaseResult(**r) for r in data["rows"]])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(r[c]) for c in cols) + " |" for r in flat]
    return "\n".join(lines) + "\n"


NAMES = {"ehgo-rls-di": "EHGO-RLS-DI", "ehgo-fl": "EHGO-FL", "dob-csmc": "DOB-CSMC"}


def render_table1(data: dict) -> str:
    """Table 1 beside the paper from a stored `offboard reproduce table1 --json` (headline
    placement): RMSe over the window and its halves, and RLS-DI's improvement over FL."""
    w0, w1 = data["window_s"]
    half = list(data["controllers"]["ehgo-rls-di"]["windows"])
    lines = [f"| controller | paper | ours {w0:g}-{w1:g} s | diff | "
             + " | ".join(f"{h} s" for h in half) + " |", "|" + "---|" * (4 + len(half))]
    for name, c in data["controllers"].items():
        paper = data["paper"].get(name)
        diff = "-" if c.get("vs_paper_pct") is None else f"{c['vs_paper_pct']:+.1f} %"
        ours = f"{c['rmse']:.4f}" if c.get("rmse") is not None else c.get("status", "")
        lines.append(f"| {NAMES.get(name, name)} | "
                     + (f"{paper:.4f}" if isinstance(paper, float) else f'"{paper}"')
                     + f" | {ours} | {diff} | "
                     + " | ".join(f"{c['windows'][h]:.4f}" for h in half) + " |")
    lines.append(f"| RLS-DI better than FL by | {data['paper']['improvement_pct']:.2f} % | "
                 f"{data['improvement_pct']:+.4f} % | | " + " | ".join("" for _ in half) + " |")
    return "\n".join(lines) + "\n"


def _rmse_or_status(c: dict) -> str:
    """A reproduction run's RMSe (4 decimals), or its status when it has none."""
    return f"{c['rmse']:.4f}" if c.get("rmse") is not None else c.get("status", "-")


def _pct_or_blank(v, digits: int = 2) -> str:
    return "" if v is None else f"{v:+.{digits}f} %"


def render_placements(data: dict, terms: tuple[str, ...] = ()) -> str:
    """Table 1's placements (a stored `offboard reproduce table1 --json`): each placement's
    headline RMSe, RLS-DI's improvement over FL and the predicted gains g; the paper and the
    nominal run (p = 0 of the headline placement's sweep) first."""
    ctrls = list(data["controllers"])
    p = data["paper"]
    head = ["placement", *(NAMES.get(c, c) for c in ctrls), "RLS-DI vs FL", "g RLS-DI / FL"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines.append("| paper, Table 1 | " + " | ".join(
        f"{p[c]:.4f}" if isinstance(p.get(c), float) else str(p.get(c, "")) for c in ctrls)
        + f" | {p['improvement_pct']:.2f} % | |")
    nominal = next((s for s in data.get("sweep", []) if s["relative"] == 0.0), None)
    if nominal is not None:
        lines.append("| nominal, p = 0 | " + " | ".join(_rmse_or_status(nominal[c])
                                                          for c in ctrls)
                     + f" | {_pct_or_blank(nominal['improvement_pct'])} | 1 / 1 |")
    for name, b in data["placements"].items():
        cells = []
        for c in ctrls:
            r = b["controllers"][c]
            cell = _rmse_or_status(r)
            if name in terms and r.get("rmse") is not None:
                cell += " (" + "/".join(f"{r['rmse_terms'][a]:.3f}" for a in AXES) + ")"
            cells.append(cell)
        g = [b["controllers"][c].get("predicted_rotational_gain") for c in ("ehgo-rls-di",
                                                                             "ehgo-fl")]
        label = f"{name} (headline)" if name == data["headline_placement"] else name
        lines.append(f"| {label} | " + " | ".join(cells)
                     + f" | {_pct_or_blank(b['improvement_pct'])} | "
                     + (" / ".join(f"{v:.3g}" for v in g) if None not in g else "") + " |")
    return "\n".join(lines) + "\n"


def render_sweep(data: dict) -> str:
    """Table 1's sweep over p (a stored `offboard reproduce table1 --json`): each controller's
    total RMSe, or its status, and RLS-DI's improvement over FL."""
    ctrls = list(data["controllers"])
    lines = ["| p | " + " | ".join(NAMES.get(c, c) for c in ctrls) + " | RLS-DI vs FL |",
             "|" + "---|" * (2 + len(ctrls))]
    lines += [f"| {s['relative']:g} | " + " | ".join(_rmse_or_status(s[c]) for c in ctrls)
              + f" | {_pct_or_blank(s['improvement_pct'], 3)} |" for s in data["sweep"]]
    return "\n".join(lines) + "\n"


def render_placement_sweep(data: dict, placements: tuple[str, ...] = ()) -> str:
    """Each placement's sweep (a stored `offboard reproduce table1 --json`): RLS-DI / FL total
    RMSe at each p and RLS-DI's improvement over FL; the statuses of runs without one."""
    names = list(placements) or [n for n in data["placements"]
                                 if n != data["headline_placement"]]
    by_p: dict[float, dict[str, dict]] = {}
    for n in names:
        for s in data["placements"][n]["sweep"]:
            by_p.setdefault(s["relative"], {})[n] = s
    lines = ["| p | " + " | ".join(names) + " |", "|" + "---|" * (1 + len(names))]
    for p in sorted(by_p):
        cells = []
        for n in names:
            s = by_p[p].get(n)
            cells.append("" if s is None else
                         f"{_rmse_or_status(s['ehgo-rls-di'])} / {_rmse_or_status(s['ehgo-fl'])}"
                         + (f" ({s['improvement_pct']:+.1f} %)"
                            if s["improvement_pct"] is not None else ""))
        lines.append(f"| {p:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def render_discrete(data: dict) -> str:
    """Section 6.1's step responses (a stored `offboard reproduce discrete --json`), s, with
    the cells offboard.repro.discrete's report prints."""
    from offboard.repro.discrete import responses

    p = data["paper"]
    lines = ["| response | rise 0-100 | rise 10-90 | peak | overshoot | settling "
             f"{100 * data['settling_band']:g} % |", "|---|---|---|---|---|---|",
             f"| paper | {p['rise_s']:.3f} | | {p['peak_s']:.3f} | | {p['settling_s']:g} |"]
    for label, cells in responses(data):  # as the report prints them
        lines.append("| " + " | ".join((label, *cells, *("",) * (5 - len(cells)))) + " |")
    return "\n".join(lines) + "\n"


def render_hardware(data: dict, mission: str = "hold_circle_hold") -> str:
    """One mission of a stored `offboard reproduce hardware --json`: per difference (rows)
    and gains pair (columns) the total RMSe RLS-DI / FL and (FL - RLS-DI) / FL."""
    rows = [r for r in data["rows"] if r["mission"] == mission]
    pairs = list(dict.fromkeys(r["pair"] for r in rows))
    diffs = list(dict.fromkeys(r["difference"] for r in rows))
    cell = {(r["difference"], r["pair"]): r for r in rows}

    def one(r: dict | None) -> str:
        if r is None:
            return ""
        rls, fl = (r[c]["rmse"].get("total") if r[c].get("rmse") else None
                   for c in ("ehgo-rls-di", "ehgo-fl"))
        imp = (r.get("improvement_pct") or {}).get("total")
        return (" / ".join("-" if v is None else f"{v:.4f}" for v in (rls, fl))
                + ("" if imp is None else f" ({imp:+.1f} %)"))

    lines = [f"| {mission} | " + " | ".join(pairs) + " |", "|" + "---|" * (1 + len(pairs))]
    lines += [f"| {d} | " + " | ".join(one(cell.get((d, pr))) for pr in pairs) + " |"
              for d in diffs]
    return "\n".join(lines) + "\n"


def render_bench(data: dict) -> str:
    """A stored `offboard bench --json`: update() median / p99 per controller, us, and the
    offline closed loop's speed."""
    lines = ["| controller | median us | p99 us |", "|---|---|---|"]
    lines += [f"| {NAMES.get(n, n)} | {d['median']:.1f} | {d['p99']:.1f} |"
              for n, d in data["step_us"].items()]
    if data.get("sim_steps_per_s"):
        lines.append(f"| closed loop | {data['sim_steps_per_s']:,.0f} steps/s | "
                     f"{data['mission_realtime_factor']:.0f}x real time |")
    return "\n".join(lines) + "\n"


def render_stored(data: dict, view: str = "", **opts) -> str:
    """The table of a stored command output (docs/results/NAME.json), by what it holds."""
    if "headline_placement" in data:
        return {"": render_table1, "table1": render_table1, "placements": render_placements,
                "sweep": render_sweep, "placement_sweep": render_placement_sweep}[view](data,
                                                                                     **opts)
    if "steps" in data and "T_s" in data:
        return render_discrete(data)
    if "step_us" in data:
        return render_bench(data)
    if data.get("rows") and "pair" in data["rows"][0]:
        return render_hardware(data, **opts)
    return render_campaign(data, **opts)


def _options(text: str) -> dict:
    out = {}
    for kv in text.split():
        k, _, v = kv.partition("=")
        if k == "digits":
            out["digits"] = int(v)
        elif k == "axes":
            out["axes"] = v
        elif k in ("runs", "cols", "placements", "terms"):
            out[k] = tuple(v.split(","))
        elif k in ("view", "mission"):
            out[k] = v
        else:
            raise ValueError(f"unknown table option {k!r}")
    return out


def regenerate(text: str) -> tuple[str, list[str]]:
    """(text with every generated table rewritten, names of the tables that changed)."""
    changed: list[str] = []

    def one(m: re.Match) -> str:
        stored = RESULTS / f"{m['name']}.json"
        if stored.exists():
            data = json.loads(stored.read_text())
            body = render_stored(data, **_options(m["opts"]))
        else:
            data = yaml.safe_load((RESULTS / f"{m['name']}.yaml").read_text())
            body = render(data, **_options(m["opts"]))
        if body != m["body"]:
            changed.append(m["name"])
        return m.group(1) + body + m.group(5)

    return BLOCK.sub(one, text), changed


def documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.doc_tables",
                                 description=__doc__.split("\n", 1)[0])
    ap.add_argument("--check", action="store_true",
                    help="change nothing; exit 1 naming each out-of-date table")
    args = ap.parse_args(argv)
    stale = []
    for doc in documents():
        text = doc.read_text()
        new, changed = regenerate(text)
        if changed:
            stale += [f"{doc.relative_to(ROOT)}: {n}" for n in changed]
            if not args.check:
                doc.write_text(new)
    verb = "out of date" if args.check else "rewritten"
    for s in stale:
        print(f"{verb}: {s}", file=sys.stderr)
    return 1 if (stale and args.check) else 0


if __name__ == "__main__":
    sys.exit(main())
