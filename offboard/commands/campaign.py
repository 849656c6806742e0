"""`offboard campaign`: fly one mission through the link fault injector, once per fault and
level, and tabulate how each flight ended (offboard.campaign: the cases, one flight, the
columns)."""

from __future__ import annotations

import argparse
import sys

from offboard.campaign import (
    CASES,
    DEFAULT_MISSION,
    FAULT_AT,
    PX4_INSTANCE,
    fly_case,
    markdown_table,
    select_cases,
    write_table,
)
from offboard.config import ConfigError
from offboard.vehicles import add_px4_instance_argument


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vehicle", default="bundled",
                   help="bundled (default; real time, windy, seed 7) or px4 (PX4 SITL "
                        f"instance {PX4_INSTANCE})")
    p.add_argument("--mission", default=DEFAULT_MISSION,
                   help=f"mission (default {DEFAULT_MISSION}, ~21 s tracking)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default runs/<time>-campaign)")
    p.add_argument("--faults", default=None, metavar="CASES",
                   help="comma list of " + ", ".join(c.name for c in CASES) + " (default all "
                        "that apply to the vehicle)")
    p.add_argument("--gains", default=None, metavar="G",
                   help="gains file or name for every flight (default: fly's own on the bundled "
                        "vehicle, px4_sih on PX4)")
    p.add_argument("--seed", default="1", metavar="N", help="fault injector seed (default 1)")
    add_px4_instance_argument(p, str(PX4_INSTANCE))
    p.add_argument("--timeout", default="150", metavar="S",
                   help="per flight; a flight still running then is a 'hang' (default 150)")


def run(args) -> int:
    from offboard.app.flight import new_run_dir
    from offboard.mission import load_mission
    from offboard.vehicles import VEHICLES

    if args.vehicle not in VEHICLES:
        raise ConfigError(f"--vehicle: expected one of {', '.join(VEHICLES)}, got "
                          f"{args.vehicle!r}")
    try:
        seed, timeout = int(args.seed), float(args.timeout)
    except ValueError:
        raise ConfigError(f"--seed/--timeout: expected numbers, got {args.seed!r}, "
                          f"{args.timeout!r}") from None
    if not timeout > 0:
        raise ConfigError(f"--timeout: expected > 0 s, got {args.timeout}")
    cases = select_cases(args.faults, args.vehicle)
    load_mission(args.mission)  # a bad mission is one line before any vehicle starts
    if args.gains is not None:
        from offboard.control.gains import load_gains

        load_gains(args.gains)  # likewise a bad gains file
    out_dir = new_run_dir(args.out, tag="campaign")
    rows = []
    for case in cases:
        print(f"campaign: {case.name} ({case.fault}, {case.level}) ...", file=sys.stderr,
              flush=True)
        rows.append(fly_case(case, args.vehicle, args.mission, out_dir, seed, timeout,
                             echo=lambda s: print(s, file=sys.stderr, flush=True),
                             px4_instances=args.px4_instance or (PX4_INSTANCE,),
                             gains=args.gains))
    title = (f"offboard campaign --vehicle {args.vehicle} --mission {args.mission} --seed "
             f"{seed}{f' --gains {args.gains}' if args.gains else ''} (fault at mission t = "
             f"{FAULT_AT:g} s)")
    write_table(rows, out_dir, title)
    (out_dir / "campaign.md").write_text(f"{title}\n\n{markdown_table(rows)}\n")
    print(f"table: {out_dir / 'campaign.csv'}, {out_dir / 'campaign.json'}")
    return 0
