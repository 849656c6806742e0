"""End to end: the full hold/circle/hold with the "rates" output (body rates + thrust, what a
current PX4 takes) against the bundled vehicle's own rate loop, in lockstep.

Documented bound (calm air): total RMSe <= 0.8, as for the actuator output."""

import pytest
from app_support import assert_log_intact, fly_against, vehicle

pytestmark = [pytest.mark.slow, pytest.mark.timeout(170)]


def test_hold_circle_hold_rates(tmp_path):
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission="hold_circle_hold", controller="ehgo-rls-di",
                          output="rates")
        assert not ep.vehicle.autopilot.armed
        assert ep.vehicle.autopilot.stats["setpoints"] > 15000  # one per cycle, 70 s
    assert res.end == "complete" and res.failsafe is None
    r = res.rmse
    assert r["total"] <= 0.8 and r["x"] <= 0.2 and r["z"] <= 0.15 and r["psi"] <= 0.05, r
    d = assert_log_intact(res.log)
    assert "sp_p" in d and "sp_thrust" in d
