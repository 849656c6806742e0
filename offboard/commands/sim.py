"""`offboard sim` / `python -m sim`: run the bundled PX4-like vehicle in the foreground until
Ctrl-C or SIGTERM, then print a one-paragraph timing summary and exit 0."""

from __future__ import annotations

import argparse
import gc
import json
import math
import signal
import sys
import threading

from offboard.config import ConfigError


def _number(kind: type, ok, rule: str, noun: str | None = None):
    """argparse type: parse as int or float (else 'expected <noun>'), then require ok(v)
    (else 'expected <rule>')."""
    noun = noun or ("an integer" if kind is int else "a number")

    def parse(s: str):
        try:
            v = kind(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {noun}, got {s!r}") from None
        if not (math.isfinite(v) and ok(v)):
            shown = v if kind is int else repr(s)
            raise argparse.ArgumentTypeError(f"expected {rule}, got {shown}")
        return v

    return parse


_port = _number(int, lambda v: 0 <= v <= 65535, "a UDP port 0..65535", "a UDP port number")
_positive = _number(float, lambda v: v > 0, "a number > 0")
_nonneg = _number(float, lambda v: v >= 0, "a number >= 0")
_nonneg_int = _number(int, lambda v: v >= 0, "an integer >= 0")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default="default", metavar="FILE",
                   help="environment YAML (bare names resolve in config/sim/; default: default)")
    p.add_argument("--airframe", default="paper_hw", metavar="FILE",
                   help="airframe YAML (bare names resolve in config/airframes/)")
    p.add_argument("--params", default=None, metavar="FILE",
                   help="PX4 parameter defaults (default: config/sim/px4_params.yaml)")
    p.add_argument("--wind", type=_nonneg, default=None, metavar="M/S",
                   help="mean wind speed (turns Dryden gusts on when > 0)")
    p.add_argument("--seed", type=_nonneg_int, default=None, metavar="N",
                   help="seed for gusts and sensor noise")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--speed", type=_positive, default=1.0, metavar="F",
                   help="sim time runs F times wall time (default 1)")
    g.add_argument("--lockstep", action="store_true",
                   help="advance one step per received setpoint (timeout --lockstep-timeout)")
    p.add_argument("--lockstep-timeout", type=_positive, default=0.05, metavar="S",
                   help="lockstep: advance anyway after S s wall without a setpoint (0.05)")
    p.add_argument("--instance", type=_nonneg_int, default=0, metavar="N",
                   help="instance N: system id 1+N, ports 14540+N / 14580+N / 18570+N")
    p.add_argument("--port-offboard", type=_port, default=None, metavar="P",
                   help="offboard API port the vehicle sends to (default 14540+N)")
    p.add_argument("--port-gcs", type=_port, default=None, metavar="P",
                   help="ground-station port the vehicle sends to (default 14550)")
    p.add_argument("--local-port-offboard", type=_port, default=None, metavar="P",
                   help="port the vehicle binds for the offboard link (default 14580+N)")
    p.add_argument("--local-port-gcs", type=_port, default=None, metavar="P",
                   help="port the vehicle binds for the GCS link (default 18570+N)")
    p.add_argument("--no-gcs", action="store_true", help="no ground-station link")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                   help="local address to bind (default 127.0.0.1; 0.0.0.0 for the LAN)")
    p.add_argument("--remote", default="127.0.0.1", metavar="ADDR",
                   help="address the vehicle sends to until a peer talks (default 127.0.0.1)")
    p.add_argument("--px4-version", default=None, metavar="X.Y.Z",
                   help="PX4 version in AUTOPILOT_VERSION (default 1.13.3); >= 1.14 also "
                        "ignores SET_ACTUATOR_CONTROL_TARGET, as PX4 >= 1.14 does")
    p.add_argument("--ignore-setpoints", action="store_true",
                   help="test: in OFFBOARD, accept setpoints but hold position instead of "
                        "flying them (a vehicle that silently does not follow)")
    p.add_argument("--invert-yaw", action="store_true",
                   help="test: in OFFBOARD, fly body-rate setpoints with the yaw rate reversed "
                        "(a vehicle whose heading runs away)")
    p.add_argument("--ready-json", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--json", action="store_true", help="print the exit statistics as JSON")


def options_from_args(args: argparse.Namespace):
    from sim.vehicle import VehicleOptions

    return VehicleOptions(
        airframe=args.airframe, sim_config=args.config, wind=args.wind, seed=args.seed,
        speed=args.speed, lockstep=args.lockstep, lockstep_timeout=args.lockstep_timeout,
        instance=args.instance, bind=args.bind, remote_host=args.remote,
        port_offboard=args.port_offboard, port_gcs=args.port_gcs,
        local_port_offboard=args.local_port_offboard, local_port_gcs=args.local_port_gcs,
        gcs=not args.no_gcs, params_file=args.params,
        ignore_setpoints=args.ignore_setpoints, invert_yaw=args.invert_yaw,
        **({} if args.px4_version is None else {"px4_version": args.px4_version}))


def run(args: argparse.Namespace) -> int:
    from offboard.cli import UserError
    from sim.vehicle import READY_PREFIX, PortInUse, Vehicle

    try:
        opts = options_from_args(args)
        vehicle = Vehicle(opts)
    except PortInUse as e:
        raise UserError(str(e)) from None
    except ValueError as e:
        if isinstance(e, ConfigError):
            raise
        raise UserError(str(e)) from None
    except OSError as e:
        raise UserError(f"cannot open the vehicle's sockets: {e}") from None

    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    ep = vehicle.endpoints()
    gcs = (f"GCS -> {opts.remote_host}:{ep.gcs_port} (local {ep.local_gcs_port})"
           if ep.gcs_port else "no GCS link")
    print(f"offboard sim: vehicle {ep.system_id} ({vehicle.backend}) on {opts.bind}: offboard -> "
          f"{opts.remote_host}:{ep.offboard_port} (local {ep.local_offboard_port}; connect "
          f"MAVSDK with {ep.offboard_url.replace('127.0.0.1', '0.0.0.0')}), {gcs}; "
          f"{'lockstep' if opts.lockstep else f'speed {opts.speed:g}x'}; "
          f"environment {getattr(vehicle.env, 'name', '?')}, seed {vehicle.seed}. Ctrl-C to "
          "stop.",
          file=sys.stderr, flush=True)
    if args.ready_json:
        print(READY_PREFIX + json.dumps(ep.as_dict()), flush=True)
    # the vehicle process holds few long-lived objects: freeze them out of the collector so
    # a full collection cannot pause the real-time loop for milliseconds
    gc.collect()
    gc.freeze()
    try:
        vehicle.run(stop)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        vehicle.close()
    print(vehicle.summary(), file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps(vehicle.stats()), flush=True)
    return 0
