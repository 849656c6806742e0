"""`offboard identify LOG --mass KG`: a PX4 ULog of the identification flight -> an airframe file.

Fits (offboard/identify/fit.py) each rate axis's authority, the motor lag and delay, and the
thrust curve; writes config/airframes/NAME.yaml (or --out) with a header saying which log, which
window and how good each fit is. Refuses (exit 2, one line) when the log lacks what a fit needs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from offboard.airframe import AIRFRAME_DIR, load_airframe
from offboard.cli import UserError
from offboard.identify.airframe import build_airframe
from offboard.identify.fit import NotExcited
from offboard.identify.flightlog import identify_csv
from offboard.identify.ulog import identify_ulog


def _window(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        t0, t1 = (float(v) for v in text.split(":"))
    except ValueError:
        raise UserError(f"--window: expected T0:T1 in s of boot time, got {text!r}") from None
    if not t1 > t0:
        raise UserError(f"--window: expected T1 > T0, got {text!r}")
    return t0, t1


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="PX4 ULog (.ulg) of the identification flight, "
                   "or the app's flight.csv of one flown with --output actuator")
    p.add_argument("--mass", type=float, required=True, metavar="KG",
                   help="the vehicle's take-off mass, kg (weigh it)")
    p.add_argument("--name", default="identified",
                   help="airframe name (writes config/airframes/NAME.yaml)")
    p.add_argument("--arm", type=float, default=None, metavar="M",
                   help="rotor offset along body x and y, m (half the distance between "
                        "neighbouring rotors of an X); without it only I / arm is identified")
    p.add_argument("--izz", type=float, default=None, metavar="KGM2",
                   help="yaw inertia, kg m^2, if known (default Ixx + Iyy)")
    p.add_argument("--window", default=None, metavar="T0:T1",
                   help="fit window, s of PX4 boot time (default: the longest offboard stretch)")
    p.add_argument("--out", default=None, metavar="FILE", help="write here instead")


def run(args: argparse.Namespace) -> int:
    for flag, v in (("--mass", args.mass), ("--arm", args.arm), ("--izz", args.izz)):
        if v is not None and not v > 0:
            raise UserError(f"{flag}: expected a number > 0, got {v}")
    log = Path(args.log)
    if not log.is_file():
        raise UserError(f"{log}: no such file")
    try:
        if log.suffix == ".csv":
            if args.window is not None:
                raise UserError("--window: only for a ULog (a flight.csv is fitted over its "
                                "tracking phase)")
            ident = identify_csv(log)
        else:
            ident = identify_ulog(log, _window(args.window))
    except NotExcited as e:
        raise UserError(f"{log}: {e}") from None
    if ident.refused:
        raise UserError(f"{log}: {'; '.join(dict.fromkeys(ident.refused.values()))}")
    af = build_airframe(ident, args.name, args.mass, args.arm, args.izz)
    out = Path(args.out) if args.out else AIRFRAME_DIR / f"{args.name}.yaml"
    if out.exists() and "Identified by `offboard identify`" not in out.read_text()[:400]:
        raise UserError(f"{out}: exists and was not written by identify (a hand-made airframe?); "
                        "choose another --name or --out")
    out.write_text(af.yaml())
    load_airframe(out)  # what we wrote must load
    print("\n".join(af.header))
    print(f"wrote {out}")
    return 0
