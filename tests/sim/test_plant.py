import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from offboard.airframe import load_airframe
from offboard.allocation import ROTOR_POSITIONS, ROTOR_SPIN
from offboard.config import ConfigError
from offboard.rotation import dcm_from_quat, euler_from_quat, quat_from_euler
from sim.environment import (
    Environment,
    NoiseSpec,
    load_environment,
    paper_sigma_theta,
    paper_sigma_x,
)
from sim.plant import Plant

HW = load_airframe("paper_hw")
SIM = load_airframe("paper_sim")
IDEAL = Environment()  # calm, wrench input, no ground


def test_euler_quaternion_round_trip_and_rotation_matches_paper_R():
    phi, th, psi = 0.3, -0.4, 2.5
    q = quat_from_euler((phi, th, psi))
    assert np.allclose(euler_from_quat(q), [phi, th, psi])
    c, s = math.cos, math.sin
    # R as printed in Section 2 (ZYX, body -> world)
    R = np.array([
        [c(th) * c(psi), s(phi) * s(th) * c(psi) - c(th) * s(psi),
         c(phi) * s(th) * c(psi) + s(phi) * s(psi)],
        [c(th) * s(psi), s(phi) * s(th) * s(psi) + c(phi) * c(psi),
         c(phi) * s(th) * s(psi) - s(phi) * c(psi)],
        [-s(th), s(phi) * c(th), c(phi) * c(th)],
    ])
    # the paper's R has a typo in R12 (c theta instead of c phi); compare the rest exactly
    Rq = dcm_from_quat(q)
    mask = np.ones((3, 3), bool)
    mask[0, 1] = False
    assert np.allclose(Rq[mask], R[mask])
    assert Rq[0, 1] == pytest.approx(s(phi) * s(th) * c(psi) - c(phi) * s(psi))


def test_hover_equilibrium_holds():
    p = Plant(HW, IDEAL, position=(1.0, -2.0, -5.0), euler=(0, 0, 0.7))
    for k in range(2500):  # 10 s
        p.step(k * 0.004, 0.004, thrust=HW.mass * HW.g, torque=(0, 0, 0))
    assert np.allclose(p.position, [1.0, -2.0, -5.0], atol=1e-9)
    assert np.allclose(p.euler, [0, 0, 0.7], atol=1e-9)
    assert p.t == pytest.approx(10.0)


def _energy_run(thrust, n=3000, dt=0.004):
    p = Plant(SIM, IDEAL, position=(0, 0, -10), velocity=(1.0, -0.5, 0.2),
              euler=(0.2, -0.1, 0.5), body_rates=(3.0, -2.0, 1.5))
    e0 = p.energy()
    work = 0.0
    for k in range(n):
        # power of the thrust along -z body: T (-R e3) . v, trapezoid over the step
        pw0 = thrust * (-p.rotation[:, 2] @ p.velocity)
        p.step(k * dt, dt, thrust=thrust, torque=(0, 0, 0))
        pw1 = thrust * (-p.rotation[:, 2] @ p.velocity)
        work += 0.5 * (pw0 + pw1) * dt
    return p, e0, work


def test_energy_is_conserved_with_no_input_and_no_drag():
    p, e0, _ = _energy_run(0.0)
    assert abs(p.energy() - e0) < 1e-8 * max(1.0, abs(e0))
    # the free body tumbled (torque-free precession), it did not sit still
    assert np.linalg.norm(p.body_rates - [3.0, -2.0, 1.5]) > 0.1


def test_energy_changes_by_exactly_the_work_of_a_body_thrust():
    T = SIM.mass * SIM.g  # gravity-compensating magnitude, along the tumbling body axis
    p, e0, work = _energy_run(T)
    assert abs(work) > 1.0  # the thrust did real work
    assert p.energy() - e0 == pytest.approx(work, rel=1e-4, abs=1e-4)


def test_torque_about_x_gives_I_inverse_angular_acceleration():
    p = Plant(HW, IDEAL, position=(0, 0, -5))
    tau = 0.02
    p.step(0.0, 0.01, thrust=HW.mass * HW.g, torque=(tau, 0, 0))
    assert p.body_rates[0] == pytest.approx(tau / HW.inertia[0] * 0.01, rel=1e-9)
    assert abs(p.body_rates[1]) < 1e-12 and abs(p.body_rates[2]) < 1e-12
    assert p.euler[0] == pytest.approx(0.5 * tau / HW.inertia[0] * 0.01**2, rel=1e-6)


