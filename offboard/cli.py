"""`offboard` command line. Each subcommand lives in its own module, which provides
`add_arguments(parser)` and `run(args) -> int`; this file only dispatches and turns a
ConfigError (or any other user-facing error) into one line on stderr and a non-zero exit."""

from __future__ import annotations

import argparse
import importlib
import math
import sys

from offboard.config import ConfigError

#: command name -> one-line help; the command is offboard/commands/<name, - as _>.py
COMMANDS: dict[str, str] = {
    "simulate": "fly a mission offline against the sim/ plant",
    "reproduce": "the paper's Table 1, Section 6.1 and hardware results",
    "bench": "controller step time and offline simulation speed",
    "sim": "run the bundled PX4-like MAVLink vehicle",
    "fly": "fly a mission on a MAVLink vehicle through MAVSDK",
    "check": "preflight check of a vehicle: parameters, battery, links",
    "demo": "start a vehicle (bundled or PX4 SITL), fly hold/circle/hold",
    "missions": "list the bundled missions",
    "report": "RMSe table and plots from a flight log",
    "compare": "fly several controllers on the bundled vehicle or PX4",
    "px4-sitl": "run a real PX4 SITL (SIH quadrotor) in the foreground",
    "linkfault": "UDP proxy that injects link faults between app and vehicle",
    "campaign": "fly a mission through the link fault injector, per fault",
    "sweep": "robustness maps: a grid of scenarios x controllers, on Dask",
    "tune": "gains search for EHGO-RLS-DI over a sweep grid, on Dask",
    "identify": "identify an airframe from a PX4 ULog of a flight",
    "gains": "design EHGO-RLS-DI gains from an airframe (gains design)",
}


def command_module(name: str) -> str:
    """The module of command `name` (offboard.commands.X)."""
    return "offboard.commands." + name.replace("-", "_")


def json_safe(v):
    """NaN / inf -> null so the output is strict JSON."""
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


class UserError(Exception):
    """An error the user can fix (bad URL, port in use, ...); printed as one line."""


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, object]]:
    parser = argparse.ArgumentParser(prog="offboard", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules: dict[str, object] = {}
    for name, help_ in COMMANDS.items():
        mod = importlib.import_module(command_module(name))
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
