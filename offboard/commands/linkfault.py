"""`offboard linkfault`: the UDP link fault injector (tools/linkfault.py) between the app and a
vehicle, from the command line, until Ctrl-C or --duration."""

from __future__ import annotations

import math
import threading
import time

from tools.linkfault import DirectionFaults, LinkFaultProxy, Outage

_PROB_FLAGS = ("loss", "dup", "reorder")
_MS_FLAGS = ("delay-ms", "jitter-ms", "reorder-ms")


def add_arguments(p) -> None:
    """`offboard linkfault`: flags take strings and are checked in run(), so every bad value
    is one line (ConfigError) and exit 2, not argparse's usage block."""
    import argparse

    p.description = ("UDP link fault injector between the app and a vehicle. Point the vehicle "
                     "at --vehicle-port (bundled: --port-offboard P; PX4 SITL instance N sends "
                     "to 14540+N, so P = 14540+N) and the app at udpin://0.0.0.0:Q (--app-port "
                     "Q). Runs until Ctrl-C (or --duration), then prints the counts.")
    p.add_argument("--vehicle-port", default=None, metavar="P",
                   help="port the vehicle sends to (the proxy binds it)")
    p.add_argument("--app-port", default=None, metavar="Q", help="the app's udpin port")
    p.add_argument("--loss", default=None, metavar="P", help="random loss probability, 0..1")
    p.add_argument("--burst", default=None, metavar="P_ENTER,P_LEAVE",
                   help="Gilbert-Elliott burst loss: p(good->bad), p(bad->good) per datagram")
    p.add_argument("--delay-ms", default=None, metavar="MS", help="one-way delay, ms")
    p.add_argument("--jitter-ms", default=None, metavar="MS",
                   help="jitter, ms (uniform +-MS, or normal std MS with --jitter normal)")
    p.add_argument("--jitter", default=None, metavar="uniform|normal")
    p.add_argument("--dup", default=None, metavar="P", help="duplication probability")
    p.add_argument("--reorder", default=None, metavar="P",
                   help="probability of holding a datagram --reorder-ms (8) so later ones "
                        "overtake it")
    p.add_argument("--reorder-ms", default=None, metavar="MS")
    for d in ("up", "down"):
        for f in ("loss", "burst", "delay-ms", "jitter-ms", "dup", "reorder"):
            p.add_argument(f"--{d}-{f}", default=None, help=argparse.SUPPRESS)
    p.add_argument("--outage", action="append", default=[], metavar="START:DURATION[:up|down]",
                   help="cut the link (both ways unless :up / :down) from START s after the "
                        "proxy starts, for DURATION s; repeatable")
    p.add_argument("--seed", default="0", metavar="N", help="random seed (default 0)")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDR")
    p.add_argument("--app-host", default="127.0.0.1", metavar="ADDR")
    p.add_argument("--duration", default=None, metavar="S", help="stop after S s")
    p.add_argument("--stats-every", default=None, metavar="S",
                   help="print the counts every S s")
    p.add_argument("--json", action="store_true", help="print the statistics as JSON at exit")
    p.epilog = ("Per-direction variants: --up-loss, --down-loss, --up-delay-ms, ... (up = app "
                "-> vehicle, down = vehicle -> app) override the both-way value.")


def _num(flag: str, s: str, lo: float, hi: float, integer: bool = False) -> float:
    from offboard.config import ConfigError

    try:
        v = int(s) if integer else float(s)
    except ValueError:
        raise ConfigError(f"--{flag}: expected {'an integer' if integer else 'a number'}, "
                          f"got {s!r}") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ConfigError(f"--{flag}: expected {lo:g}..{hi:g}, got {s}")
    return v


