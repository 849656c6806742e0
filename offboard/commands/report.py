"""`offboard report LOG`: the paper's RMSe table and Fig. 6 style plots from a flight log
(offboard/app/results.py), and a shadow flight's two command streams side by side."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from offboard.app.results import (
    flight_controller_log,
    log_rmse,
    plot_flight,
    print_rmse_table,
    print_timing,
    timing_from_log,
)


# ---------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", help="flight.csv (or its run directory)")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="draw Fig. 6 style plots (a shadow flight also FILE_shadow.png: the "
                        "shadow's commands beside PX4's)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def load(path: str | Path) -> tuple[Path, dict, dict]:
    from offboard.config import ConfigError
    from offboard.log import read_log, read_meta

    p = Path(path)
    if p.is_dir():
        p = p / "flight.csv"
    if not p.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        data = read_log(p)
        meta = read_meta(p)
    except (ValueError, UnicodeDecodeError) as e:
        raise ConfigError(f"{p}: not a flight log ({e})") from None
    missing = [c for c in ("t", "x", "y", "z", "xr", "yr", "zr", "psi", "psir") if c not in data]
    if missing:
        raise ConfigError(f"{p}: not a flight log (missing column {missing[0]})")
    return p, data, meta


def _shadow_plot_path(plot: str | Path) -> Path:
    """FILE.png -> FILE_shadow.png: the shadow flight's second figure."""
    p = Path(plot)
    return p.with_name(f"{p.stem}_shadow{p.suffix or '.png'}")


def run(args) -> int:
    from offboard.app.shadow import compare_log, is_shadow_log, print_comparison

    p, data, meta = load(args.log)
    rmse = log_rmse(data)
    timing = timing_from_log(data)
    plot = str(plot_flight(data, args.plot, meta.get("controller", ""))) if args.plot else None
    # a shadow flight (fly --shadow): both command streams, compared and drawn
    shadow = compare_log(data) if is_shadow_log(data) else None
    shadow_plot = None
    if shadow is not None and args.plot:
        from offboard.plots import shadow_figure

        shadow_plot = str(shadow_figure(data, _shadow_plot_path(args.plot), (
            f"shadow {meta.get('shadow', '?')} (gains {meta.get('shadow_gains', '?')}) beside "
            f"PX4 ({meta.get('controller', '?')}), {meta.get('mission', '')}")))
    fc = flight_controller_log(p, data)  # the autopilot's ULog beside flight.csv, if any
    if args.json:
        print(json.dumps({"rmse": rmse, "timing": timing, "log": str(p), "plot": plot,
                          "meta": meta, "shadow": shadow, "shadow_plot": shadow_plot,
                          "ulog": fc}))
        return 0
    ctl = meta.get("controller")
    print_rmse_table(rmse, title=f"RMSe {ctl or ''} ({p})")
    print_timing(timing)
    if shadow is not None:
        print_comparison(shadow)
    if fc is not None:
        print(fc["describe"])
    if plot:
        print(f"plot: {plot}")
    if shadow_plot:
        print(f"shadow plot: {shadow_plot}")
    return 0
