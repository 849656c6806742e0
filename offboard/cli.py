"""`offboard` command line. Each subcommand lives in its own module, which provides
`add_arguments(parser)` and `run(args) -> int`; this file only dispatches and turns a
ConfigError (or any other user-facing error) into one line on stderr and a non-zero exit."""

from __future__ import annotations

import argparse
import importlib
import sys

from offboard.config import ConfigError

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("offboard.simulate", "fly a mission offline against the sim/ plant"),
    "reproduce": ("offboard.reproduce", "the paper's Table 1, Section 6.1 and hardware results"),
    "bench": ("offboard.bench", "controller step time and offline simulation speed"),
    "sim": ("sim.cli", "run the bundled PX4-like MAVLink vehicle"),
    "fly": ("offboard.fly", "fly a mission on a MAVLink vehicle through MAVSDK"),
    "check": ("offboard.check", "preflight check of a vehicle: parameters, battery, links"),
    "demo": ("offboard.demo", "start a vehicle (bundled or PX4 SITL), fly hold/circle/hold"),
    "missions": ("offboard.mission.cli", "list the bundled missions"),
    "report": ("offboard.report", "RMSe table and plots from a flight log"),
    "compare": ("offboard.compare", "fly several controllers on the bundled vehicle or PX4"),
    "px4-sitl": ("offboard.px4_sitl", "run a real PX4 SITL (SIH quadrotor) in the foreground"),
    "linkfault": ("sim.linkfault", "UDP proxy that injects link faults between app and vehicle"),
    "campaign": ("offboard.campaign", "fly a mission through the link fault injector, per fault"),
    "sweep": ("offboard.sweep.cli", "robustness maps: a grid of scenarios x controllers, on Dask"),
    "tune": ("offboard.tune", "gains search for EHGO-RLS-DI over a sweep grid, on Dask"),
    "identify": ("offboard.identify.cli", "identify an airframe from a PX4 ULog of a flight"),
    "gains": ("offboard.gains_design", "design EHGO-RLS-DI gains from an airframe (gains design)"),
}


class UserError(Exception):
    """An error the user can fix (bad URL, port in use, ...); printed as one line."""


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, object]]:
    parser = argparse.ArgumentParser(prog="offboard", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules: dict[str, object] = {}
    for name, (modname, help_) in COMMANDS.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as e:
            if e.name and modname.startswith(e.name):
                continue  # capability not built yet
            raise
        p = sub.add_parser(name, help=help_, description=help_)
        mod.add_arguments(p)
        modules[name] = mod
    return parser, modules


def main(argv: list[str] | None = None) -> int:
    parser, modules = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except (ConfigError, UserError) as e:
        print(f"offboard {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"offboard {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
