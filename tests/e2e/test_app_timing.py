"""Real-time loop timing against the bundled vehicle in its own process (spawn_vehicle): a 27 s
hold / one 20 s circle / hold at 250 Hz through MAVSDK, rates output (the default): about 6,700
cycles of tracking, enough for a p99 (the full 70 s mission added 45 s of suite time and no
finding).

Targets (issue 4): p99 |period - 4 ms| <= 0.5 ms, p99 telemetry-to-setpoint latency <= 1.5 ms,
no cycle over 8 ms. They need an unloaded machine (or `chrt -f` for both processes); a CI
box shared with other jobs cannot promise them, so this test prints them for the record and
asserts behaviour: the flight completes (riding out stalls), samples are used, each answered
within its period, with bounds relative to what the vehicle sent and the period of this run."""

import asyncio
import json

import pytest

from offboard.app.authority import Start
from offboard.app.flight import FlyOptions, fly
from offboard.app.safety import APP_DIR, load_safety
from sim.vehicle import spawn_vehicle

pytestmark = [pytest.mark.slow, pytest.mark.timeout(200)]

# hold 3 s, one lap of the paper's circle (r 2.5 m, T 20 s) through x_init, hold 4 s
MISSION = """name: timing_circle
frame: relative
start_altitude: 2.5
joins: smooth
blend: 2.0
segments:
  - {type: hold, duration: 3.0}
  - {type: circle, duration: 20.0, radius: 2.5, period: 20.0, direction: cw, phase: 3pi/2}
  - {type: hold, duration: 4.0}
"""
TRACK_S = 27.0


def test_real_time_loop_timing(tmp_path, capsys):
    # the default limits, but ride out stalls up to 0.9 s (just under the vehicle's
    # COM_OF_LOSS_T, 1 s) instead of 0.5 s: a loaded CI machine stalls, the app must not fail
    safety = tmp_path / "safety.yaml"
    safety.write_text((APP_DIR / "default.yaml").read_text().replace(
        "hold_time: 0.5 ", "hold_time: 0.9 "))
    assert load_safety(safety).stale_hold_time == 0.9
    mission = tmp_path / "timing_circle.yaml"
    mission.write_text(MISSION)
    with spawn_vehicle(["--json"]) as ep:
        res = asyncio.run(fly(FlyOptions(start=Start.AUTO, fc_log=False, url=ep.offboard_url,
                                         mission=str(mission),
                                         safety=str(safety), log_dir=str(tmp_path / "run"),
                                         echo_events=False)))
        ep.process.terminate()
        out, err = ep.process.communicate(timeout=20)
    t = res.timing
    # the vehicle's own counter: ATTITUDE Hz it sent (sim time) since the app asked for 250
    req, sent = json.loads(out.strip().splitlines()[-1])[
        "rates_hz_requested_achieved"]["offboard"]["ATTITUDE"]
    with capsys.disabled():
        print(f"\nreal-time timing: {t}; vehicle sent ATTITUDE at {sent} Hz (asked {req}); "
              f"RMSe {res.rmse}")
    assert res.end == "complete", res.failsafe
    # bound: samples used vs the samples the vehicle says it sent over the tracking alone (the
    # loop also runs before and after it): 70-82 % measured on a loaded 2-core machine; a loop
    # that drops more than every other sample fails
    assert t["cycles"] >= 0.5 * TRACK_S * sent, (t["cycles"], sent)
    # bound: one cycle per sample, never faster than the 250 Hz telemetry (2.5 % for rounding)
    assert t["period_mean_ms"] >= 3.9
    # the reported rate is usable samples per second: never above what the vehicle sent
    assert 0.5 * sent <= t["rate_hz"] <= 1.03 * sent, (t["rate_hz"], sent)
    # bound: the loop answers the sample that woke it, not a sample late (latency >= one
    # period); ratio to this run's period, measured 0.5 on a loaded machine
    assert t["latency_p50_ms"] < t["period_mean_ms"], t
    # a sanity bound, not the tracking test (test_app_flight_*): total 0.0525 measured on a
    # quiet machine (x 0.038, y 0.008, z 0.006, psi 0.0005); 4x for a starved real-time loop
    assert res.rmse["total"] <= 0.2, res.rmse
