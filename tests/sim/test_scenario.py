"""offboard.simulate.Scenario: each knob changes the flight in the way its docstring says.

Short offline flights (0.04-2 s of hold_circle_hold_smooth) against sim/plant.py; every test
compares a scenario with the nominal flight of the same seed, so a knob that silently does
nothing fails."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.control import build_controller
from offboard.simulate import Scenario, simulate
from sim.environment import load_environment

MISSION = "hold_circle_hold_smooth"
HW = load_airframe("paper_hw")
CONTROLLERS = ("ehgo-rls-di", "ehgo-fl", "dob-csmc", "pid")


def fly(controller="ehgo-fl", t_end=0.04, env=None, **kw):
    scenario = Scenario(**kw) if kw else None
    return simulate(controller, MISSION, t_end=t_end, seed=3, env=env, scenario=scenario)


def test_heading_and_position_error_show_in_the_first_sample():
    r = fly(heading_error_deg=90.0, position_error_m=(1.0, -2.0, 0.5))
    a = r.arrays
    assert a["psi"][0] - a["psir"][0] == pytest.approx(math.pi / 2, abs=1e-9)
    assert a["x"][0] - a["xr"][0] == pytest.approx(1.0, abs=1e-9)
    assert a["y"][0] - a["yr"][0] == pytest.approx(-2.0, abs=1e-9)
    assert a["z"][0] - a["zr"][0] == pytest.approx(0.5, abs=1e-9)
    # a bare number is a north offset
    b = fly(position_error_m=0.7).arrays
    assert (b["x"][0] - b["xr"][0], b["y"][0] - b["yr"][0]) == pytest.approx((0.7, 0.0))


def test_delay_shifts_the_response_by_whole_periods():
    def first_tilt(res):  # first sample at which the vehicle has pitched
        return int(np.argmax(np.abs(res.arrays["theta_true"]) > 1e-12))

    k0 = first_tilt(fly(position_error_m=1.0))
    for d in (2, 5):
        kd = first_tilt(fly(position_error_m=1.0, delay_periods=d))
        assert kd - k0 == d
    # the controller itself is not delayed: its first command is the same
    a, b = fly(position_error_m=1.0), fly(position_error_m=1.0, delay_periods=5)
    assert b.arrays["tau_y"][0] == pytest.approx(a.arrays["tau_y"][0])


def test_plant_jacobian_error_scales_the_vehicles_response_to_the_same_torque():
    a = fly(position_error_m=(0.0, 1.0, 0.0))
    b = fly(position_error_m=(0.0, 1.0, 0.0), jacobian_error=0.5)
    assert b.arrays["tau_x"][0] == pytest.approx(a.arrays["tau_x"][0])  # same command
    # roll after one period from rest: proportional to the torque effectiveness
    assert b.arrays["phi_true"][1] / a.arrays["phi_true"][1] == pytest.approx(1.5, rel=1e-3)
    # the controller placement leaves the plant nominal
    c = fly(position_error_m=(0.0, 1.0, 0.0), jacobian_error=0.5, jacobian_placement="controller")
    ratio = c.arrays["phi_true"][1] / c.arrays["tau_x"][0]
    assert ratio == pytest.approx(a.arrays["phi_true"][1] / a.arrays["tau_x"][0], rel=1e-3)


@pytest.mark.parametrize("name", ["ehgo-fl", "dob-csmc", "pid"])
def test_controller_jacobian_error_scales_the_controllers_torque(name):
    kw = {"controller": name, "position_error_m": (0.0, 1.0, 0.0)}
    a = fly(**kw)
    b = fly(jacobian_error=1.0, jacobian_placement="controller", **kw)
    # believing each N m acts twice as strongly, it commands half the torque
    assert a.arrays["tau_x"][0] != 0.0
    assert b.arrays["tau_x"][0] / a.arrays["tau_x"][0] == pytest.approx(0.5, rel=0.02)


def test_controller_jacobian_error_scales_rls_di_p0_and_not_the_plant():
    nominal = build_controller("ehgo-rls-di", HW, None, 0.004)
    sc = Scenario(jacobian_error=-0.4, jacobian_placement="controller")
    c = sc.build_controller("ehgo-rls-di", HW, None, 0.004)
    np.testing.assert_allclose(c.P, np.asarray(nominal.P) * 0.6)
    env = sc.environment(load_environment("default"), HW)
    assert env.perturbation == (0.0, 0.0, 0.0)
    both = Scenario(jacobian_error=-0.4, jacobian_placement="both")
    env = both.environment(load_environment("default"), HW)
    np.testing.assert_allclose(env.perturbation, -0.4 / HW.inertia)


def test_observer_jacobian_is_a_separate_choice():
    sc = Scenario(jacobian_error=0.5, jacobian_placement="plant", jacobian_observer=True)
    c = sc.build_controller("ehgo-fl", HW, None, 0.004)
    np.testing.assert_allclose(c.obs.inertia, HW.inertia / 1.5)
    np.testing.assert_allclose(c.inertia, HW.inertia)  # the inverted B_d stays nominal


@pytest.mark.parametrize("name", CONTROLLERS)
def test_mass_error_scales_the_hover_thrust_the_controller_commands(name):
    a = fly(controller=name)
    b = fly(controller=name, mass_error=0.2)
    assert b.arrays["thrust"][0] / a.arrays["thrust"][0] == pytest.approx(1.2, rel=0.02)


def test_inertia_error_scales_the_fl_torque():
    kw = {"position_error_m": (0.0, 1.0, 0.0)}
    a, b = fly(**kw), fly(inertia_error=-0.3, **kw)
    assert b.arrays["tau_x"][0] / a.arrays["tau_x"][0] == pytest.approx(0.7, rel=1e-6)


def test_wind_sets_the_mean_wind_the_vehicle_meets():
    r = fly(t_end=2.0, wind=6.0, gusts=False, wind_direction_deg=270.0)
    w = np.stack([r.arrays["wind_x"], r.arrays["wind_y"], r.arrays["wind_z"]], axis=1)
    # from the west: blowing towards the east (+y NED) at 6 m/s
    np.testing.assert_allclose(w.mean(axis=0), [0.0, 6.0, 0.0], atol=1e-9)
    g = fly(t_end=2.0, wind=6.0, gusts=True)
    speed = np.linalg.norm(np.stack([g.arrays[k] for k in ("wind_x", "wind_y", "wind_z")]),
                           axis=0)
    assert speed.std() > 0.05  # Dryden gusts on


def test_motor_time_constant_slows_the_vehicles_response():
    def pitch_at(res, t):
        return abs(float(np.interp(t, res.arrays["t"], res.arrays["theta_true"])))

    fast = fly(t_end=0.1, position_error_m=1.0, motor_time_constant=0.005)
    slow = fly(t_end=0.1, position_error_m=1.0, motor_time_constant=0.1)
    assert "rotor-level" in slow.environment
    assert pitch_at(slow, 0.05) < 0.5 * pitch_at(fast, 0.05)


def test_noise_scale_scales_the_measurement_noise():
    windy = load_environment("windy")
    a = fly(env=windy, noise_scale=1.0)
    b = fly(env=windy, noise_scale=2.5)
    ea = a.arrays["x"][0] - a.arrays["x_true"][0]
    eb = b.arrays["x"][0] - b.arrays["x_true"][0]
    assert ea != 0.0
    assert eb / ea == pytest.approx(2.5, rel=1e-9)
    z = fly(env=windy, noise_scale=0.0)
    assert z.arrays["x"][0] == z.arrays["x_true"][0]


def test_bad_scenarios_are_refused_with_the_key():
    with pytest.raises(ValueError, match="jacobian_placement"):
        Scenario(jacobian_placement="observer")
    with pytest.raises(ValueError, match="delay_periods"):
        Scenario(delay_periods=1.5)
    with pytest.raises(ValueError, match="no sensor noise"):
        fly(noise_scale=2.0)  # the default environment has ideal sensors
    ctrl = build_controller("ehgo-fl", HW, None, 0.004)
    with pytest.raises(ValueError, match="by name"):
        simulate(ctrl, MISSION, t_end=0.04, scenario=Scenario(mass_error=0.1))


def test_scenario_is_recorded_in_the_result():
    r = fly(mass_error=-0.1, delay_periods=1)
    assert r.meta["scenario"]["mass_error"] == -0.1
    assert r.meta["scenario"]["delay_periods"] == 1