def test_gyroscopic_coupling_matches_euler_equation():
    p = Plant(HW, IDEAL, position=(0, 0, -5), body_rates=(1.0, 2.0, 0.0))
    x = p.state
    dx = p.derivative(0.0, x, [HW.mass * HW.g, 0, 0, 0])
    I = HW.inertia
    w = np.array([1.0, 2.0, 0.0])
    assert np.allclose(dx[10:13], -np.cross(w, I * w) / I)


def test_ground_contact_holds_and_releases():
    env = Environment(ground_contact=True)  # SIM has no drag: exact free-flight check
    p = Plant(SIM, env, position=(0, 0, 0))
    assert p.on_ground
    for k in range(500):  # 2 s at half the hover thrust, with a torque trying to tip it
        p.step(k * 0.004, 0.004, thrust=0.5 * SIM.mass * SIM.g, torque=(0.05, 0, 0))
        assert p.position[2] <= 0.0
    assert p.on_ground and np.allclose(p.position, 0) and np.allclose(p.euler, 0)
    # lift off with more than its weight
    for k in range(250):
        p.step(2 + k * 0.004, 0.004, thrust=1.2 * SIM.mass * SIM.g, torque=(0, 0, 0))
    assert not p.on_ground
    assert p.position[2] == pytest.approx(-0.5 * 0.2 * SIM.g * 1.0**2, rel=1e-6)
    # cut the thrust: it falls back and never goes through the floor
    for k in range(1000):
        p.step(3 + k * 0.004, 0.004, thrust=0.0, torque=(0, 0, 0))
        assert p.position[2] <= 0.0
    assert p.on_ground and np.allclose(p.velocity, 0)


def test_ground_start_below_floor_is_rejected():
    with pytest.raises(ValueError, match="below the ground"):
        Plant(HW, Environment(ground_contact=True), position=(0, 0, 0.5))


def test_rotor_lag_step_response_has_the_airframe_time_constant():
    env = Environment(rotor_level=True, motor_lag=True)
    p = Plant(HW, env, position=(0, 0, -5))
    f0 = p.rotor_thrust[0]
    f1 = f0 + 1.0
    cmd = np.full(4, f1)
    tau = HW.motor_time_constant
    t = 0.0
    while t < tau - 1e-12:
        p.step(t, 0.001, rotor_thrust=cmd)
        t += 0.001
    # after one time constant a first-order lag has covered 1 - 1/e of the step
    frac = (p.rotor_thrust - f0) / (f1 - f0)
    assert np.allclose(frac, 1 - math.exp(-1), atol=2e-4)


def test_rotor_level_thrust_limits_and_geometry():
    env = Environment(rotor_level=True, motor_lag=False)
    p = Plant(HW, env, position=(0, 0, -5))
    p.step(0.0, 0.001, rotor_thrust=[100.0, -3.0, 1.0, 2.0])
    assert np.allclose(p.rotor_thrust, [HW.rotor_max_thrust, 0.0, 1.0, 2.0])
    # the applied wrench is the physics of the rotor layout: r x F and the spin reaction
    f = p.rotor_thrust
    d, c = HW.arm_length, HW.yaw_coefficient
    xy = ROTOR_POSITIONS * d
    torque = np.array([np.sum(-xy[:, 1] * f), np.sum(xy[:, 0] * f), np.sum(c * ROTOR_SPIN * f)])
    T, tau = p.applied_wrench()
    assert T == pytest.approx(f.sum()) and np.allclose(tau, torque)


def test_wrench_through_rotors_matches_the_direct_wrench_inside_limits():
    direct = Plant(HW, IDEAL, position=(0, 0, -5))
    rotors = Plant(HW, Environment(rotor_level=True, motor_lag=False), position=(0, 0, -5))
    for k in range(100):
        u = (HW.mass * HW.g * 1.05, (0.01, -0.02, 0.005))
        direct.step(k * 0.004, 0.004, thrust=u[0], torque=u[1])
        rotors.step(k * 0.004, 0.004, thrust=u[0], torque=u[1])
    assert np.allclose(direct.state[:13], rotors.state[:13], atol=1e-9)


