"""Safety monitor of the offboard app: limits from config/app/*.yaml, checks per cycle.

Each check returns None (fine) or a short failsafe name + reason, e.g.
"geofence: 16.2 m from home > 15 m". The runtime reacts (see offboard/runtime.py):
  - stale telemetry: re-send the last safe setpoint for up to stale.hold_time, then leave
    offboard (-> Hold), then land if land_on_failsafe;
  - no telemetry for link_lost_time: the autopilot's own offboard-loss failsafe owns the vehicle,
    the app exits with a clear message;
  - NaN/inf in estimates or commands, tilt, geofence: leave offboard (-> Hold), land if configured;
  - SIGINT/SIGTERM: leave offboard, land, disarm, exit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard.config import CONFIG_DIR, Section, resolve
from offboard.types import Command, Measurement

APP_DIR = CONFIG_DIR / "app"


@dataclass(frozen=True)
class SafetyLimits:
    """geofence_radius m (horizontal, from home); altitude_min/max m above home (positive up);
    tilt_limit rad; stale_cycles (count of 4 ms periods); stale_hold_time s; link_lost_time s;
    land_on_failsafe; takeoff_timeout / land_timeout / prestream_time s."""

    geofence_radius: float = 15.0
    altitude_min: float = 0.2
    altitude_max: float = 15.0
    tilt_limit: float = math.radians(60.0)
    stale_cycles: int = 5
    stale_hold_time: float = 0.5
    link_lost_time: float = 3.0
    land_on_failsafe: bool = True
    takeoff_timeout: float = 30.0
    land_timeout: float = 60.0
    prestream_time: float = 1.5
    source: str = ""


def load_safety(path: str | Path = "default") -> SafetyLimits:
    p = resolve(path, APP_DIR)
    s = Section.from_file(p)
    g = s.section("geofence")
    radius = g.number("radius", positive=True)
    amin = g.number("altitude_min")
    amax = g.number("altitude_max", positive=True)
    g.check("altitude_max", amax > amin, f"expected altitude_max > altitude_min ({amin})")
    g.done()
    tilt = s.number("tilt_limit", positive=True, max=90.0)
    st = s.section("stale")
    cycles = st.number("cycles", integer=True, min=1)
    hold = st.number("hold_time", min=0.0)
    st.done()
    lim = SafetyLimits(
        geofence_radius=radius, altitude_min=amin, altitude_max=amax,
        tilt_limit=math.radians(tilt), stale_cycles=cycles, stale_hold_time=hold,
        link_lost_time=s.number("link_lost_time", positive=True),
        land_on_failsafe=s.boolean("land_on_failsafe"),
        takeoff_timeout=s.number("takeoff_timeout", 30.0, positive=True),
        land_timeout=s.number("land_timeout", 60.0, positive=True),
        prestream_time=s.number("prestream_time", 1.5, min=1.05),
        source=str(p),
    )
    s.check("link_lost_time", lim.link_lost_time > lim.stale_hold_time,
            "expected link_lost_time > stale.hold_time")
    s.done()
    return lim


class SafetyMonitor:
    """Stateless per-cycle checks against SafetyLimits around a home position (NED, m)."""

    def __init__(self, limits: SafetyLimits, home: np.ndarray) -> None:
        self.limits = limits
        self.home = np.asarray(home, dtype=float).reshape(3)
        self._home = tuple(self.home.tolist())

    def check_measurement(self, meas: Measurement, tracking: bool = True) -> str | None:
        # plain floats: this runs every 4 ms and numpy's per-call overhead dominates here
        lim = self.limits
        x, y, z = meas.position.tolist()
        phi, theta, psi = meas.euler.tolist()
        if not math.isfinite(x + y + z + phi + theta + psi):
            return "nan: non-finite telemetry"
        tilt = max(abs(phi), abs(theta))
        if tilt > lim.tilt_limit:
            return (f"tilt: {math.degrees(tilt):.1f} deg > "
                    f"{math.degrees(lim.tilt_limit):.0f} deg")
        hx, hy, hz = self._home
        r = math.hypot(x - hx, y - hy)
        if r > lim.geofence_radius:
            return f"geofence: {r:.1f} m from home > {lim.geofence_radius:g} m"
        alt = -(z - hz)
        if alt > lim.altitude_max:
            return f"geofence: altitude {alt:.1f} m > {lim.altitude_max:g} m"
        if tracking and alt < lim.altitude_min:
            return f"geofence: altitude {alt:.1f} m < {lim.altitude_min:g} m"
        return None

    @staticmethod
    def check_command(cmd: Command, setpoint: np.ndarray | None = None) -> str | None:
        # one sum: NaN and inf propagate through it (a finite overflow to inf is absurd anyway)
        total = float(cmd.thrust) + float(cmd.torque.sum()) + float(cmd.attitude.sum()) \
            + float(cmd.body_rates.sum())
        for v in cmd.estimates.values():
            total += float(np.sum(v))
        if not math.isfinite(total) or (setpoint is not None and not math.isfinite(
                float(np.sum(setpoint)))):
            return SafetyMonitor._explain(cmd, setpoint)
        return None

    @staticmethod
    def _explain(cmd: Command, setpoint: np.ndarray | None) -> str:
        if not cmd.is_finite():
            bad = [k for k, v in cmd.estimates.items() if not np.all(np.isfinite(v))]
            where = f" in estimates {', '.join(bad)}" if bad else " in command"
            return "nan: non-finite value" + where
        return "nan: non-finite setpoint"
