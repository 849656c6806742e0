"""`offboard check --connect URL`: the preflight check (offboard/app/preflight.py) as a command.

Connects, budgets the link (offboard.app.link.budget: a serial line's stream rates, refused in one
line when nothing usable fits), checks, prints the table (or --json) and exits 0 when nothing
fails (warnings allowed), 2 with the one-line summary on stderr when something fails. Arms
nothing, sends no setpoint or mode; it only asks for telemetry rates (as `fly` would) and reads
parameters."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys

from offboard.app.authority import Start
from offboard.app.output import CONTROL_OUTPUTS

CHECK_FAILED = 2


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", required=True, metavar="URL",
                   help="MAVSDK URL: udpin://0.0.0.0:14540, serial:///dev/ttyAMA0:921600, "
                        "tcpout://HOST:PORT")
    p.add_argument("--airframe", default="paper_hw",
                   help="airframe YAML or name (default paper_hw): its hover thrust is "
                        "checked against the vehicle's")
    p.add_argument("--output", default="rates", choices=CONTROL_OUTPUTS,
                   help="the output fly will use (default rates)")
    p.add_argument("--start", default=Start.PILOT.value, choices=[s.value for s in Start],
                   help="pilot (default): a safety pilot takes off and switches to OFFBOARD, "
                        "so RC or a joystick must be present; auto: the app takes off "
                        "(simulators)")
    p.add_argument("--safety", default="default", help="safety limits YAML in config/app/")
    p.add_argument("--mission", default=None,
                   help="mission YAML or name: check PX4's geofence against its extent")
    p.add_argument("--preflight", default="preflight",
                   help="preflight thresholds YAML in config/app/ (default preflight)")
    p.add_argument("--timeout", type=float, default=10.0, help="connect timeout, s")
    p.add_argument("--json", action="store_true", help="print one JSON object")


async def _check(args, airframe, limits, cfg, extent):
    from offboard.app.link.mavsdk_link import MavsdkLink
    from offboard.app.preflight import budgeted_preflight

    link = await MavsdkLink.connect(args.connect, args.timeout)
    try:
        return await budgeted_preflight(link, args.connect, airframe, args.output,
                                        Start(args.start), limits, cfg, mission_extent=extent)
    finally:
        link.close()


def run(args) -> int:
    from offboard.airframe import load_airframe
    from offboard.app.link.mavsdk_link import LinkError
    from offboard.app.preflight import load_preflight, mission_extent
    from offboard.app.safety import load_safety
    from offboard.cli import UserError

    if not args.timeout > 0:
        raise UserError(f"--timeout must be > 0, got {args.timeout:g}")
    airframe = load_airframe(args.airframe)
    limits = load_safety(args.safety)
    cfg = load_preflight(args.preflight)
    extent = None
    if args.mission is not None:
        from offboard.mission import load_mission

        extent = mission_extent(load_mission(args.mission))
    try:
        report = asyncio.run(_check(args, airframe, limits, cfg, extent))
    except LinkError as e:
        raise UserError(str(e)) from None
    if args.json:
        print(json.dumps(report.to_json()))
    else:
        report.print_table(title=f"preflight check: {args.connect} (start {args.start}, "
                                 f"output {args.output}, airframe {airframe.name})")
    if report.failed:
        print(f"offboard check: {report.summary()}", file=sys.stderr)
        return CHECK_FAILED
    print(report.summary(), file=sys.stderr)
    return 0