def faults_from_args(args) -> tuple[DirectionFaults, DirectionFaults, list[Outage]]:
    """(up, down, outages) from the CLI flags (ConfigError, one line, on a bad value)."""
    from offboard.config import ConfigError

    out = []
    for d in ("up", "down"):
        f = DirectionFaults()

        def get(flag: str, d=d):
            v = getattr(args, f"{d}_{flag.replace('-', '_')}", None)
            return (f"{d}-{flag}", v) if v is not None else (flag, getattr(
                args, flag.replace("-", "_")))

        for flag in _PROB_FLAGS:
            name, v = get(flag)
            if v is not None:
                setattr(f, flag, _num(name, v, 0.0, 1.0))
        for flag in ("delay-ms", "jitter-ms"):
            name, v = get(flag)
            if v is not None:
                setattr(f, flag.replace("-", "_"), _num(name, v, 0.0, 60000.0))
        if args.reorder_ms is not None:
            f.reorder_ms = _num("reorder-ms", args.reorder_ms, 0.0, 60000.0)
        if args.jitter is not None:
            if args.jitter not in ("uniform", "normal"):
                raise ConfigError(f"--jitter: expected uniform or normal, got {args.jitter!r}")
            f.jitter = args.jitter
        name, v = get("burst")
        if v is not None:
            parts = v.split(",")
            if len(parts) != 2:
                raise ConfigError(f"--{name}: expected P_ENTER,P_LEAVE (e.g. 0.01,0.3), "
                                  f"got {v!r}")
            f.burst_enter = _num(name, parts[0], 0.0, 1.0)
            f.burst_leave = _num(name, parts[1], 0.0, 1.0)
            if f.burst_enter > 0 and f.burst_leave <= 0:
                raise ConfigError(f"--{name}: P_LEAVE must be > 0 (a burst would never end)")
        out.append(f)
    outages = []
    for spec in args.outage:
        parts = spec.split(":")
        if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] not in ("up", "down",
                                                                             "both")):
            raise ConfigError(f"--outage: expected START:DURATION[:up|down] in s (e.g. 12:2), "
                              f"got {spec!r}")
        start = _num("outage START", parts[0], 0.0, 1e6)
        dur = _num("outage DURATION", parts[1], 1e-3, 1e6)
        outages.append(Outage(start, dur, parts[2] if len(parts) == 3 else "both"))
    return out[0], out[1], outages


def run(args) -> int:
    import json
    import signal
    import sys

    from offboard.cli import UserError
    from offboard.config import ConfigError

    for flag in ("vehicle_port", "app_port"):
        if getattr(args, flag) is None:
            raise ConfigError(f"--{flag.replace('_', '-')}: required (a UDP port)")
    vport = int(_num("vehicle-port", args.vehicle_port, 0, 65535, integer=True))
    aport = int(_num("app-port", args.app_port, 1, 65535, integer=True))
    seed = int(_num("seed", args.seed, 0, 2**63 - 1, integer=True))
    duration = None if args.duration is None else _num("duration", args.duration, 0.0, 1e9)
    every = None if args.stats_every is None else _num("stats-every", args.stats_every, 0.1,
                                                        1e6)
    up, down, outages = faults_from_args(args)
    try:
        proxy = LinkFaultProxy(vport, aport, up=up, down=down, outages=outages, seed=seed,
                               bind=args.bind, app_host=args.app_host)
    except OSError as e:
        raise UserError(f"cannot bind {args.bind}:{vport}: {e.strerror or e}") from None
    stop = threading.Event()
    old = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    print(f"offboard linkfault: vehicle -> {args.bind}:{proxy.vehicle_port} | proxy | -> app "
          f"{args.app_host}:{aport} (from {args.bind}:{proxy.app_side_port}); seed {seed}; up "
          f"{_describe(up)}; down {_describe(down)}; outages "
          f"{', '.join(f'{o.start:g}+{o.duration:g} s {o.direction}' for o in outages) or 'none'}"
          ". Ctrl-C to stop.", file=sys.stderr, flush=True)
    t_end = None if duration is None else time.monotonic() + duration
    try:
        with proxy:
            next_print = time.monotonic() + (every or 1e12)
            while not stop.is_set():
                now = time.monotonic()
                if t_end is not None and now >= t_end:
                    break
                if now >= next_print:
                    print(proxy.summary(), file=sys.stderr, flush=True)
                    next_print += every
                stop.wait(0.1)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    print(proxy.summary(), file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps(proxy.stats()), flush=True)
    return 0


def _describe(f: DirectionFaults) -> str:
    if not f.active:
        return "clean"
    parts = []
    if f.loss:
        parts.append(f"loss {f.loss:g}")
    if f.burst_enter:
        parts.append(f"burst {f.burst_enter:g},{f.burst_leave:g}")
    if f.delay_ms or f.jitter_ms:
        parts.append(f"delay {f.delay_ms:g} +- {f.jitter_ms:g} ms {f.jitter}")
    if f.dup:
        parts.append(f"dup {f.dup:g}")
    if f.reorder:
        parts.append(f"reorder {f.reorder:g} ({f.reorder_ms:g} ms)")
    return ", ".join(parts)
