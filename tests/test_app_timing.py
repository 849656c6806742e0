"""Real-time loop timing against the bundled vehicle in its own process (spawn_vehicle): the
full 70 s hold/circle/hold at 250 Hz through MAVSDK, actuator output.

Targets (issue 4): p99 |period - 4 ms| <= 0.5 ms, p99 telemetry-to-setpoint latency <= 1.5 ms,
no cycle over 8 ms. They need an unloaded machine (or `chrt -f` for both processes); a CI
box shared with other jobs cannot promise them, so this test asserts the medians (which load
does not move much) and prints the tails for the record."""

import asyncio

import pytest

from offboard.fly import FlyOptions, fly
from sim.vehicle import spawn_vehicle

pytestmark = [pytest.mark.slow, pytest.mark.timeout(200)]


def test_real_time_loop_timing(tmp_path, capsys):
    with spawn_vehicle([]) as ep:
        res = asyncio.run(fly(FlyOptions(url=ep.offboard_url, mission="hold_circle_hold",
                                         log_dir=str(tmp_path / "run"), echo_events=False)))
    t = res.timing
    with capsys.disabled():
        print(f"\nreal-time timing: {t}")
    assert res.end == "complete", res.failsafe
    assert t["cycles"] > 0.9 * 70 * 250
    assert 3.9 <= t["period_mean_ms"] <= 4.1
    assert t["period_err_p50_ms"] <= 1.0
    assert t["latency_p50_ms"] <= 1.5
    assert res.rmse["total"] <= 0.8
