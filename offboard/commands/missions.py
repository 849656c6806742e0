"""`offboard missions`: list the bundled missions, or check and describe one mission file."""

from __future__ import annotations

import argparse
import json

from offboard.cli import UserError
from offboard.config import ConfigError
from offboard.mission.loader import bundled_missions, load_mission
from offboard.mission.sequencer import Mission

SUMMARY_WIDTH = 60


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mission", nargs="?",
                   help="a mission file or bundled name: validate it and list its segments")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--plot", metavar="FILE.png",
                   help="with a mission: draw its reference path, x/y/z/yaw and speed")


def _summary(m: Mission) -> str:
    s = m.summary()
    if len(s) <= SUMMARY_WIDTH:
        return s
    kinds = [seg.kind for seg in m.segments]
    return f"{len(kinds)} segments: " + ", ".join(dict.fromkeys(kinds))


def _record(m: Mission) -> dict:
    return {"name": m.name, "duration_s": round(m.duration, 3), "frame": m.frame,
            "joins": m.joins, "start_altitude_m": m.start_altitude,
            "description": m.description, "file": m.source,
            "segments": [{"name": s.name, "kind": s.kind, "t_start": round(s.t_start, 3),
                          "t_end": round(s.t_end, 3), "what": s.description}
                         for s in m.segments]}


def _show_one(path: str, as_json: bool, plot: str | None) -> int:
    m = load_mission(path)  # a bad file raises ConfigError: one line, exit 2 (offboard.cli)
    if plot:
        from offboard.mission.plot import plot_mission

        plot_mission(m, plot)
    if as_json:
        print(json.dumps(_record(m)))
        return 0
    print(f"{m.name}: {m.description}")
    print(f"  {m.frame} frame, {m.joins} joins, {m.duration:g} s, "
          f"start altitude {m.start_altitude:g} m above home ({m.source})")
    for s in m.segments:
        print(f"  {s.t_start:7.2f} - {s.t_end:7.2f} s  {s.name:<12} {s.description}")
    if plot:
        print(f"  plot: {plot}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.mission:
        return _show_one(args.mission, args.json, args.plot)
    if args.plot:
        raise UserError("--plot needs a mission (offboard missions NAME --plot FILE.png)")
    missions, failed = [], []
    for path in bundled_missions():
        try:
            missions.append(load_mission(path))
        except ConfigError as e:  # keep listing the others, but fail the command
            failed.append(str(e))
    if args.json:
        print(json.dumps({"missions": [_record(m) for m in missions], "errors": failed}))
    else:
        width = max((len(m.name) for m in missions), default=0)
        for m in missions:
            print(f"{m.name:<{width}}  {m.duration:6.1f} s  {m.frame:<8}  {m.joins:<6}  "
                  f"{_summary(m)}  -- {m.description}")
        for e in failed:
            print(f"error: {e}")
    return 2 if failed else 0
