"""SIGTERM to the app process while it is still taking off (before offboard): it lands,
disarms and exits 130 with the reason in the JSON; the log directory holds the events."""

import json
import signal
import subprocess
import sys

import pytest
from app_support import vehicle, vehicle_safe, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


def test_sigterm_during_takeoff_lands_and_disarms(tmp_path):
    with vehicle() as ep:
        ap = ep.vehicle.autopilot
        proc = subprocess.Popen(
            [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect",
             ep.offboard_url,
             "--mission", "hold_circle_hold", "--safety", "lockstep", "--no-dashboard",
             "--json", "--log", str(tmp_path / "run")],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert wait_until(lambda: ap.mode == "AUTO.TAKEOFF", 60)
            proc.send_signal(signal.SIGTERM)
            out, err = proc.communicate(timeout=90)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert vehicle_safe(ep)
        assert not ap.armed
    assert proc.returncode == 130, err[-2000:]
    assert json.loads(out.strip().splitlines()[-1])["failsafe"] == "interrupted (SIGTERM)"
    events = (tmp_path / "run" / "events.txt").read_text()
    assert "before offboard" in events and "landed" in events
    assert "Traceback" not in err
