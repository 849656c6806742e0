"""Link lost: the vehicle goes silent for longer than link_lost_time. The app stops streaming,
so the autopilot's own offboard-loss failsafe (COM_OF_LOSS_T, COM_OBL_RC_ACT) takes the
vehicle, and `fly` ends with "link lost" (the CLI exits 3 with a clear message).

Fault injection: the vehicle's own pause_telemetry hook silences its downlink; for a loss in
both directions the test also gates the vehicle's message handler for the same window."""

import threading
import time

import pytest
from app_support import fly_against, vehicle, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

HOLD = "name: hold10\nframe: relative\nstart_altitude: 3.0\nsegments:\n" \
       "  - {type: hold, duration: 10.0}\n"


def test_link_lost_hands_over_to_the_autopilot_failsafe(tmp_path):
    mission = tmp_path / "hold10.yaml"
    mission.write_text(HOLD)
    with vehicle() as ep:
        ap = ep.vehicle.autopilot
        modes = []
        handle = ep.vehicle._handle

        def gated(link, msg):  # uplink down while the downlink is paused
            if time.perf_counter() >= ep.vehicle._telemetry_paused_until:
                handle(link, msg)

        ep.vehicle._handle = gated

        def fault():
            if wait_until(lambda: ap.mode == "OFFBOARD", 60):
                threading.Event().wait(1.0)
                ep.vehicle.pause_telemetry(9.0)
                wait_until(lambda: modes.append(ap.mode) or ap.mode != "OFFBOARD", 20)

        th = threading.Thread(target=fault, daemon=True)
        th.start()
        res = fly_against(ep, tmp_path, mission=str(mission))
        th.join()
        assert modes and modes[-1] != "OFFBOARD"  # the autopilot left offboard by itself
        assert wait_until(lambda: ap.mode in ("AUTO.LOITER", "AUTO.LAND") or not ap.armed, 30)
    assert res.end == "link_lost", (res.end, res.failsafe)
    assert res.failsafe.startswith("stale telemetry") or res.failsafe.startswith("link lost")
    assert any("LINK LOST" in m for _, m in res.events)