def test_section5_disturbances_enter_as_specified():
    env = Environment(sigma_x=paper_sigma_x(), sigma_theta=paper_sigma_theta())
    p = Plant(SIM, env, position=(0, 0, -5), euler=(0.3, 0.2, 0.1), body_rates=(0.5, -0.4, 0.3))
    x = p.state
    t = 0.7
    T = 9.0
    dx = p.derivative(t, x, [T, 0, 0, 0])
    dx0 = Plant(SIM, IDEAL).derivative(t, x, [T, 0, 0, 0])
    # sigma_X: an acceleration on every axis
    assert np.allclose(dx[3:6] - dx0[3:6], -3 * math.sin(2 * t))
    # sigma_Theta: an Euler-angle acceleration. Theta'' = d/dt(Psi w) = Psi' w + Psi w', so
    # check it numerically: differentiate Theta' = Psi(Theta) w along the flow.
    def theta_dot(xx):
        phi, th, _ = euler_from_quat(xx[6:10])
        Psi = np.array([[1, math.sin(phi) * math.tan(th), math.cos(phi) * math.tan(th)],
                        [0, math.cos(phi), -math.sin(phi)],
                        [0, math.sin(phi) / math.cos(th), math.cos(phi) / math.cos(th)]])
        return Psi @ xx[10:13]
    h = 1e-6
    acc = (theta_dot(x + h * dx) - theta_dot(x - h * dx)) / (2 * h)
    acc0 = (theta_dot(x + h * dx0) - theta_dot(x - h * dx0)) / (2 * h)
    assert np.allclose(acc - acc0, math.cos(t), atol=1e-5)


def test_perturbation_is_added_to_the_euler_input_jacobian():
    D = np.array([40.0, -30.0, 20.0])
    env = Environment(perturbation=D)
    x = Plant(SIM, IDEAL, euler=(0.3, -0.2, 0.4), body_rates=(0.0, 0.0, 0.0)).state
    tau = np.array([0.01, -0.02, 0.03])
    dw = Plant(SIM, env).derivative(0, x, [0, *tau])[10:13]
    dw0 = Plant(SIM, IDEAL).derivative(0, x, [0, *tau])[10:13]
    # at zero body rates Theta'' = Psi w', so Psi (w' - w'_0) must equal D tau exactly
    phi, th, _ = 0.3, -0.2, 0.4
    Psi = np.array([[1, math.sin(phi) * math.tan(th), math.cos(phi) * math.tan(th)],
                    [0, math.cos(phi), -math.sin(phi)],
                    [0, math.sin(phi) / math.cos(th), math.cos(phi) / math.cos(th)]])
    assert np.allclose(Psi @ dw0, Psi @ (tau / SIM.inertia))
    assert np.allclose(Psi @ (dw - dw0), D * tau)


def test_drag_opposes_the_air_relative_velocity():
    env = Environment().with_wind(4.0, gusts=False, direction_deg=270.0)  # from the west
    p = Plant(HW, env, position=(0, 0, -5))
    dx = p.derivative(0, p.state, [HW.mass * HW.g, 0, 0, 0])
    # the air moves east (+y) at 4 m/s past a vehicle at rest: drag pushes it east
    lin, quad = HW.drag_linear[1], HW.drag_quadratic[1]
    assert dx[4] == pytest.approx((lin * 4 + quad * 16) / HW.mass)
    assert abs(dx[3]) < 1e-12 and abs(dx[5]) < 1e-12


def test_derivative_works_with_a_stiff_solver_and_agrees_with_step():
    env = Environment(sigma_x=paper_sigma_x(), sigma_theta=paper_sigma_theta())
    p = Plant(SIM, env, position=(1, 1, 1), velocity=(0.2, -0.1, 0.1))
    x0 = p.state
    u = [SIM.mass * SIM.g, 0.001, 0.0, 0.0]
    sol = solve_ivp(lambda t, x: p.derivative(t, x, u), (0, 1.0), x0, method="Radau",
                    rtol=1e-9, atol=1e-11)
    for k in range(250):
        p.step(k * 0.004, 0.004, thrust=u[0], torque=u[1:])
    assert np.allclose(sol.y[:13, -1], p.state[:13], atol=1e-6)


