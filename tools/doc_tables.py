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
react_s, vehicle, logs, note), formatted as the campaign formats its own table.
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


def _options(text: str) -> dict:
    out = {}
    for kv in text.split():
        k, _, v = kv.partition("=")
        if k == "digits":
            out["digits"] = int(v)
        elif k == "axes":
            out["axes"] = v
        elif k in ("runs", "cols"):
            out[k] = tuple(v.split(","))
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
            body = (render_table1(data) if "headline_placement" in data else
                    render_campaign(data, **_options(m["opts"])))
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
