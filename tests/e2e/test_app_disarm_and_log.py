"""After landing: a vehicle that does not disarm itself is disarmed by the app, and the
flight controller's log is asked for only once the telemetry says disarmed (the ACK of the
disarm command comes before the HEARTBEAT that shows it). Bundled vehicle, through MAVSDK."""

from __future__ import annotations

import pytest

from offboard.app.runtime import End
from tests.app_support import fly_against, short_line_mission, vehicle

pytestmark = pytest.mark.slow


def test_app_disarms_a_vehicle_that_does_not_and_then_asks_for_its_log(tmp_path):
    """COM_DISARM_LAND -1 (PX4: no auto-disarm): the app's 3 s wait for the auto-disarm runs
    out, it disarms, and the log step runs on a disarmed vehicle. The bundled vehicle keeps no
    MAVLink logs, so the line is "not downloaded (no_logs ...)". Without the wait for the
    telemetry the step was skipped without a line: seen on PX4 over a 115200-baud line, and
    here (seen failing) since the vehicle sends a new mode or arming state only with its 1 Hz
    HEARTBEAT, as PX4 does."""
    with vehicle() as ep:
        ep.vehicle.autopilot.params["COM_DISARM_LAND"] = -1.0
        res = fly_against(ep, tmp_path, mission=short_line_mission(tmp_path), output="rates",
                          fc_log=True)
        assert not ep.vehicle.autopilot.armed
    assert res.end is End.COMPLETE, (res.end, res.failsafe)
    msgs = [m for _, m in res.events]
    assert "landed" in msgs and "disarmed" in msgs, msgs
    logs = [m for m in msgs if m.startswith("flight controller log:")]
    assert logs == ["flight controller log: not downloaded (no_logs: no LOG_ENTRY within 1 s)"], \
        msgs
    assert msgs.index("disarmed") < msgs.index(logs[0]), msgs
