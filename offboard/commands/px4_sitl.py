"""`offboard px4-sitl`: run a real PX4 SITL (SIH quadrotor) in the foreground until Ctrl-C
(offboard.px4_sitl starts and stops it)."""

from __future__ import annotations

import argparse
import signal
import sys
import time

from offboard.cli import UserError
from offboard.px4_sitl import ENV_VAR, Px4SitlError, find_px4_sitl, output_tail, px4_sitl


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--instance", "-i", type=int, default=None,
                   help="PX4 instance N: system id N+1, app URL udpin://0.0.0.0:14540+N "
                        "(default: the first free one)")
    p.add_argument("--workdir", "-w", default=None,
                   help="PX4 working directory: parameters, dataman, log/<date>/*.ulg "
                        "(default: a new temporary directory, i.e. a fresh vehicle)")
    p.add_argument("--speed", "-s", type=float, default=1.0,
                   help="simulation speed factor (default 1: real time)")
    p.add_argument("--ready-timeout", type=float, default=60.0,
                   help="s to wait for 'Ready for takeoff!' (default 60)")


def run(args: argparse.Namespace) -> int:
    """Run PX4 SITL in the foreground until Ctrl-C (or SIGTERM)."""
    if args.instance is not None and args.instance < 0:
        raise UserError(f"--instance must be >= 0, got {args.instance}")
    if not args.speed > 0:
        raise UserError(f"--speed must be > 0, got {args.speed:g}")
    launcher = find_px4_sitl()
    if launcher is None:
        raise UserError(f"no PX4 SITL found: set {ENV_VAR} to a launcher script, a "
                        f"PX4-Autopilot checkout (after `make px4_sitl sihsim_quadx`) or a "
                        f"px4 binary")

    def on_term(signum, frame):  # SIGTERM stops PX4 the same way as Ctrl-C
        raise KeyboardInterrupt

    old_term = signal.signal(signal.SIGTERM, on_term)
    # a shell's background job inherits SIGINT ignored; we want Ctrl-C / kill -INT to stop PX4
    old_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    print(f"starting PX4 SITL from {launcher.describe()} ...", flush=True)
    try:
        with px4_sitl(args.instance, args.workdir, args.speed, args.ready_timeout,
                      launcher) as px4:
            print(f"PX4 SITL instance {px4.instance} ready after {px4.ready_after:.1f} s "
                  f"(system id {px4.system_id}, workdir {px4.workdir})\n"
                  f"connect to: {px4.offboard_url}\n"
                  f"e.g. offboard fly --url {px4.offboard_url} ...   (Ctrl-C stops PX4)",
                  flush=True)
            try:
                while px4.running():
                    time.sleep(0.5)
            except KeyboardInterrupt:
                print("stopping PX4 SITL ...", flush=True)
            else:
                raise UserError(f"PX4 SITL exited by itself with status "
                                f"{px4.process.returncode}: {output_tail(px4.output())}")
    except Px4SitlError as e:
        raise UserError(str(e)) from None
    finally:
        signal.signal(signal.SIGTERM, old_term)
        signal.signal(signal.SIGINT, old_int)
    logs = px4.ulogs()
    print(f"PX4 stopped (status {px4.returncode}); ULog: "
          f"{logs[-1] if logs else 'none'}", file=sys.stderr)
    return 0
