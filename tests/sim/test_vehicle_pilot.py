"""The bundled vehicle with a pilot on its GCS link (tools/pilot.py), over MAVLink as PX4 SITL is
flown in tests/e2e/test_px4_pilot.py: the pilot's commands are obeyed beside the app's, POSCTL
needs the joystick, PX4's failsafes fire, and the vehicle logs who sent which command."""

from __future__ import annotations

import time

import pytest
from pilot_support import APP, App
from pymavlink.dialects.v20 import common as M

from sim.command_log import AUTHORITY_COMMANDS, PILOT_SYSTEM, counts, first, select
from sim.mavlink_io import RawClient
from sim.vehicle import VehicleOptions, start_vehicle
from tools.pilot import Pilot

pytestmark = pytest.mark.slow

#: sim s per wall s: real time, so a host stall of up to COM_RC_LOSS_T (0.5 s) in the pilot's
#: 20 Hz joystick thread is not a joystick loss
SPEED = 1.0


@pytest.fixture
def flight():
    """(vehicle endpoints, pilot, app): the pilot has armed and taken off to 3 m, the app is
    flying OFFBOARD at (0, 0, -3)."""
    with start_vehicle(VehicleOptions.ephemeral(gcs=True, speed=SPEED)) as ep, \
            Pilot.for_bundled(ep) as pilot:
        assert pilot.wait_heartbeat(5.0)
        app = App(ep.offboard_port)
        try:
            assert pilot.arm() == M.MAV_RESULT_ACCEPTED
            assert pilot.takeoff(3.0) == M.MAV_RESULT_ACCEPTED
            # the mode before takeoff is Hold too: see the takeoff first (HEARTBEAT at 1 Hz)
            assert pilot.wait_mode("AUTO.TAKEOFF", 5.0)
            assert pilot.wait_mode("AUTO.LOITER", 15.0)
            app.set_mode(6)
            assert pilot.wait_mode("OFFBOARD", 3.0)
            yield ep, pilot, app
        finally:
            app.close()


def test_pilot_takes_over_and_the_vehicle_counts_who_commanded(flight):
    ep, pilot, app = flight
    v = ep.vehicle
    # no joystick: POSCTL refused as PX4 refuses it, the app keeps flying
    assert pilot.set_mode("POSCTL") == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert pilot.mode == "OFFBOARD"
    assert any("Switching to Position is currently not available" in t
               for _, _, t in pilot.statustexts)
    pilot.joystick(True)
    time.sleep(0.3)
    assert pilot.set_mode("POSCTL") == M.MAV_RESULT_ACCEPTED
    assert pilot.wait_mode("POSCTL", 2.0)
    t_switch = v.t
    while v.t < t_switch + 10.0:  # held for 10 s of sim time, the app streaming all along
        assert pilot.mode == "POSCTL"
        time.sleep(0.1)
    # the app's one command on the offboard link, the pilot's on the GCS link
    log = v.command_log
    switch = first(log, source_system=PILOT_SYSTEM, commands={M.MAV_CMD_DO_SET_MODE})
    assert switch is not None and switch.link == "gcs"
    app_cmds = select(log, source_system=APP, commands=AUTHORITY_COMMANDS)
    assert [(c.command, c.link, c.params[1]) for c in app_cmds] == [
        (M.MAV_CMD_DO_SET_MODE, "offboard", 6.0)]
    pilot_switches = select(log, source_system=PILOT_SYSTEM, commands={M.MAV_CMD_DO_SET_MODE})
    assert [c.result for c in pilot_switches][-1] == M.MAV_RESULT_ACCEPTED
    last_switch = pilot_switches[-1]
    assert select(log, since=last_switch.t, source_system=APP,
                  commands=AUTHORITY_COMMANDS) == []
    # the app commanding after the switch is seen (the count the lead's test asserts on)
    app.set_mode(4, 3)
    time.sleep(0.5)
    late = select(v.command_log, since=last_switch.t, source_system=APP,
                  commands=AUTHORITY_COMMANDS)
    assert len(late) == 1, counts(late)
    assert pilot.wait_mode("AUTO.LOITER", 2.0)  # the vehicle obeys it (PX4 would too)


