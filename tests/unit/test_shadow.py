"""Shadow mode (offboard.app.shadow): a controller that is never flown must be fed what the vehicle
applied, or its observer books the difference as disturbance and winds up.

Offline and exact: sim.plant flown by EHGO-RLS-DI (px4_sih airframe and gains) holding a point
0.3 m north and 0.3 m above the shadow's reference (a flying controller the shadow disagrees
with, as PX4 sits off the reference in wind); two shadows EHGO-RLS-DI on the same measurement
and the true reference, one fed the plant's input (applied=), one its own command (flying
assumption)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.allocation import Mixer
from offboard.app.output import RatesOutput
from offboard.app.shadow import Applied, AppliedSource, Px4Outputs, Shadow
from offboard.control import build_controller
from offboard.types import Measurement, Reference
from sim.environment import load_environment
from sim.plant import Plant

DT = 0.004
OFFSET = np.array([0.3, 0.0, -0.3])  # m, where the flying controller holds, from the reference


def _fly(seconds: float = 20.0):
    af = load_airframe("px4_sih")
    home = np.array([0.0, 0.0, -5.0])
    ref = Reference(home.copy(), yaw=0.0)
    ref_fly = Reference(home + OFFSET, yaw=0.0)
    plant = Plant(af, load_environment("default"), rng_seed=0, position=home + OFFSET,
                  euler=(0.0, 0.0, 0.0))
    flying = build_controller("ehgo-rls-di", af, "px4_sih", dt=DT)
    applied = {}
    fed = Shadow(build_controller("ehgo-rls-di", af, "px4_sih", dt=DT), RatesOutput(af),
                 lambda meas: applied["now"])
    own = Shadow(build_controller("ehgo-rls-di", af, "px4_sih", dt=DT), RatesOutput(af),
                 lambda meas: None)
    # without motor outputs: PX4's thrust setpoint and the torque the gyro shows
    target = Px4Outputs(af)
    gyro = Shadow(build_controller("ehgo-rls-di", af, "px4_sih", dt=DT), RatesOutput(af),
                  target)
    meas = plant.measurement(0.0)
    flying.reset(meas, ref_fly)
    fed.reset(meas, ref)
    own.reset(meas, ref)
    gyro.reset(meas, ref)
    rows_fed, rows_own, rows_gyro, u_fly = [], [], [], []
    for k in range(int(seconds / DT)):
        t = k * DT
        meas = plant.measurement(t)
        cmd = flying.update(meas, ref_fly)
        tau = tuple(float(v) for v in cmd.torque)
        applied["now"] = Applied(cmd.thrust, tau, AppliedSource.MOTORS, cmd.thrust, tau)
        rows_fed.append(fed.step(meas, ref))
        rows_own.append(own.step(meas, ref))
        target.on_attitude_target({"q": [1.0, 0.0, 0.0, 0.0], "body_roll_rate": 0.0,
                                   "body_pitch_rate": 0.0, "body_yaw_rate": 0.0,
                                   "thrust": cmd.thrust / (4 * af.rotor_max_thrust)})
        rows_gyro.append(gyro.step(meas, ref))
        u_fly.append(cmd.thrust)
        plant.step(t, DT, thrust=cmd.thrust, torque=cmd.torque, max_substep=0.001)
    return af, np.array(rows_fed), np.array(rows_own), np.array(u_fly), np.array(rows_gyro)


def test_shadow_fed_applied_input_does_not_wind_up():
    af, fed, own, u_fly, gyro = _fly()
    cols = Shadow(None, None, None).columns
    th, sz = cols.index("sh_thrust"), cols.index("sh_sigma_z")
    hover = af.mass * af.g
    late = slice(-int(5.0 / DT), None)  # the last 5 s: long settled
    # fed the applied input, the shadow's thrust is its own feedback on the offset it sees
    # (0.3 m too high and 0.3 m too far north, k1 = 8): m |(-2.4, 0, g - 2.4)| = 7.79 N against
    # the vehicle's 9.81, steady (measured 7.789 +- 0.000)
    want = af.mass * math.hypot(af.g - 8 * 0.3, 8 * 0.3)
    assert abs(np.mean(fed[late, th]) - want) < 0.05 * want, np.mean(fed[late, th])
    assert np.ptp(fed[late, th]) < 0.05 * hover
    assert abs(np.mean(fed[late, sz])) < 0.2  # no disturbance in calm air, m/s^2
    # fed its own command, the same shadow books its disagreement as disturbance and adds it
    # again every observer time constant, until its limits stop it (measured at 20 s: thrust
    # 2.83 N = the min-lift floor, sigma_z -6.98 m/s^2, pitch torque 1.962 N m = the rotors'
    # whole authority at hover, theta_v 0.785 rad = max_tilt); fed: 7.79 N, 0.483 N m, 0.313 rad
    ty, tv = cols.index("sh_tau_y"), cols.index("sh_theta_v")
    assert np.mean(own[late, th]) < 0.5 * hover
    assert np.mean(own[late, sz]) < -5.0
    assert np.mean(own[late, ty]) > 0.99 * 1.962 > 2 * np.mean(fed[late, ty])
    assert np.mean(own[late, tv]) > 0.78 > 2 * np.mean(fed[late, tv])
    # the fallback without motor outputs (thrust setpoint, gyro torque) does not wind up either:
    # same thrust and attitude setpoint as fed the motors (measured 7.789 N, 0.313 rad)
    src = cols.index("px4_src")
    assert np.all(gyro[1:, src] == AppliedSource.SETPOINT)
    assert abs(np.mean(gyro[late, th]) - want) < 0.05 * want, np.mean(gyro[late, th])
    assert abs(np.mean(gyro[late, tv]) - np.mean(fed[late, tv])) < 0.02


def test_px4_outputs_motors_through_the_mixer():
    """SERVO_OUTPUT_RAW as PX4 SITL sends it in a hover (measured, 2026-12-20: 1515, 1476, 1467,
    1521 us) -> the wrench through the px4_sih mixer; disarmed (900 us) -> zero thrust."""
    af = load_airframe("px4_sih")
    src = Px4Outputs(af)
    src.on_servo_output_raw({"port": 0, **{f"servo{i}_raw": v for i, v in
                                          enumerate((1515, 1476, 1467, 1521), start=1)}})
    src.on_attitude_target({"q": [1.0, 0.0, 0.0, 0.0], "body_roll_rate": 0.1,
                            "body_pitch_rate": 0.0, "body_yaw_rate": 0.0, "thrust": 0.4938})
    meas = Measurement(1.0, np.zeros(3), np.zeros(3), body_rates=np.zeros(3))
    a = src(meas)
    assert a.source is AppliedSource.MOTORS
    u = np.array([0.515, 0.476, 0.467, 0.521])
    thrust, tau = Mixer(af).rotors_to_wrench(u * af.rotor_max_thrust)
    assert math.isclose(a.thrust, 5.0 * u.sum()) and math.isclose(a.thrust, thrust)
    assert np.allclose(a.torque, tau)
    # PX4's allocator gave roll torque for the front-left / rear-left pair: -u0 + u1 + u2 - u3
    assert math.isclose(a.torque[0], 0.2 * 5.0 * (-0.515 + 0.476 + 0.467 - 0.521))
    assert math.isclose(a.thrust_sp, 0.4938 * 20.0)
    src.on_servo_output_raw({"port": 0, **{f"servo{i}_raw": 900 for i in range(1, 5)}})
    assert src(meas).thrust == 0.0
    src.motors = None  # no motor outputs: ATTITUDE_TARGET's thrust, torque from the gyro
    src(Measurement(1.1, np.zeros(3), np.zeros(3), body_rates=np.zeros(3)))
    b = src(Measurement(1.11, np.zeros(3), np.zeros(3), body_rates=np.array([0.1, 0, 0])))
    assert b.source is AppliedSource.SETPOINT
    assert math.isclose(b.torque[0], 0.025 * 0.1 / 0.01, rel_tol=1e-6)
    assert math.isnan(b.motor_thrust)
    src.target = None
    assert src(meas) is None  # nothing from PX4: the shadow feeds its own command


def test_bundled_vehicle_servo_output_raw_as_px4_sitl():
    """sim/streams.py: motor commands as PX4 SITL's pwm_out_sim sends them (1000 + 1000 u us,
    900 disarmed and on outputs 5-16), read back by Px4Outputs to the same wrench."""
    from sim import streams

    snap = streams.Snapshot(
        t=1.0, position=np.zeros(3), velocity=np.zeros(3), quaternion=np.array([1.0, 0, 0, 0]),
        euler=np.zeros(3), body_rates=np.zeros(3), accel=np.zeros(3), armed=True,
        mode="OFFBOARD", landed_state=2, system_status=4,
        motors=np.array([0.515, 0.476, 0.467, 0.521]))
    m = streams.b_servo_output_raw(snap)
    assert (m.servo1_raw, m.servo2_raw, m.servo3_raw, m.servo4_raw) == (1515, 1476, 1467, 1521)
    assert m.servo5_raw == m.servo16_raw == 900 and m.port == 0
    src = Px4Outputs(load_airframe("px4_sih"))
    src.on_servo_output_raw(m.to_dict())
    assert src.motors.value == pytest.approx((0.515, 0.476, 0.467, 0.521))
    disarmed = streams.b_servo_output_raw(dataclasses.replace(snap, motors=None))
    assert disarmed.servo1_raw == 900


class _Params:
    """An autopilot's parameter table as MavsdkLink.get_params answers it (a name it does not
    have is left out); records every name asked for."""

    def __init__(self, values: dict[str, float]) -> None:
        self.values, self.asked = values, []

    async def get_params(self, names, timeout: float = 3.0, int_only: bool = False):
        assert int_only  # PX4's PWM_MAIN_* are INT32: a float try would double a timeout
        self.asked += list(names)
        return {n: self.values[n] for n in names if n in self.values}


def test_motor_outputs_reads_what_it_needs_and_probes_missing_families_once():
    """A name the autopilot lacks costs MAVSDK's 3 s timeout (PX4 <= v1.16 is silent), so a
    missing family is probed by its first name only; present, reading stops at motor 4."""
    import asyncio

    from offboard.app.shadow import motor_outputs

    # PX4 SITL: functions on 1-4 in PX4's order, no MIN / MAX (pwm_out_sim)
    px4 = _Params({f"PWM_MAIN_FUNC{c}": 100 + c for c in range(1, 9)})
    ch, rng, _ = asyncio.run(motor_outputs(px4))
    assert ch == (1, 2, 3, 4) and rng == ((1000.0, 2000.0),) * 4
    assert px4.asked == [*(f"PWM_MAIN_FUNC{c}" for c in range(1, 5)), "PWM_MAIN_MIN1"]
    # motors on outputs 3, 5, 2, 6 with their own PWM ranges: all read, nothing past them
    funcs = {1: 0, 2: 103, 3: 101, 4: 0, 5: 102, 6: 104, 7: 0, 8: 0}
    vals = {f"PWM_MAIN_FUNC{c}": f for c, f in funcs.items()}
    vals |= {f"PWM_MAIN_MIN{c}": 1100.0 + c for c in range(1, 9)}
    vals |= {f"PWM_MAIN_MAX{c}": 1900.0 + c for c in range(1, 9)}
    hw = _Params(vals)
    ch, rng, note = asyncio.run(motor_outputs(hw))
    assert ch == (3, 5, 2, 6) and rng == tuple((1100.0 + c, 1900.0 + c) for c in ch), note
    assert "PWM_MAIN_FUNC7" not in hw.asked and len(hw.asked) == 6 + 8
    # the bundled vehicle: neither family, two probes (two timeouts, was 16 names x 2 types)
    none = _Params({})
    assert asyncio.run(motor_outputs(none))[0] == (1, 2, 3, 4)
    assert none.asked == ["PWM_MAIN_FUNC1", "PWM_MAIN_MIN1"]
