"""Shared helpers of the app's end-to-end tests: the real bundled vehicle (in-process thread,
lockstep so a 70 s mission takes ~35 s) and the real MAVSDK app. No mocks."""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import numpy as np

from offboard.authority import Start
from offboard.fly import FlyOptions, fly
from offboard.log import read_log
from sim.vehicle import VehicleOptions, start_vehicle

#: lockstep: the vehicle advances 4 ms when our setpoint arrives (or after 3 ms wall without
#: one). While nothing streams (preflight, takeoff, landing) it runs at 3x real time instead:
#: a 10 s mission's flight took 27-30 s at 1x and 20-24 s at 3x, tracking the same (total
#: RMSe 0.027-0.029 both); the app's waits are in wall time, so they span more sim time
LOCKSTEP = {"lockstep": True, "lockstep_timeout": 0.003, "speed": 3.0}


def offline_total_rmse(mission: Path | str, controller: str, seed: int,
                       sim: str = "windy") -> float:
    """Total RMSe of the same case flown offline (offboard.simulate: same airframe, gains,
    environment, seed; rotor-level output as the bundled vehicle's actuator path): the
    independent yardstick for a real-time flight's RMSe bound."""
    from offboard.control.factory import EHGO_CONTROLLERS, FLIGHT_GAINS
    from offboard.simulate import simulate

    gains = FLIGHT_GAINS if controller in EHGO_CONTROLLERS else None
    return float(simulate(controller, str(mission), "paper_hw", sim, seed=seed,
                          output="rotors", gains=gains).rmse["total"])


#: a flight over MAVLink against the bundled vehicle scores within this of the offline run of
#: the same case: measured 0.044 vs 0.058 (demo hold, seed 7), 0.084 vs 0.100 and 0.32 vs 0.28
#: (compare hold, seed 3, EHGO-RLS-DI / PID); the start (after a real takeoff and settle, not
#: at rest on the reference) and the link's latency account for the rest. The bound tests that
#: the MAVLink path loses nothing against the controller's own offline quality, which the
#: offline tests (test_simulate, test_control_closed_loop) bound on their own
def flight_bound(offline: float) -> float:
    return 1.5 * offline + 0.03


def vehicle(**kw):
    """The bundled vehicle in this process: lockstep (LOCKSTEP) unless lockstep=False, then
    in real time (speed 1 unless given)."""
    base = LOCKSTEP if kw.get("lockstep", True) else {}
    return start_vehicle(VehicleOptions.ephemeral(**{**base, **kw}))


def fly_against(ep, tmp_path: Path, **kw):
    kw.setdefault("safety", "lockstep")
    kw.setdefault("start", Start.AUTO)  # the app arms and takes off: no pilot in these tests
    kw.setdefault("fc_log", False)  # the flight-log download has its own test (test_serial_link)
    opts = FlyOptions(url=ep.offboard_url, log_dir=str(tmp_path / "run"), echo_events=False,
                      **kw)
    return asyncio.run(fly(opts))


def wait_until(pred, timeout: float, poll: float = 0.05) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(poll)
    return False


def assert_log_intact(path: str | Path) -> dict:
    """The CSV reads back, has the app's columns and a tracking phase with finite positions."""
    d = read_log(path)
    for c in ("t", "x", "xr", "thrust", "period_ms", "latency_ms", "phase", "failsafe"):
        assert c in d, c
    tracking = d["phase"] == "tracking"
    assert tracking.sum() > 100
    assert np.all(np.isfinite(d["x"][tracking]))
    return d


def vehicle_safe(ep, timeout: float = 30.0) -> bool:
    """The vehicle ends in Hold or on the ground (landed / disarmed)."""
    ap = ep.vehicle.autopilot
    return wait_until(lambda: (not ap.armed) or ap.mode in ("AUTO.LOITER", "AUTO.LAND"),
                      timeout)


def short_line_mission(directory: Path, final_hold: float = 2.0) -> Path:
    """A ~10 s mission for fault flights (2 s hold, 2 m north at 1 m/s, final_hold s), written
    to directory/short_line.yaml; returns its path."""
    path = Path(directory) / "short_line.yaml"
    path.write_text("name: short_line\nframe: relative\nstart_altitude: 2.5\nsegments:\n"
                    "  - {type: hold, duration: 2.0}\n"
                    "  - {type: line, by: [2.0, 0.0, 0.0], speed: 1.0, accel: 0.8}\n"
                    f"  - {{type: hold, duration: {final_hold}}}\n")
    return path
