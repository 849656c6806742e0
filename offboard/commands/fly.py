"""`offboard fly`: the command line of one flight (offboard/app/flight.py flies it).

Its flags take their defaults from FlyOptions (one definition; tests/unit/test_fly_defaults.py).
Exit codes (offboard.app.authority.End): 0 mission complete, 1 the app's failsafe (the vehicle was
left in Hold / landed), 3 link lost (the autopilot's own failsafe owns the vehicle), 4 taken
over (the pilot, a ground station or a PX4 failsafe took the vehicle, or it was disarmed: the
app sent nothing after that), 130 interrupted by SIGINT/SIGTERM, 2 usage or configuration
error (one line, no traceback).
"""

from __future__ import annotations

import argparse
import sys

from offboard.app.authority import End, Start
from offboard.app.flight import (
    SHADOW_FLOWN,
    AtEnd,
    FlyOptions,
    RateLookahead,
    exit_code,
    fly_default,
    print_result,
    run_flight,
    set_rt_priority,
    use_dashboard,
)
from offboard.app.output import OUTPUTS
from offboard.control.factory import FLIGHT_CONTROLLERS as CONTROLLERS


# ---------------------------------------------------------------------- CLI
def add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--airframe", default=fly_default("airframe"),
                   help="airframe YAML (default %(default)s)")
    p.add_argument("--gains", default=fly_default("gains"),
                   help="gains YAML or name (default: paper_hw_ekf for the EHGO controllers, "
                   "the baseline's own file otherwise)")
    p.add_argument("--safety", default=fly_default("safety"),
                   help="safety limits YAML in config/app/ (default %(default)s)")
    p.add_argument("--log", dest="log_dir", default=fly_default("log_dir"), metavar="DIR",
                   help="directory for flight.csv, flight.tlog, events.txt (default runs/<time>)")
    p.add_argument("--no-dashboard", action="store_true", help="plain event lines instead")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.add_argument("--no-tlog", action="store_true",
                   help="do not record the raw MAVLink traffic (saves ~5 %% CPU)")
    p.add_argument("--no-fc-log", action="store_true",
                   help="do not download the flight controller's ULog after landing (PX4 "
                        "SITL's own log directory has it; a 7 MB log takes ~14 s over UDP)")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="run with SCHED_FIFO priority N (1-99; needs CAP_SYS_NICE/root): the "
                        "way to meet the timing targets on a busy companion computer")
    # test hook (hidden): inject NaN into the controller's thrust at mission time T s
    p.add_argument("--inject-nan", type=float, default=fly_default("inject_nan_at"),
                   help=argparse.SUPPRESS)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", required=True, metavar="URL",
                   help="MAVSDK URL: udpin://0.0.0.0:14540, serial:///dev/ttyAMA0:921600, "
                        "tcpout://HOST:PORT")
    p.add_argument("--mission", required=True, help="mission YAML or bundled name")
    # None: FlyOptions' default, or SHADOW_FLOWN's with --shadow (options_from_args)
    p.add_argument("--controller", default=None, choices=CONTROLLERS,
                   help=f"default {fly_default('controller')} "
                        f"({SHADOW_FLOWN['controller']} with --shadow)")
    p.add_argument("--output", default=None, choices=OUTPUTS,
                   help="rates: body rates + thrust (current PX4); actuator: normalized "
                        "torques + thrust (bundled vehicle, PX4 <= 1.13); position: PX4's own "
                        f"position controller (px4-native, --shadow); default "
                        f"{fly_default('output')} ({SHADOW_FLOWN['output']} with --shadow)")
    p.add_argument("--timeout", type=float, default=fly_default("connect_timeout"),
                   help="connect timeout, s (default %(default)s)")
    p.add_argument("--rate-lookahead", choices=[r.value for r in RateLookahead],
                   default=fly_default("rate_lookahead"),
                   help="rates output: body-rate lookahead t_r from the autopilot's MC_*RATE_* "
                        "and MC_YAW_TQ_CUTOFF, shortened where an axis lacks gain margin "
                        "(default), or the gains file's as is")
    p.add_argument("--start", choices=[s.value for s in Start],
                   default=fly_default("start").value,
                   help="pilot (default): the safety pilot arms, takes off and switches to "
                        "OFFBOARD; the app streams hold setpoints until then and the mission "
                        "starts where the vehicle is. auto: the app arms, takes off and "
                        "engages OFFBOARD itself (simulators)")
    p.add_argument("--at-end", choices=[a.value for a in AtEnd], default=fly_default("at_end"),
                   help="after the mission: hold (default with --start pilot) or land "
                        "(default with --start auto)")
    from offboard.app.shadow import DEFAULT_SHADOW, SHADOW_CONTROLLERS

    p.add_argument("--shadow", nargs="?", const=DEFAULT_SHADOW, default=fly_default("shadow"),
                   choices=SHADOW_CONTROLLERS, metavar="CONTROLLER",
                   help="shadow flight: PX4's own controller flies (px4-native, position "
                        "output) while CONTROLLER (default ehgo-rls-di) computes beside it on "
                        "the same telemetry, never flown; both command streams are logged "
                        "(offboard report --plot draws them)")
    add_common(p)


def options_from_args(args) -> FlyOptions:
    """The FlyOptions of an `offboard fly` command line (--controller/--output left out:
    FlyOptions' defaults, or SHADOW_FLOWN's with --shadow)."""
    shadow = args.shadow
    flown = SHADOW_FLOWN if shadow else {k: fly_default(k) for k in SHADOW_FLOWN}
    return FlyOptions(url=args.connect, mission=args.mission,
                      controller=args.controller or flown["controller"],
                      output=args.output or flown["output"], airframe=args.airframe,
                      gains=args.gains, safety=args.safety, log_dir=args.log_dir,
                      connect_timeout=args.timeout, inject_nan_at=args.inject_nan,
                      tlog=not args.no_tlog, fc_log=not args.no_fc_log,
                      rate_lookahead=args.rate_lookahead, start=Start(args.start),
                      at_end=args.at_end, shadow=shadow)


def run(args) -> int:
    opts = options_from_args(args)
    dash = use_dashboard(args)
    opts.echo_events = not dash
    note = set_rt_priority(args.rt_priority)
    if note:
        print(f"offboard fly: {note}", file=sys.stderr)
    res = run_flight(opts, dash)
    print_result(res, args.json)
    if res.end == End.LINK_LOST:
        print("offboard fly: link lost: the vehicle is under its own offboard-loss failsafe "
              "(COM_OBL_RC_ACT); check it before reconnecting", file=sys.stderr)
    if res.takeover is not None:
        print(f"offboard fly: {res.takeover.describe()}; the app sent nothing after it",
              file=sys.stderr)
    return exit_code(res)
