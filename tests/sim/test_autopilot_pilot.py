"""sim/autopilot.py, the pilot's side: the joystick and position mode, manual-control loss,
return, the battery and geofence failsafes with PX4's hold delay and texts (the PX4 behaviour
they copy is measured in tests/e2e/test_px4_pilot.py).

Closed loop on sim/plant.py at the vehicle's 4 ms step, as tests/sim/test_autopilot.py flies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from sim.autopilot import (
    Autopilot,
    CommandResult,
    FailsafeAction,
    PositionSetpoint,
    VehicleState,
    battery_action,
)
from sim.battery import BatteryWarning
from sim.environment import Environment
from sim.plant import Plant

DT = 0.004
AF = load_airframe("paper_hw")


class Flight:
    """Autopilot + plant; `sticks` (x, y, z, r as MANUAL_CONTROL sends them) streamed at 20 Hz
    while set, `sp` (offboard) at 50 Hz while set. texts: every STATUSTEXT so far."""

    def __init__(self, **params: float) -> None:
        self.ap = Autopilot(AF, dict(params))
        self.plant = Plant(AF, Environment(ground_contact=True, rotor_level=True), 0)
        self.t = 0.0
        self.sticks: tuple[int, int, int, int] | None = None
        self.sp = None
        self._next_manual = self._next_sp = 0.0
        self.texts: list[str] = []
        self.modes: list[tuple[float, str]] = []
        self.ap.update(self.t, self.state())

    def state(self) -> VehicleState:
        p = self.plant
        return VehicleState(p.position, p.velocity, p.quaternion, p.body_rates, p.on_ground)

    def run(self, seconds: float, until=None) -> None:
        end = self.t + seconds
        while self.t < end - 1e-9:
            if self.sticks is not None and self.t >= self._next_manual - 1e-9:
                x, y, z, r = self.sticks
                self.ap.manual_control(self.t, x / 1000, y / 1000, z / 1000, r / 1000)
                self._next_manual = self.t + 0.05
            if self.sp is not None and self.t >= self._next_sp - 1e-9:
                self.ap.offboard_setpoint(self.t, self.sp)
                self._next_sp = self.t + 0.02
            cmd = self.ap.update(self.t, self.state())
            self.plant.step(self.t, DT, rotor_thrust=cmd.rotor_thrust)
            self.t += DT
            self.texts += [t for _, t in self.ap.pop_status_texts()]
            if not self.modes or self.modes[-1][1] != self.ap.mode:
                self.modes.append((self.t, self.ap.mode))
            if until is not None and until(self):
                return

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.plant.position, float)

    def take_off(self, alt: float = 3.0) -> None:
        assert self.ap.arm(self.t) == CommandResult.ACCEPTED
        assert self.ap.takeoff(self.t, alt) == CommandResult.ACCEPTED
        self.run(12.0, until=lambda f: f.ap.mode == "AUTO.LOITER")
        assert self.ap.mode == "AUTO.LOITER"
        self.run(2.0)

    def hold_mode_for(self, mode: str, seconds: float) -> bool:
        ok = True
        end = self.t + seconds
        while self.t < end - 1e-9:
            self.run(0.1)
            ok &= self.ap.mode == mode
        return ok


def test_posctl_needs_a_live_joystick():
    f = Flight()
    f.take_off()
    assert f.ap.set_mode(f.t, "POSCTL") == CommandResult.TEMPORARILY_REJECTED
    assert f.ap.mode == "AUTO.LOITER"
    f.run(0.1)
    assert "Switching to Position is currently not available" in f.texts
    f.sticks = (0, 0, 500, 0)
    f.run(0.2)
    assert f.ap.set_mode(f.t, "POSCTL") == CommandResult.ACCEPTED
    assert f.hold_mode_for("POSCTL", 10.0)


def test_posctl_centred_sticks_hold_and_a_stick_moves():
    f = Flight()
    f.take_off()
    f.sticks = (0, 0, 500, 0)
    f.run(0.2)
    assert f.ap.set_mode(f.t, "POSCTL") == CommandResult.ACCEPTED
    p0 = f.position.copy()
    f.run(10.0)
    assert np.linalg.norm(f.position - p0) < 0.2  # centred: holds where it was
    # half stick forward, heading north (yaw 0): ~ (0.5 - 0.1) / 0.9 * MPC_VEL_MANUAL north
    f.sticks = (500, 0, 500, 0)
    f.run(3.0)
    v = np.asarray(f.plant.velocity, float)
    assert 3.5 < v[0] < 5.5 and abs(v[1]) < 0.5 and abs(v[2]) < 0.3
    assert f.position[0] - p0[0] > 6.0
    # centred again: brakes and holds the point where it stopped
    f.sticks = (0, 0, 500, 0)
    f.run(4.0)
    p1 = f.position.copy()
    f.run(5.0)
    assert np.linalg.norm(f.position - p1) < 0.15
    assert np.linalg.norm(np.asarray(f.plant.velocity)) < 0.15
    # throttle up climbs at up to MPC_Z_VEL_MAX_UP; right stick moves east; yaw stick turns
    z0 = f.position[2]
    f.sticks = (0, 1000, 1000, 0)
    f.run(2.0)
    assert f.plant.velocity[2] < -2.0 and f.position[2] < z0 - 3.0 and f.plant.velocity[1] > 5
    f.sticks = (0, 0, 500, 1000)
    yaw0 = f.ap._hold_yaw
    f.run(1.0)
    turned = math.remainder(f.ap._hold_yaw - yaw0, 2 * math.pi)
    # MPC_MAN_Y_MAX 150 deg/s at full stick (the first 20 Hz sample lags by up to 50 ms)
    assert math.radians(150) * 0.94 < turned <= math.radians(150)


def test_joystick_loss_in_posctl_holds_then_returns_home_and_lands():
    f = Flight()
    f.take_off(3.0)
    home = f.ap.home.copy()
    f.sticks = (0, 0, 500, 0)
    f.run(0.2)
    assert f.ap.set_mode(f.t, "POSCTL") == CommandResult.ACCEPTED
    f.sticks = (600, 0, 500, 0)
    f.run(1.5)
    f.sticks = (0, 0, 500, 0)
    f.run(3.0)
    dist = float(np.hypot(*(f.position[:2] - home[:2])))
    assert 4.0 < dist < 10.0
    f.sticks = None  # the joystick goes silent
    t_lost = f.t
    f.run(0.7)
    assert f.ap.mode == "AUTO.LOITER" and f.ap.failsafe == "manual control lost"
    assert "Failsafe activated: entering Hold for 5 seconds" in f.texts
    f.run(5.0, until=lambda f: f.ap.mode != "AUTO.LOITER")
    assert f.ap.mode == "AUTO.RTL" and f.t - t_lost == pytest.approx(5.5, abs=0.1)
    # rtl.cpp's cone: within RTL_MIN_DIST the return altitude is distance / tan(45 deg)
    assert f.texts[-2:] == ["Failsafe activated",
                            f"RTL: start return at {int(488 + f.ap.rtl_altitude(dist, 3.0))} m "
                            f"({int(f.ap.rtl_altitude(dist, 3.0))} m above destination)"]
    f.run(60.0, until=lambda f: not f.ap.armed)
    assert not f.ap.armed and "RTL: land at destination" in f.texts
    assert np.hypot(*(f.position[:2] - home[:2])) < 0.5  # landed at home


def test_joystick_loss_is_ignored_where_com_rcl_except_says():
    f = Flight(COM_RCL_EXCEPT=2)  # bit 1: auto modes
    f.take_off()
    f.sticks = (0, 0, 500, 0)
    f.run(1.0)
    f.sticks = None
    f.run(3.0)
    assert f.ap.mode == "AUTO.LOITER" and f.ap.failsafe is None


def test_rtl_altitude_follows_px4s_cone():
    ap = Autopilot(AF, {})
    assert ap.rtl_altitude(1.0, 3.0) == 3.0  # inside NAV_ACC_RAD: 2 d, never below now
    assert ap.rtl_altitude(1.0, 0.5) == 2.0
    assert ap.rtl_altitude(9.0, 3.0) == pytest.approx(9.0)  # cone: d / tan 45
    assert ap.rtl_altitude(3.0, 1.0) == pytest.approx(4.0)  # at least 2 NAV_ACC_RAD
    assert ap.rtl_altitude(50.0, 3.0) == 30.0  # beyond RTL_MIN_DIST: RTL_RETURN_ALT
    assert ap.rtl_altitude(50.0, 40.0) == 40.0  # never descends to return


@pytest.mark.parametrize("act, expect", [
    (0, "AUTO.LOITER"),  # warn only: the mode stays
    (2, "AUTO.LAND"),    # land at critical (after the hold delay)
    (3, "AUTO.LAND"),    # return at critical, land at emergency: emergency comes in the delay
])
def test_battery_failsafe(act, expect):
    f = Flight(SIM_BAT_DRAIN=20.0, SIM_BAT_MIN_PCT=1.0, COM_LOW_BAT_ACT=act)
    f.take_off()
    assert f.ap.battery_reading.warning == BatteryWarning.NONE
    f.run(25.0, until=lambda f: "Critical battery" in f.texts)
    assert "Low battery" in f.texts and "Critical battery" in f.texts
    r = f.ap.battery_reading
    assert r.cells == 4 and r.remaining < 0.07 and r.current == -1.0
    assert r.voltage == pytest.approx(4 * (3.6 + f.ap.battery.charge * 0.45))
    f.run(8.0)
    assert "Emergency battery level" in f.texts
    if act == 0:
        assert f.ap.mode == "AUTO.LOITER" and f.ap.failsafe is None
        assert not any(t.startswith("Failsafe") for t in f.texts)
        return
    i = f.texts.index("Critical battery")
    assert f.texts[i + 1] == "Failsafe activated: entering Hold for 5 seconds"
    assert f.ap.mode == expect and f.ap.failsafe.startswith("battery")
    assert [m for _, m in f.modes][-2:] == ["AUTO.LOITER", expect]


def test_battery_drains_only_armed_and_not_below_sim_bat_min_pct():
    f = Flight(SIM_BAT_DRAIN=10.0)  # SIM_BAT_MIN_PCT 50 (PX4 SITL's default)
    f.run(2.0)
    assert f.ap.battery_reading.remaining == 1.0
    f.take_off()
    f.run(10.0)
    assert f.ap.battery.charge == 0.5
    assert f.ap.battery_reading.remaining == pytest.approx(0.5, abs=0.01)
    assert f.ap.battery_reading.warning == BatteryWarning.NONE


def test_battery_action_table_is_pxs():
    W = BatteryWarning
    assert battery_action(3, W.CRITICAL) == FailsafeAction.RTL
    assert battery_action(3, W.EMERGENCY) == FailsafeAction.LAND
    assert battery_action(1, W.EMERGENCY) == FailsafeAction.RTL
    assert battery_action(2, W.CRITICAL) == FailsafeAction.LAND
    assert battery_action(0, W.EMERGENCY) == FailsafeAction.WARN
    assert battery_action(2, W.LOW) == FailsafeAction.WARN


@pytest.mark.parametrize("action, first, then", [
    (3, "AUTO.LOITER", "AUTO.RTL"),  # return: hold COM_FAIL_ACT_T first
    (2, "AUTO.LOITER", "AUTO.LOITER"),  # hold at once
    (5, "AUTO.LOITER", "AUTO.LAND"),
])
def test_geofence_failsafe(action, first, then):
    f = Flight(GF_MAX_HOR_DIST=3.0, GF_ACTION=action)
    f.take_off()
    f.sp = PositionSetpoint(position=np.array([6.0, 0.0, -3.0]), yaw=0.0)
    f.run(0.2)
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.ACCEPTED
    f.run(8.0, until=lambda f: f.ap.mode != "OFFBOARD")
    assert "Geofence: exceeding maximum distance to Home" in f.texts
    assert np.hypot(*f.position[:2]) == pytest.approx(3.0, abs=0.2)
    assert f.ap.mode == first and f.ap.failsafe == "geofence breached"
    f.run(5.5)
    assert f.ap.mode == then  # the app's setpoints keep coming: PX4 does not go back


def test_geofence_altitude():
    f = Flight(GF_MAX_VER_DIST=4.0, GF_ACTION=2)
    f.take_off(3.0)
    assert f.ap.failsafe is None
    f.sp = PositionSetpoint(position=np.array([0.0, 0.0, -6.0]), yaw=0.0)
    f.run(0.2)
    f.ap.set_mode(f.t, "OFFBOARD")
    f.run(6.0, until=lambda f: f.ap.mode != "OFFBOARD")
    assert "Geofence: exceeding maximum altitude above Home" in f.texts
    assert f.ap.mode == "AUTO.LOITER"


def test_a_pilots_mode_change_ends_the_failsafe():
    f = Flight(GF_MAX_HOR_DIST=3.0, GF_ACTION=3)
    f.take_off()
    f.sticks = (0, 0, 500, 0)
    f.sp = PositionSetpoint(position=np.array([6.0, 0.0, -3.0]), yaw=0.0)
    f.run(0.2)
    f.ap.set_mode(f.t, "OFFBOARD")
    f.run(8.0, until=lambda f: f.ap.mode != "OFFBOARD")
    assert f.ap.set_mode(f.t, "POSCTL") == CommandResult.ACCEPTED  # during the hold delay
    assert f.hold_mode_for("POSCTL", 10.0) and f.ap.failsafe is None


def test_joystick_loss_in_hold_returns_too():
    """PX4 SITL (measured, tests/e2e/test_px4_pilot.py): COM_RCL_EXCEPT 0 does not exempt Hold;
    a silent joystick there holds COM_FAIL_ACT_T, then returns."""
    f = Flight()
    f.take_off()
    f.sticks = (0, 0, 500, 0)
    f.run(1.0)
    f.sticks = None
    f.run(1.0)
    assert "Failsafe activated: entering Hold for 5 seconds" in f.texts
    f.run(5.0)
    assert f.ap.mode == "AUTO.RTL"


@pytest.mark.parametrize("act, joystick, expect", [
    (0, True, ["POSCTL"]),                       # position mode with the pilot's sticks
    (0, False, ["AUTO.RTL"]),                    # no sticks: return at once (PX4 measured)
    (1, True, ["ALTCTL"]),
    (3, False, ["AUTO.LOITER", "AUTO.RTL"]),     # hold COM_FAIL_ACT_T, then return
])
def test_offboard_loss_by_com_obl_rc_act(act, joystick, expect):
    f = Flight(COM_OBL_RC_ACT=act)
    f.take_off()
    if joystick:
        f.sticks = (0, 0, 500, 0)
    f.sp = PositionSetpoint(position=np.array([0.0, 0.0, -3.0]), yaw=0.0)
    f.run(0.2)
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.ACCEPTED
    f.run(1.0)
    n = len(f.modes)
    f.sp = None
    f.run(7.0)
    assert [m for _, m in f.modes[n:]] == expect and f.ap.failsafe == "offboard signal lost"


@pytest.mark.parametrize("mode, override, taken", [
    ("AUTO.LOITER", 1, True),   # PX4 default: sticks take over auto modes
    ("OFFBOARD", 1, False),     # ...but not offboard
    ("OFFBOARD", 3, True),      # unless COM_RC_OVERRIDE bit 1 says so
])
def test_stick_override(mode, override, taken):
    f = Flight(COM_RC_OVERRIDE=override)
    f.take_off()
    f.sticks = (0, 0, 500, 0)
    f.sp = PositionSetpoint(position=np.array([0.0, 0.0, -3.0]), yaw=0.0)
    f.run(0.2)
    assert f.ap.set_mode(f.t, mode) == CommandResult.ACCEPTED
    f.run(2.0)
    assert f.ap.mode == mode  # centred, still sticks: no takeover
    f.sticks = (0, 300, 500, 0)  # roll stick to 30 %
    f.run(1.0)
    assert (f.ap.mode == "POSCTL") == taken
    assert ("Pilot took over using sticks" in f.texts) == taken


def test_no_stick_override_during_a_failsafe_hold_delay():
    f = Flight(GF_MAX_HOR_DIST=3.0, GF_ACTION=3)
    f.take_off()
    f.sticks = (0, 0, 500, 0)
    f.sp = PositionSetpoint(position=np.array([6.0, 0.0, -3.0]), yaw=0.0)
    f.run(0.2)
    f.ap.set_mode(f.t, "OFFBOARD")
    f.run(8.0, until=lambda f: f.ap.mode != "OFFBOARD")
    f.sticks = (0, 500, 500, 0)
    f.run(1.0)
    assert f.ap.mode == "AUTO.LOITER"  # PX4: mode switch only (AlwaysModeSwitchOnly)


def test_a_stick_movement_in_one_burst_still_takes_over():
    """Two MANUAL_CONTROL samples handled in the same vehicle step (found by the pilot
    conformance scenario: a burst after a host stall) are a movement, not a clock reset."""
    f = Flight()
    f.take_off()
    f.sticks = (0, 0, 500, 0)
    f.run(1.0)
    f.sticks = None
    f.ap.manual_control(f.t, 0.0, 0.0, 0.5, 0.0)
    f.ap.manual_control(f.t, 0.0, 0.3, 0.5, 0.0)  # same instant
    f.sticks = (0, 300, 500, 0)
    f.run(0.5)
    assert f.ap.mode == "POSCTL"