def test_estimator_status_as_px4_sitl_sends_it(flight):
    """PX4 SITL measured: ESTIMATOR_STATUS at 0.5 Hz by default, flags 1023 on the ground and
    895 in the air (no CONST_POS_MODE), horizontal accuracy ~0.3 m."""
    ep, pilot, app = flight
    e = app.latest("ESTIMATOR_STATUS")
    assert e is not None and e.flags == 895 and e.pos_horiz_accuracy == pytest.approx(0.3)
    with start_vehicle(VehicleOptions.ephemeral()) as ground, \
            RawClient(ground.offboard_port) as c:
        assert c.wait_for("ESTIMATOR_STATUS", 3.0, lambda m: m.flags == 1023) is not None


def test_pilot_hold_is_held(flight):
    ep, pilot, app = flight
    assert pilot.set_mode("AUTO.LOITER") == M.MAV_RESULT_ACCEPTED  # Hold needs no joystick
    assert pilot.wait_mode("AUTO.LOITER", 2.0)
    t0 = ep.vehicle.t
    while ep.vehicle.t < t0 + 10.0:
        assert pilot.mode == "AUTO.LOITER"
        time.sleep(0.1)


def test_battery_failsafe_over_mavlink(flight):
    ep, pilot, app = flight
    v = ep.vehicle
    b0 = app.latest("BATTERY_STATUS")
    assert b0 is not None and b0.voltages[1] == 65535 and b0.current_battery == -100
    assert b0.type == M.MAV_BATTERY_TYPE_LIPO and b0.battery_function == M.MAV_BATTERY_FUNCTION_ALL
    v.params.set("SIM_BAT_MIN_PCT", 1.0)
    v.params.set("COM_LOW_BAT_ACT", 2)
    v.params.set("SIM_BAT_DRAIN", 10.0)
    t0 = time.monotonic()
    assert pilot.wait_mode("AUTO.LOITER", 25.0 / SPEED)
    assert pilot.wait_text("Failsafe activated: entering Hold", 1.0, since=t0)
    texts = pilot.texts_since(t0)
    assert "Low battery" in texts and "Critical battery" in texts
    assert "Failsafe activated: entering Hold for 5 seconds" in texts
    assert pilot.wait_mode("AUTO.LAND", 7.0 / SPEED)
    s = app.latest("SYS_STATUS")
    b = app.latest("BATTERY_STATUS")
    assert b.charge_state >= M.MAV_BATTERY_CHARGE_STATE_CRITICAL and b.battery_remaining < 7
    assert s.battery_remaining < 7 and s.voltage_battery < 4 * 3700  # 4 cells near empty
    assert b.voltages[0] == pytest.approx(s.voltage_battery, abs=60)


def test_geofence_failsafe_over_mavlink(flight):
    ep, pilot, app = flight
    ep.vehicle.params.set("GF_MAX_HOR_DIST", 3.0)
    ep.vehicle.params.set("GF_ACTION", 3)
    t0 = time.monotonic()
    app.target = (8.0, 0.0, -3.0)
    assert pilot.wait_mode("AUTO.LOITER", 10.0 / SPEED)
    assert pilot.wait_text("Geofence: exceeding maximum distance to Home", 1.0, since=t0)
    assert pilot.wait_mode("AUTO.RTL", 7.0 / SPEED)
    assert pilot.wait_text("RTL: start return at", 1.0, since=t0)


def test_a_failsafe_text_comes_before_the_mode_it_announces(flight):
    """As on PX4 SITL (STATUSTEXT at once, the mode at the next 1 Hz HEARTBEAT): a client that
    sees the new mode already has the failsafe's text."""
    ep, pilot, app = flight
    ep.vehicle.params.set("GF_MAX_HOR_DIST", 3.0)
    ep.vehicle.params.set("GF_ACTION", 3)
    app.target = (8.0, 0.0, -3.0)
    assert pilot.wait_mode("AUTO.LOITER", 10.0 / SPEED)
    t_mode = next(t for t, m in reversed(pilot.mode_changes) if m == "AUTO.LOITER")
    t_text = next(t for t, _, x in pilot.statustexts if x.startswith("Failsafe activated"))
    assert t_text <= t_mode
