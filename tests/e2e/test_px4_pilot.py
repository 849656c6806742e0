"""PX4 SITL with a pilot on its ground-station link (tools/pilot.py) and a stand-in for the app on
the offboard link: the facts the bundled vehicle copies (tests/sim/test_vehicle_pilot.py) and
the app's authority rules rest on, measured where they come from.

- With a 20 Hz joystick, DO_SET_MODE POSCTL mid-offboard is accepted and held (10 s), centred
  sticks hold, a stick moves the vehicle; without one it is refused (TEMPORARILY_REJECTED,
  "Switching to Position is currently not available"); Hold needs no joystick.
- PX4's battery and geofence failsafes change the mode with the texts the bundled vehicle sends.
- PX4's ULog vehicle_command says who sent which command (sim/command_log.from_ulog)."""

from __future__ import annotations

import math
import time

import pytest
from pilot_support import APP, App
from pymavlink.dialects.v20 import common as M

from sim.command_log import AUTHORITY_COMMANDS, PILOT_SYSTEM, from_ulog, select
from tools.pilot import Pilot

pytestmark = pytest.mark.slow


@pytest.fixture
def flight(px4):
    """(px4, pilot, app): the pilot armed and took off to 3 m, the app flies OFFBOARD."""
    with Pilot.for_px4(px4.instance) as pilot:
        assert pilot.wait_heartbeat(10.0)
        app = App(px4.offboard_port, target_system=px4.system_id)
        try:
            assert pilot.arm() == M.MAV_RESULT_ACCEPTED
            assert pilot.takeoff(3.0) == M.MAV_RESULT_ACCEPTED
            assert pilot.wait_mode("AUTO.TAKEOFF", 5.0)
            assert pilot.wait_mode("AUTO.LOITER", 30.0)
            app.set_mode(6)
            assert pilot.wait_mode("OFFBOARD", 5.0)
            time.sleep(2.0)
            yield px4, pilot, app
        finally:
            app.close()


def _held(pilot: Pilot, mode: str, seconds: float) -> list[str]:
    """The modes seen each 0.2 s for `seconds` s (wall)."""
    seen = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        seen.append(pilot.mode)
        time.sleep(0.2)
    return [m for m in seen if m != mode]


def test_pilot_posctl_and_hold_on_px4(flight):
    px4, pilot, app = flight
    assert pilot.set_mode("POSCTL") == M.MAV_RESULT_TEMPORARILY_REJECTED  # no joystick yet
    assert pilot.wait_text("Switching to Position is currently not available", 2.0)
    assert pilot.mode == "OFFBOARD"
    pilot.joystick(True)
    time.sleep(1.0)
    t0 = time.monotonic()
    assert pilot.set_mode("POSCTL") == M.MAV_RESULT_ACCEPTED
    assert pilot.wait_mode("POSCTL", 2.0), time.monotonic() - t0
    p0 = app.position()
    assert _held(pilot, "POSCTL", 10.0) == []  # the app's setpoints keep coming all along
    p1 = app.position()
    assert math.dist(p0, p1) < 1.0  # centred sticks hold (EKF wander is ~0.3 m)
    pilot.sticks(x=600)  # forward: north at heading 0
    app.sleep_vehicle(3.0)
    p2 = app.position()
    pilot.sticks()
    # measured 2.9 m in these 3 s (of PX4's clock; in 3 s of wall time a CI run behind real
    # time moved 1.15 m): PX4's position mode accelerates (MPC_ACC_HOR, jerk-limited)
    # toward 0.6 MPC_VEL_MANUAL, where the bundled vehicle commands that velocity at once
    assert p2[0] - p1[0] > 1.5 and abs(p2[1] - p1[1]) < 1.0, (p1, p2)
    time.sleep(1.0)  # let the sticks settle: a moving stick in Hold takes over (below)
    assert pilot.mode == "POSCTL"
    assert pilot.set_mode("AUTO.LOITER") == M.MAV_RESULT_ACCEPTED
    assert pilot.wait_mode("AUTO.LOITER", 3.0), (pilot.mode_changes, pilot.statustexts[-5:])
    assert _held(pilot, "AUTO.LOITER", 10.0) == []
    # a stick moved in Hold is a takeover (COM_RC_OVERRIDE bit 0, PX4's default); measured
    # first by accident: Hold within ~0.3 s of centring a stick came back as POSCTL
    t_stick = time.monotonic()
    pilot.sticks(y=300)
    assert pilot.wait_mode("POSCTL", 3.0)
    assert pilot.wait_text("Pilot took over using sticks", 2.0, since=t_stick)
    pilot.sticks()
    # a joystick that goes silent is a manual-control loss: Hold for COM_FAIL_ACT_T, then
    # NAV_RCL_ACT 2, return
    t_off = time.monotonic()
    pilot.joystick(False)
    assert pilot.wait_text("Failsafe activated: entering Hold for 5 seconds", 5.0, since=t_off)
    assert pilot.wait_mode("AUTO.RTL", 15.0)
    px4.stop()
    cmds = from_ulog(px4.newest_ulog())
    mine = select(cmds, source_system=PILOT_SYSTEM, commands={M.MAV_CMD_DO_SET_MODE})
    assert [c.params[1] for c in mine] == [3.0, 3.0, 4.0], mine  # refused, accepted, Hold
    app_cmds = select(cmds, source_system=APP, commands=AUTHORITY_COMMANDS)
    assert [(c.command, c.params[1]) for c in app_cmds] == [(M.MAV_CMD_DO_SET_MODE, 6.0)]
    assert select(cmds, since=mine[1].t, source_system=APP, commands=AUTHORITY_COMMANDS) == []


def test_px4_battery_failsafe(flight):
    px4, pilot, app = flight
    b0 = app.latest("BATTERY_STATUS")
    assert b0 is not None and b0.voltages[1] == 65535 and b0.current_battery == -100
    assert pilot.set_param("SIM_BAT_MIN_PCT", 1.0)
    assert pilot.set_param("COM_LOW_BAT_ACT", 2, integer=True)
    t0 = time.monotonic()
    assert pilot.set_param("SIM_BAT_DRAIN", 20.0)
    assert pilot.wait_text("Low battery", 60.0, since=t0)
    # "Critical battery" is a health report PX4 may not send when it follows "Low battery"
    # within ~1.6 s (measured: sent in one run, not in the next); the failsafe text is always
    assert pilot.wait_text("Failsafe activated: entering Hold for 5 seconds", 20.0, since=t0)
    assert pilot.wait_mode("AUTO.LOITER", 3.0)
    assert pilot.wait_mode("AUTO.LAND", 15.0)  # 5 s of PX4 time, slower on a busy host
    b = app.latest("BATTERY_STATUS")
    assert b.charge_state >= M.MAV_BATTERY_CHARGE_STATE_CRITICAL and b.battery_remaining < 7


def test_px4_geofence_failsafe(flight):
    px4, pilot, app = flight
    assert pilot.set_param("GF_ACTION", 3, integer=True)
    assert pilot.set_param("GF_MAX_HOR_DIST", 3.0)
    t0 = time.monotonic()
    app.target = (8.0, 0.0, -3.0)
    assert pilot.wait_text("Geofence: exceeding maximum distance to Home", 15.0, since=t0)
    assert pilot.wait_text("Failsafe activated: entering Hold for 5 seconds", 2.0, since=t0)
    assert pilot.wait_mode("AUTO.LOITER", 3.0)
    assert pilot.wait_mode("AUTO.RTL", 15.0)
    assert pilot.wait_text("RTL: start return at", 3.0, since=t0)