def test_measurement_noise_is_seeded_and_has_the_configured_std():
    env = Environment(noise=NoiseSpec(position=0.1, euler=0.01, velocity=0.2, body_rates=0.05))
    a = Plant(HW, env, rng_seed=3, position=(0, 0, -5))
    b = Plant(HW, env, rng_seed=3, position=(0, 0, -5))
    ma = np.array([a.measurement().position for _ in range(4000)])
    mb = np.array([b.measurement().position for _ in range(4000)])
    assert np.array_equal(ma, mb)
    assert np.std(ma[:, 2]) == pytest.approx(0.1, rel=0.05)
    assert np.mean(ma[:, 2]) == pytest.approx(-5.0, abs=0.01)
    m = a.measurement(t=1.5)
    assert m.t == 1.5 and m.velocity is not None and m.body_rates is not None


def test_environment_files_load_and_bad_keys_fail_in_one_line(tmp_path):
    assert load_environment("paper_sim").sigma_x(0.25)[0] == pytest.approx(-3 * math.sin(0.5))
    w = load_environment("windy")
    assert w.wind.mean_speed == 3.2 and w.wind.gusts and w.rotor_level
    assert load_environment("default", wind=5.0, seed=9).wind.seed == 9
    with pytest.raises(ConfigError, match="--wind: expected"):
        load_environment("default", wind=-2.0)
    bad = tmp_path / "bad.yaml"
    bad.write_text("wind: {mean_speed: -1}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: wind.mean_speed: expected a number >= 0"):
        load_environment(bad)
    bad.write_text("disturbances: {kind: gale}\n")
    with pytest.raises(ConfigError, match=r"disturbances.kind: expected one of"):
        load_environment(bad)
    bad.write_text("noise: {positon: 0.1}\n")
    with pytest.raises(ConfigError, match=r"noise.positon: unknown key"):
        load_environment(bad)
    bad.write_text("perturbation: [1, 2]\n")
    with pytest.raises(ConfigError, match=r"perturbation: expected a list of 3"):
        load_environment(bad)


def test_callable_disturbance_built_in_code():
    env = Environment(sigma_x=lambda t: [t, 0.0, 0.0])
    p = Plant(SIM, env, position=(0, 0, -5))
    p.step(0.0, 1.0, thrust=SIM.mass * SIM.g, torque=(0, 0, 0))
    assert p.velocity[0] == pytest.approx(0.5, rel=1e-9)  # integral of t over 1 s
    assert p.position[0] == pytest.approx(1 / 6, rel=1e-9)


def test_plant_agrees_with_the_controllers_independent_euler_model():
    """sim/plant.py (quaternion, Euler's equation) and offboard/model.py (the paper's (2) in
    Euler angles) are separate implementations: they must give the same accelerations."""
    from offboard import model

    rng = np.random.default_rng(0)
    for _ in range(20):
        eul = rng.uniform([-0.6, -0.6, -3.0], [0.6, 0.6, 3.0])
        w = rng.uniform(-2, 2, 3)
        u1 = rng.uniform(5, 20)
        tau = rng.uniform(-0.1, 0.1, 3)
        p = Plant(SIM, IDEAL, euler=eul, body_rates=w)
        x = p.state
        dx = p.derivative(0.0, x, [u1, *tau])
        assert np.allclose(dx[3:6], model.translational_accel(eul, u1, SIM.mass, SIM.g))
        # Theta'' along the plant's flow, by central differences of Theta' = Psi w
        def theta_dot(xx):
            e = euler_from_quat(xx[6:10] / np.linalg.norm(xx[6:10]))
            return model.euler_rates_from_body_rates(e, xx[10:13])
        h = 1e-6
        acc = (theta_dot(x + h * dx) - theta_dot(x - h * dx)) / (2 * h)
        er = model.euler_rates_from_body_rates(eul, w)
        expect = model.rotational_accel(eul, er, tau, SIM.inertia)
        assert np.allclose(acc, expect, rtol=1e-5, atol=1e-5)


def test_ideal_rotors_in_derivative_use_the_command():
    env = Environment(rotor_level=True, motor_lag=False)
    p = Plant(HW, env, position=(0, 0, -5))
    x = p.state
    x[13:17] = 0.0  # a stale rotor state must not matter without lag
    dx = p.derivative(0.0, x, [HW.mass * HW.g, 0, 0, 0])
    assert abs(dx[5]) < 1e-9  # hover thrust from the command
