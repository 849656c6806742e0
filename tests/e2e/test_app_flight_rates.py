"""End to end: the full hold/circle/hold with the "rates" output (body rates + thrust, what a
current PX4 takes) against the bundled vehicle's own rate loop, in lockstep.

Bounds (calm air): total RMSe the documented 0.445 +- 10 % (docs/reproduction.md); each axis
near 2x its measured value."""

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
    # measured (lockstep, 3 flights, 2026-12-20): total 0.438-0.450, x 0.031, y 0.383-0.394,
    # z 0.020-0.021, psi 0.0041-0.0044
    assert r["total"] == pytest.approx(0.445, rel=0.10), r
    assert r["x"] <= 0.065 and r["y"] <= 0.8 and r["z"] <= 0.04 and r["psi"] <= 0.009, r
    d = assert_log_intact(res.log)
    assert "sp_p" in d and "sp_thrust" in d
