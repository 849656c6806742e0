"""End to end: `fly` through MAVSDK against the bundled vehicle, actuator output, the full
Section 6.4 hold/circle/hold (70 s, literal, with its 2.5 m jump at 15 s) in lockstep.

Bounds (calm air, config/sim/default.yaml): total RMSe the documented 0.446 +- 10 %
(docs/reproduction.md, "Through MAVSDK against the bundled vehicle"; the paper's EHGO-RLS-DI
hardware value is 0.4776 in 3.2 m/s gusts); each axis near 2x its measured value (y carries
the jump)."""

import numpy as np
import pytest
from app_support import assert_log_intact, fly_against, vehicle
from pymavlink import mavutil

pytestmark = [pytest.mark.slow, pytest.mark.timeout(170)]


def test_hold_circle_hold_actuator(tmp_path):
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission="hold_circle_hold", controller="ehgo-rls-di",
                          output="actuator")
        ap = ep.vehicle.autopilot
        assert not ap.armed  # landed and disarmed at the end
    assert res.end == "complete" and res.failsafe is None
    assert res.track_time == pytest.approx(70.0, abs=0.05)
    r = res.rmse
    # measured (lockstep, 3 flights, 2026-12-20): total 0.429-0.449, x 0.031-0.033, y 0.376-0.393,
    # z 0.022-0.023, psi 0.0000-0.0003 (psi: 0.001, the resolution of that spread)
    assert r["total"] == pytest.approx(0.446, rel=0.10), r
    assert r["x"] <= 0.065 and r["y"] <= 0.8 and r["z"] <= 0.045 and r["psi"] <= 0.001, r
    d = assert_log_intact(res.log)
    assert list(dict.fromkeys(d["phase"])) == ["prestream", "tracking", "stopping"]
    assert np.nanmax(np.abs(d["z"][d["phase"] == "tracking"] - d["zr"][d["phase"] ==
                                                                    "tracking"])) < 0.5
    steps = [m for _, m in res.events]
    for word in ("connected", "armed", "takeoff", "OFFBOARD active", "mission complete",
                 "offboard stopped", "landed", "disarmed"):
        assert any(word in m for m in steps), word
    # the .tlog holds both directions and pymavlink reads it
    tl = mavutil.mavlink_connection(res.tlog)
    seen = set()
    while (m := tl.recv_match()) is not None:
        seen.add(m.get_type())
    assert {"ATTITUDE", "LOCAL_POSITION_NED", "SET_ACTUATOR_CONTROL_TARGET", "COMMAND_LONG",
            "COMMAND_ACK", "HEARTBEAT"} <= seen
