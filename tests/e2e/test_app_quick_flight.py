"""The edit loop's flight (`pytest -m "not slow"` runs it): the app, through MAVSDK, flies a 2 s
hold, 2 m north and a 2 s hold (app_support.short_line_mission) on the bundled vehicle in
lockstep, with the defaults a user gets (EHGO-RLS-DI, rates output, the auto start of
`offboard demo`), then lands and disarms. About 20 s; the full missions, both outputs and PX4
SITL are in the slow flights."""

import math

import numpy as np
import pytest
from app_support import assert_log_intact, fly_against, short_line_mission, vehicle

from offboard.app.authority import End

pytestmark = pytest.mark.timeout(120)


def test_quick_lockstep_flight_through_mavsdk(tmp_path):
    mission = short_line_mission(tmp_path)
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission=str(mission))  # the default output: rates
        ap = ep.vehicle.autopilot
        landed = not ap.armed
        end_pos = ep.vehicle.plant.position
    assert res.end is End.COMPLETE and res.failsafe is None, (res.end, res.failsafe)
    assert landed  # the app landed and the vehicle disarmed before fly() returned
    # tracking: total 0.027-0.029 measured (x 0.026-0.028, the step's lag); 2x for the bound
    r = res.rmse
    assert r["total"] < 0.06 and r["x"] < 0.06 and r["z"] < 0.01 and r["psi"] < 0.01, r
    d = assert_log_intact(res.log)
    tr = d["phase"] == "tracking"
    # the mission ended 2 m north of where tracking began (mm-level at the end of the hold)
    x0, xe = d["x"][tr][0], d["x"][tr][-1]
    assert abs(xe - x0 - 2.0) < 0.05, (x0, xe)
    assert np.all(np.isfinite(d["thrust"][tr]))
    # landed where the mission ended, on the ground (NED z 0 = home)
    assert math.hypot(end_pos[0] - xe, end_pos[1] - d["y"][tr][-1]) < 0.3, end_pos
    assert abs(end_pos[2]) < 0.1, end_pos
