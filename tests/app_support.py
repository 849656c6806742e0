"""Shared helpers of the app's end-to-end tests: the real bundled vehicle (in-process thread,
lockstep so a 70 s mission takes ~35 s) and the real MAVSDK app. No mocks."""

from __future__ import annotations

import asyncio
import contextlib
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard.app.authority import Start
from offboard.app.flight import FlyOptions, fly
from offboard.log import read_log
from offboard.vehicles import VehicleKind, open_vehicle
from sim.vehicle import VehicleOptions

#: lockstep: the vehicle advances 4 ms when our setpoint arrives (or after 3 ms wall without
#: one). While nothing streams (preflight, takeoff, landing) it runs at 3x real time instead:
#: a 10 s mission's flight took 27-30 s at 1x and 20-24 s at 3x, tracking the same (total
#: RMSe 0.027-0.029 both); the app's waits are in wall time, so they span more sim time
LOCKSTEP = {"lockstep": True, "lockstep_timeout": 0.003, "speed": 3.0}


def offline_total_rmse(mission: Path | str, controller: str, seed: int,
                       sim: str = "windy") -> float:
    """Total RMSe of the same case flown offline (offboard.simulate: same airframe, gains,
    environment, seed; rotor-level output as the bundled vehicle's actuator path)."""
    from offboard.control.factory import EHGO_CONTROLLERS, FLIGHT_GAINS
    from offboard.simulate import simulate

    gains = FLIGHT_GAINS if controller in EHGO_CONTROLLERS else None
    return float(simulate(controller, str(mission), "paper_hw", sim, seed=seed,
                          output="rotors", gains=gains).rmse["total"])


@dataclass(frozen=True)
class HoldRmse:
    """Total RMSe m + rad of one short windy hold case, pinned from independent measurements
    (not from another run of the same code): offline, the value offline_total_rmse gives (+-10 %
    is a regression of the controller, the plant or the wind); flight, the bounds of a flight
    through MAVSDK against the bundled vehicle (about half the lowest and twice the highest
    measured: in 3.2 m/s gusts a flight cannot score near 0, a real-time flight varies)."""

    offline: float
    flight_min: float
    flight_max: float


#: the short hold cases of tests/e2e/test_app_demo.py (hold 4 s, windy seed 7, the demo's
#: conditions) and test_app_compare.py (hold 3 s, windy seed 3), by (mission name, controller,
#: seed). Offline measured with offline_total_rmse, the same as `offboard simulate --mission M
#: --controller C --sim windy --seed S --output rotors [--gains paper_hw_ekf]`: 0.0585, 0.1000,
#: 0.2807. Flights measured 2026-12-20 (`offboard demo --json` real time; `offboard compare
#: --json` lockstep; a 2-core host at load 5-10): demo 0.052, 0.050, 0.063 (0.044 earlier);
#: compare EHGO-RLS-DI 0.065, 0.072, 0.069 (0.084 earlier), PID 0.297, 0.283, 0.293 (0.32)
HOLD_RMSE = {
    ("hold4", "ehgo-rls-di", 7): HoldRmse(0.0585, 0.022, 0.125),
    ("hold3", "ehgo-rls-di", 3): HoldRmse(0.1000, 0.032, 0.17),
    ("hold3", "pid", 3): HoldRmse(0.2807, 0.14, 0.64),
}


def assert_hold_rmse(case: tuple[str, str, int], mission: Path, flight: float) -> None:
    """The case's offline RMSe (flown now) and the flight's (given) within HOLD_RMSE[case]."""
    import pytest

    pin = HOLD_RMSE[case]
    offline = offline_total_rmse(mission, case[1], seed=case[2])
    assert offline == pytest.approx(pin.offline, rel=0.10), (case, offline, pin)
    assert pin.flight_min < flight < pin.flight_max, (case, flight, pin)


@contextlib.contextmanager
def vehicle(**kw):
    """The bundled vehicle in this process (offboard.vehicles.open_vehicle, as every command
    gets its vehicle): lockstep (LOCKSTEP) unless lockstep=False, then in real time (speed 1
    unless given). Yields its sim.vehicle.Endpoints (ep.vehicle is the Vehicle itself)."""
    base = LOCKSTEP if kw.get("lockstep", True) else {}
    opts = VehicleOptions.ephemeral(**{**base, **kw})
    with open_vehicle(VehicleKind.BUNDLED, None, bundled=opts) as v:
        yield v.sim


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
