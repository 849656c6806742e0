"""sim/autopilot.py: PX4-like arming, modes, offboard proof of life, failsafe, takeoff, land.

Closed-loop cases fly the autopilot on sim/plant.py (rotor level, motor lag, ground contact)
at a 4 ms step, the way the vehicle steps it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from sim.autopilot import (
    ActuatorSetpoint,
    AttitudeSetpoint,
    Autopilot,
    CommandResult,
    LandedState,
    PositionSetpoint,
    RatesSetpoint,
    VehicleState,
)
from sim.environment import Environment
from sim.plant import Plant

DT = 0.004
AF = load_airframe("paper_hw")


class Flight:
    """Autopilot + plant stepped together; `sp` (if set) is streamed at `sp_rate` Hz."""

    def __init__(self, **params: float) -> None:
        self.params: dict[str, float] = dict(params)
        self.ap = Autopilot(AF, self.params)
        self.plant = Plant(AF, Environment(ground_contact=True, rotor_level=True), 0)
        self.t = 0.0
        self.sp = None
        self.sp_rate = 50.0
        self._next_sp = 0.0
        self.ap.update(self.t, self.state())

    def state(self) -> VehicleState:
        p = self.plant
        return VehicleState(p.position, p.velocity, p.quaternion, p.body_rates, p.on_ground)

    def run(self, seconds: float, until=None) -> None:
        end = self.t + seconds
        while self.t < end - 1e-9:
            if self.sp is not None and self.t >= self._next_sp - 1e-9:
                self.ap.offboard_setpoint(self.t, self.sp)
                self._next_sp = self.t + 1.0 / self.sp_rate
            cmd = self.ap.update(self.t, self.state())
            self.plant.step(self.t, DT, rotor_thrust=cmd.rotor_thrust)
            self.t += DT
            if until is not None and until(self):
                return

    @property
    def altitude(self) -> float:
        return -float(self.plant.position[2])

    def take_off(self, alt: float = 2.5) -> None:
        assert self.ap.arm(self.t) == CommandResult.ACCEPTED
        assert self.ap.takeoff(self.t, alt) == CommandResult.ACCEPTED
        self.run(10.0, until=lambda f: f.ap.mode == "AUTO.LOITER")
        assert self.ap.mode == "AUTO.LOITER"
        self.run(3.0)


def test_arm_disarm_on_ground():
    f = Flight()
    assert f.ap.landed and not f.ap.armed
    assert f.ap.disarm(f.t) == CommandResult.ACCEPTED  # already disarmed: nothing to do
    assert f.ap.arm(f.t) == CommandResult.ACCEPTED and f.ap.armed
    assert f.ap.arm(f.t) == CommandResult.ACCEPTED  # already armed on the ground
    f.run(0.5)
    assert f.altitude < 0.01  # armed in Hold on the ground: idles, does not climb
    assert f.ap.disarm(f.t) == CommandResult.ACCEPTED and not f.ap.armed
    texts = [t for _, t in f.ap.pop_status_texts()]
    assert "Armed by external command" in texts and f.ap.pop_status_texts() == []


def test_disarm_denied_in_flight_unless_forced_and_arm_denied_in_air():
    f = Flight()
    f.take_off(2.0)
    assert f.ap.landed_state == LandedState.IN_AIR
    assert f.ap.disarm(f.t) == CommandResult.DENIED and f.ap.armed
    assert f.ap.arm(f.t) == CommandResult.DENIED  # "already armed" in the air
    assert f.ap.disarm(f.t, force=True) == CommandResult.ACCEPTED and not f.ap.armed
    f.run(0.1)
    assert f.ap.arm(f.t) == CommandResult.DENIED  # falling, not landed


def test_auto_preflight_disarm():
    f = Flight(COM_DISARM_PRFLT=2.0)
    f.ap.arm(f.t)
    f.run(1.5)
    assert f.ap.armed
    f.run(1.0)
    assert not f.ap.armed
    assert any("preflight" in t for _, t in f.ap.pop_status_texts())


def test_unknown_mode_unsupported():
    f = Flight()
    assert f.ap.set_mode(f.t, "AUTO.MISSION") == CommandResult.UNSUPPORTED
    assert f.ap.mode == "AUTO.LOITER"  # unchanged: PX4 boots into Hold


def test_offboard_available_after_one_setpoint():
    """PX4 (commander offboardCheck.cpp): one setpoint younger than COM_OF_LOSS_T is enough; no
    rate or duration. Disarmed, any mode is accepted (UserModeIntention) but arming then waits
    for the signal. (This test asserted the docs' >= 2 Hz for > 1 s before: PX4 does not.)"""
    f = Flight()
    # disarmed: accepted as the intention, no failsafe, arming refused until a setpoint comes
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.ACCEPTED
    assert not f.ap.prearm_ok(f.t)
    f.run(2.0)
    assert f.ap.mode == "OFFBOARD" and f.ap.failsafe is None
    assert f.ap.arm(f.t) == CommandResult.TEMPORARILY_REJECTED
    assert f.ap.set_mode(f.t, "AUTO.LOITER") == CommandResult.ACCEPTED and f.ap.prearm_ok(f.t)
    # armed in flight with no setpoint ever: refused
    f.take_off(2.0)
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.TEMPORARILY_REJECTED
    # ONE setpoint, then start (MAVSDK's example): accepted
    assert f.ap.offboard_setpoint(f.t, PositionSetpoint(f.plant.position.copy()))
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.ACCEPTED
    assert f.ap.mode == "OFFBOARD"
    f.ap.set_mode(f.t, "AUTO.LOITER")
    # older than COM_OF_LOSS_T: refused again
    f.run(f.ap.param("COM_OF_LOSS_T") + 0.1)
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.TEMPORARILY_REJECTED


def test_nan_and_absurd_setpoints_rejected_and_not_proof_of_life():
    f = Flight()
    bad = [RatesSetpoint(np.array([math.nan, 0, 0]), 0.5),
           RatesSetpoint(np.zeros(3), math.inf),
           RatesSetpoint(np.array([500.0, 0, 0]), 0.5),
           AttitudeSetpoint(np.array([3.0, 0, 0, 0]), 0.5),
           ActuatorSetpoint(np.array([0, 0, 0, math.nan])),
           ActuatorSetpoint(np.array([7.0, 0, 0, 0.5])),
           PositionSetpoint(np.array([0, 0, math.nan])),
           PositionSetpoint(None, None),
           "not a setpoint"]
    t = 0.0
    for _ in range(20):
        for sp in bad:
            assert f.ap.offboard_setpoint(t, sp) is False
        t += 0.1
    assert f.ap.stats["rejected"] == 20 * len(bad)
    assert f.ap.stats["rejected_nonfinite"] >= 20 * 4 and f.ap.stats["setpoints"] == 0
    assert not f.ap.offboard_available(t)
    # slightly out of range is clamped, not rejected
    assert f.ap.offboard_setpoint(t, RatesSetpoint(np.array([9.0, 0, 0]), 1.02))
    assert f.ap.stats["clamped"] == 2


def _offboard_hover(f: Flight, sp) -> None:
    f.take_off(2.0)
    f.sp = sp
    f.run(1.3)
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.ACCEPTED


def test_offboard_actuator_setpoint_flies_through_the_normalizer():
    f = Flight()
    f.take_off(2.0)
    hover = AF.hover_thrust
    f.sp = ActuatorSetpoint(np.array([0.0, 0.0, 0.0, hover + 0.05]))
    f.run(1.3)
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.ACCEPTED
    z0 = f.altitude
    f.run(0.5)
    # more than hover thrust, no torque: it climbs
    assert f.altitude > z0 + 0.05
    assert np.allclose(f.ap.normalizer.from_actuator(f.sp.controls)[0],
                       (hover + 0.05) * AF.max_total_thrust)


def test_offboard_position_setpoint_tracks():
    f = Flight()
    _offboard_hover(f, PositionSetpoint(np.array([1.0, -1.0, -3.0]), None, 0.5))
    f.run(8.0)
    assert np.allclose(f.plant.position, [1.0, -1.0, -3.0], atol=0.1)
    assert abs(f.plant.euler[2] - 0.5) < 0.05


def test_offboard_loss_failsafe_hold_then_land_then_disarm():
    f = Flight(COM_OF_LOSS_T=0.5, COM_FAIL_ACT_T=1.0, COM_DISARM_LAND=1.0)
    _offboard_hover(f, PositionSetpoint(np.array([0.0, 0.0, -2.0]), None, 0.0))
    f.run(2.0)
    f.ap.pop_status_texts()
    f.sp = None  # the client disappears
    t_lost = f.t
    f.run(0.4)
    assert f.ap.mode == "OFFBOARD" and f.ap.failsafe is None
    f.run(0.2)
    assert f.ap.mode == "AUTO.LOITER" and f.ap.failsafe
    texts = [t for _, t in f.ap.pop_status_texts()]
    assert any("Failsafe" in t and "offboard" in t for t in texts)
    alt = f.altitude
    f.run(0.8)  # holding
    assert abs(f.altitude - alt) < 0.2 and f.ap.mode == "AUTO.LOITER"
    f.run(1.0, until=lambda f: f.ap.mode == "AUTO.LAND")
    assert f.ap.mode == "AUTO.LAND"
    # COM_OF_LOSS_T after the last setpoint (sent <= 20 ms before t_lost), then COM_FAIL_ACT_T
    assert f.t - t_lost == pytest.approx(0.5 + 1.0, abs=0.03)
    f.run(10.0, until=lambda f: f.ap.landed)
    assert f.ap.landed and f.altitude < 0.01
    f.run(1.5)
    assert not f.ap.armed and f.ap.landed_state == LandedState.ON_GROUND


def test_offboard_loss_hold_action_holds():
    f = Flight(COM_OF_LOSS_T=0.3, COM_OBL_RC_ACT=5, COM_FAIL_ACT_T=0.5)
    _offboard_hover(f, RatesSetpoint(np.zeros(3), AF.hover_thrust))
    f.sp = None
    f.run(3.0)
    assert f.ap.mode == "AUTO.LOITER" and f.ap.armed and f.altitude > 1.0


def test_offboard_loss_disarm_action():
    f = Flight(COM_OF_LOSS_T=0.3, COM_OBL_RC_ACT=7)
    _offboard_hover(f, RatesSetpoint(np.zeros(3), AF.hover_thrust))
    f.sp = None
    f.run(0.5)
    assert not f.ap.armed


def test_takeoff_to_mis_takeoff_alt_then_land_and_disarm():
    f = Flight(MIS_TAKEOFF_ALT=3.0, COM_DISARM_LAND=1.0)
    assert f.ap.arm(f.t) == CommandResult.ACCEPTED
    assert f.ap.takeoff(f.t) == CommandResult.ACCEPTED
    f.run(0.3)
    assert f.ap.landed_state == LandedState.TAKEOFF
    f.run(10.0, until=lambda f: f.ap.mode == "AUTO.LOITER")
    assert f.ap.mode == "AUTO.LOITER"
    f.run(4.0)
    assert f.altitude == pytest.approx(3.0, abs=0.1)
    assert np.linalg.norm(f.plant.position[:2]) < 0.05
    assert f.ap.land(f.t) == CommandResult.ACCEPTED
    f.run(1.0)
    assert f.ap.landed_state == LandedState.LANDING
    assert f.plant.velocity[2] == pytest.approx(0.7, abs=0.1)  # MPC_LAND_SPEED
    f.run(10.0, until=lambda f: not f.ap.armed)
    assert not f.ap.armed and f.altitude < 0.01
    assert f.ap.mode == "AUTO.LOITER"  # back to hold after the autonomous landing
    assert any("Disarmed by landing" in t for _, t in f.ap.pop_status_texts())


def test_param_change_takes_effect():
    def pushed(**params: float) -> float:
        """Hold at 2 m, displaced 1 m in x (velocity zero), after 3 s: distance to the hold."""
        f = Flight()
        f.take_off(2.0)
        f.params.update(params)  # changed in flight, as PARAM_SET does
        f.run(0.2)
        x = f.plant.state
        x[0] += 1.0
        f.plant.set_state(x, f.t)
        f.run(3.0)
        return abs(float(f.plant.position[0]))

    # default MPC_XY_P (0.95 1/s) pulls the vehicle most of the way back in 3 s; with the
    # position gain set to 0 only the velocity loop acts, which holds it where it was pushed
    assert pushed() < 0.3
    assert pushed(MPC_XY_P=0.0) > 0.8


def test_integrators_do_not_wind_up_on_the_ground():
    f = Flight()
    f.sp = RatesSetpoint(np.array([0.5, 0.0, 0.0]), 0.1)  # a roll rate the ground prevents
    f.run(1.3)
    assert f.ap.set_mode(f.t, "OFFBOARD") == CommandResult.ACCEPTED
    assert f.ap.arm(f.t) == CommandResult.ACCEPTED
    f.run(2.0)
    assert f.altitude < 0.01 and f.ap.landed
    assert np.all(f.ap.rate_ctl.integral == 0.0)
    assert abs(f.ap.rate_ctl.output[0]) < 0.1  # P term only: 0.15 * 0.5


def test_offboard_loss_with_no_hold_delay_lands_at_once():
    f = Flight(COM_OF_LOSS_T=0.3, COM_FAIL_ACT_T=0.0)
    _offboard_hover(f, RatesSetpoint(np.zeros(3), AF.hover_thrust))
    f.sp = None
    f.run(0.5)
    assert f.ap.mode == "AUTO.LAND" and f.ap.failsafe


def test_random_command_and_setpoint_storm_never_breaks_the_autopilot():
    """Random arm/disarm/mode/takeoff/land calls and random (often garbage) setpoints while
    flying: no exception, results are CommandResults, rotor thrusts finite and in limits."""
    rng = np.random.default_rng(7)
    f = Flight(COM_OF_LOSS_T=0.2, COM_FAIL_ACT_T=0.3, COM_DISARM_PRFLT=1.0)
    modes = ["POSCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND", "ACRO", ""]

    def junk():
        v = rng.choice([0.0, 1.0, -1.0, math.nan, math.inf, 1e9, 0.5])
        scale = rng.choice([0.1, 1.0, 100.0])
        return rng.normal(size=3) * scale + (v if rng.random() < 0.2 else 0.0)

    armed_steps = airborne_steps = 0
    for _ in range(600):
        r = rng.random()
        if r < 0.05:
            res = f.ap.arm(f.t, force=bool(rng.random() < 0.3))
        elif r < 0.08:
            res = f.ap.disarm(f.t, force=bool(rng.random() < 0.2))
        elif r < 0.15:
            res = f.ap.set_mode(f.t, str(rng.choice(modes)))
        elif r < 0.18:
            res = f.ap.takeoff(f.t, float(rng.choice([math.nan, 1.0, 3.0, -2.0])))
        elif r < 0.2:
            res = f.ap.land(f.t)
        else:
            res = CommandResult.ACCEPTED
            kind = rng.integers(4)
            sp = [RatesSetpoint(junk(), float(rng.uniform(-0.2, 1.2))),
                  AttitudeSetpoint(np.append(junk(), 1.0), float(rng.uniform(0, 1))),
                  ActuatorSetpoint(np.append(junk() * 0.01, rng.uniform(0, 1))),
                  PositionSetpoint(junk(), None, float(rng.normal()))][kind]
            f.ap.offboard_setpoint(f.t, sp)
        assert isinstance(res, CommandResult)
        cmd = f.ap.update(f.t, f.state())
        assert np.all(np.isfinite(cmd.rotor_thrust)) and np.isfinite(cmd.thrust)
        assert np.all(cmd.rotor_thrust >= AF.rotor_min_thrust - 1e-9)
        assert np.all(cmd.rotor_thrust <= AF.rotor_max_thrust + 1e-9)
        f.plant.step(f.t, DT, rotor_thrust=cmd.rotor_thrust)
        f.t += DT
        assert f.ap.mode in ("POSCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND")
        armed_steps += f.ap.armed
        airborne_steps += not f.ap.landed
    assert armed_steps > 100 and airborne_steps > 50  # the storm did fly
    assert f.ap.stats["rejected"] > 0 and f.ap.stats["setpoints"] > 0
    assert all(isinstance(s, int) and isinstance(t, str) for s, t in f.ap.pop_status_texts())
