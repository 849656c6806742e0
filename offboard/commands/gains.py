"""`offboard gains design --airframe NAME`: write config/gains/NAME.yaml designed from the
airframe by offboard.gains_design's rule."""

from __future__ import annotations

import argparse
from pathlib import Path

from offboard.airframe import load_airframe
from offboard.cli import UserError
from offboard.control.gains import GAINS_DIR, load_gains
from offboard.gains_design import design


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="gains_command", metavar="ACTION", required=True)
    d = sub.add_parser("design", help="design EHGO-RLS-DI gains from an airframe file")
    d.add_argument("--airframe", required=True, help="config/airframes file or name")
    d.add_argument("--name", default=None, help="gains name (default: the airframe's)")
    d.add_argument("--out", default=None, metavar="FILE",
                   help="write here (default config/gains/NAME.yaml)")


def run(args: argparse.Namespace) -> int:
    af = load_airframe(args.airframe)
    name = args.name or af.name
    dz = design(af, name)
    out = Path(args.out) if args.out else GAINS_DIR / f"{name}.yaml"
    if out.exists() and "Designed by `offboard gains design" not in out.read_text()[:400]:
        raise UserError(f"{out}: exists and was not written by gains design (a hand-made file?); "
                        "choose another --name or --out")
    out.write_text(dz.yaml(af.name))
    load_gains(out)  # what we wrote must load
    print("\n".join(dz.lines))
    print(f"wrote {out}")
    return 0
