"""Each failsafe fires when its fault is injected, against the real bundled vehicle through
MAVSDK (lockstep): NaN in the controller, geofence breach, the vehicle stops sending telemetry,
SIGINT to the app process. Afterwards the vehicle is in Hold or landed and the log reads back."""

import json
import os
import signal
import subprocess
import sys
import threading

import pytest
from app_support import assert_log_intact, fly_against, vehicle, vehicle_safe, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

HOLD = "name: hold8\nframe: relative\nstart_altitude: 3.0\nsegments:\n" \
       "  - {type: hold, duration: 8.0}\n"


@pytest.fixture
def hold_mission(tmp_path):
    p = tmp_path / "hold8.yaml"
    p.write_text(HOLD)
    return str(p)


def _offboard(ep) -> bool:
    return ep.vehicle.autopilot.mode == "OFFBOARD"


def _offboard_for(ep, sim_s: float) -> bool:
    """Wait until the vehicle has flown OFFBOARD for sim_s seconds of its own (lockstep) clock:
    a wall-clock wait gives a varying number of control cycles on a slow host (seen: under 100
    tracking rows after 1 s of wall time in CI)."""
    if not wait_until(lambda: _offboard(ep), 60):
        return False
    t0 = ep.vehicle.t
    return wait_until(lambda: ep.vehicle.t >= t0 + sim_s, 60)


def test_nan_in_controller_leaves_offboard_and_lands(tmp_path, hold_mission):
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission=hold_mission, inject_nan_at=2.0)
        assert vehicle_safe(ep)
        assert ep.vehicle.autopilot.stats["rejected_nonfinite"] == 0  # NaN never left the app
    assert res.end == "failsafe" and res.failsafe.startswith("nan"), res.failsafe
    d = assert_log_intact(res.log)
    assert any(str(f).startswith("nan") for f in d["failsafe"])
    assert 1.9 <= res.track_time <= 2.5
    assert any("landed" in m for _, m in res.events)


def test_geofence_breach(tmp_path):
    safety = tmp_path / "fence.yaml"
    from offboard.config import CONFIG_DIR

    safety.write_text((CONFIG_DIR / "app" / "lockstep.yaml").read_text().replace(
        "radius: 15.0", "radius: 2.0"))
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission="square", safety=str(safety))
        assert vehicle_safe(ep)
    assert res.end == "failsafe" and res.failsafe.startswith("geofence"), res.failsafe
    assert res.track_time < 10.0  # the north leg crosses 2 m at about t = 5 s
    assert_log_intact(res.log)


def test_vehicle_stops_sending_telemetry(tmp_path, hold_mission):
    with vehicle() as ep:
        def fault():
            if _offboard_for(ep, 1.0):
                ep.vehicle.pause_telemetry(2.5)

        th = threading.Thread(target=fault, daemon=True)
        th.start()
        res = fly_against(ep, tmp_path, mission=hold_mission)
        th.join()
        assert vehicle_safe(ep)
    assert res.end == "failsafe" and res.failsafe.startswith("stale telemetry"), res.failsafe
    assert_log_intact(res.log)


def test_sigint_to_the_app_process(tmp_path, hold_mission):
    with vehicle() as ep:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen(
            [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect",
             ep.offboard_url,
             "--mission", hold_mission, "--safety", "lockstep", "--no-dashboard", "--json",
             "--log", str(tmp_path / "run")],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        try:
            assert _offboard_for(ep, 1.0)
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert vehicle_safe(ep)
        assert not ep.vehicle.autopilot.armed  # Ctrl-C: hold, land AND disarm
    assert proc.returncode == 130, err[-2000:]
    res = json.loads(out.strip().splitlines()[-1])
    assert res["failsafe"] == "interrupted (SIGINT)"
    assert "Traceback" not in err
    assert_log_intact(res["log"])
