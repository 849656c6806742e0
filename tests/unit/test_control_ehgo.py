"""EHGO (3)/(26): convergence to a known signal's states and disturbance, all variants, and
the discrete update() being the forward-Euler step of the continuous derivative()."""

import dataclasses
import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.control import build_controller, load_gains
from offboard.control.ehgo import Ehgo
from offboard.control.gains import ObserverGains
from offboard.types import Measurement, Reference

AF = load_airframe("paper_hw")
HOVER = AF.mass * AF.g  # u1 that makes the nominal F_X zero at level attitude


def _run(obs, T, dur, signal):
    """Step the observer on y(t) = signal(t) (x axis and z axis), zero attitude."""
    n = int(round(dur / T))
    for k in range(n):
        t = k * T
        y, yd = signal(t)
        obs.step(T, y, yd, HOVER, (0.0, 0.0, 0.0))
    return n * T


def test_third_order_tracks_sine_states_and_disturbance():
    g = load_gains("paper_discrete").observer
    obs = Ehgo(g, AF.mass, AF.g, AF.inertia)
    c = 2.0  # constant disturbance on z: z(t) = c t^2 / 2 with nominal F_z = 0

    def sig(t):
        return [math.sin(t), 0.0, 0.5 * c * t * t, 0.0, 0.0, 0.0], None

    t = _run(obs, 0.001, 8.0, sig)
    # x: x2 = cos t, sigma = x'' - F_n = -sin t (slowly varying: small lag, O(eps3))
    assert abs(obs.q1[0] - math.sin(t)) < 1e-3
    assert abs(obs.q2[0] - math.cos(t)) < 0.02
    assert abs(obs.s[0] + math.sin(t)) < 0.15
    # z: constant disturbance recovered exactly
    assert abs(obs.q2[2] - c * t) < 2e-3 and abs(obs.s[2] - c) < 1e-3
    # the disturbance estimate is what a zero-disturbance model would miss
    assert abs(obs.s[1]) < 1e-12 and abs(obs.s[3]) < 1e-12


def test_second_order_position_variant_recovers_velocity():
    g = load_gains("paper_hw").observer
    obs = Ehgo(g, AF.mass, AF.g, AF.inertia)

    def sig(t):
        return [1.0 + 0.3 * t, 0.0, -2.0 - 0.1 * t, 0.0, 0.0, 0.0], None

    _run(obs, 0.004, 12.0, sig)
    assert abs(obs.q2[0] - 0.3) < 1e-3 and abs(obs.q2[2] + 0.1) < 1e-3
    assert obs.s == [0.0] * 6  # no disturbance estimate in this variant


def test_second_order_velocity_variant_recovers_disturbance():
    g = load_gains("paper_hw_ekf").observer
    obs = Ehgo(g, AF.mass, AF.g, AF.inertia)
    c = -1.5

    def sig(t):
        return ([0.0, 0.0, 0.5 * c * t * t, 0.0, 0.0, 0.0],
                [0.0, 0.0, c * t, 0.0, 0.0, 0.0])

    _run(obs, 0.004, 15.0, sig)
    assert abs(obs.s[2] - c) < 1e-3


def test_poles_of_the_section_6_4_reading():
    g = load_gains("paper_hw").observer
    pt = sorted(g.poles("translational").real)
    pr = sorted(g.poles("rotational").real)
    assert pt[0] == pytest.approx(-60.5, abs=0.1) and pt[1] == pytest.approx(-1.15, abs=0.01)
    assert pr[0] == pytest.approx(-137.8, abs=0.2) and pr[1] == pytest.approx(-0.504, abs=0.01)


def test_yaw_innovation_is_wrapped():
    g = ObserverGains(3, "position", 0.025, (5.0, 5.0, 1.0), (3.0, 3.0, 1.0))
    obs = Ehgo(g, AF.mass, AF.g, AF.inertia)
    obs.set_state([0, 0, 0, 0, 0, math.pi - 0.01], [0] * 6, [0] * 6)
    obs.step(0.004, [0, 0, 0, 0, 0, -math.pi + 0.01], None, HOVER, (0, 0, 0))
    # a 0.02 rad innovation, not a 2 pi one
    assert abs(obs.q2[5]) < 0.02 * 3.0 / 0.025 ** 2 * 0.004 * 1.01


def _moved(name, gains):
    c = build_controller(name, AF, gains, dt=0.004)
    meas = Measurement(0.0, [0.2, -0.1, -3.0], [0.05, -0.02, 0.1])
    ref = Reference([0.0, 0.0, -3.0], yaw=0.2)
    c.reset(meas, ref)
    c.update(meas, ref)  # move away from the reset state so all terms are non-zero
    # the next sample, one period later (a repeated sample time integrates nothing)
    return c, dataclasses.replace(meas, t=0.004), ref


def test_fl_update_is_forward_euler_of_derivative():
    c, meas, ref = _moved("ehgo-fl", "paper_discrete")
    xc = c.initial_state()
    dx, cmd_c = c.derivative(0.004, xc, meas, ref)
    cmd_d = c.update(meas, ref)
    assert cmd_d.thrust == pytest.approx(cmd_c.thrust, rel=1e-12)
    assert np.allclose(cmd_d.attitude, cmd_c.attitude)
    assert np.allclose(cmd_d.torque, cmd_c.torque)
    assert np.allclose(c.initial_state(), xc + 0.004 * dx, rtol=1e-10, atol=1e-12)


def test_literal_rls_di_update_is_forward_euler_of_derivative():
    with pytest.warns(RuntimeWarning, match="literal"):
        c, meas, ref = _moved("ehgo-rls-di", "paper_discrete_literal")
    xc = c.initial_state()
    dx, cmd_c = c.derivative(0.004, xc, meas, ref)
    cmd_d = c.update(meas, ref)
    # (27): U_R,k+1 = U_R,k + T U_R' and P_k+1 = P_k + T P' (p_law discrete: P' = -P'P/eps2)
    assert np.allclose(cmd_d.torque, xc[18:21] + 0.004 * dx[18:21], rtol=1e-10)
    assert np.allclose(c.initial_state()[18:], xc[18:] + 0.004 * dx[18:], rtol=1e-10)
    assert cmd_d.thrust == pytest.approx(cmd_c.thrust, rel=1e-12)


def test_body_rate_setpoint_and_estimates_layout():
    """Command.body_rates = omega^ + t_r I^-1 (tau - omega^ x I omega^); estimates named as
    the contract says."""
    c = build_controller("ehgo-fl", AF, "paper_hw")
    meas = Measurement(0.0, [0.2, -0.1, -3.0], [0.05, -0.02, 0.1])
    ref = Reference([0.0, 0.0, -3.0])
    c.reset(meas, ref)
    for _ in range(3):
        cmd = c.update(meas, ref)
    from offboard.model import body_rates_from_euler_rates

    th = cmd.estimates["Theta_hat"]
    w = body_rates_from_euler_rates(th[[0, 2, 4]], th[[1, 3, 5]])
    Iv = np.asarray(AF.inertia)
    expect = w + np.asarray(c.gains.rate_lookahead) * (cmd.torque - np.cross(w, Iv * w)) / Iv
    assert np.allclose(cmd.body_rates, expect)
    assert np.linalg.norm(cmd.body_rates - w) > 1e-3  # the torque term is really there
    assert {k: v.shape for k, v in cmd.estimates.items()} == {
        "X_hat": (6,), "sigma_X": (3,), "Theta_hat": (6,), "sigma_Theta": (3,)}
    r = build_controller("ehgo-rls-di", AF, "paper_hw")
    r.reset(meas, ref)
    est = r.update(meas, ref).estimates
    assert est["P"].shape == (3, 3) and est["U_R"].shape == (3,)


def test_mixed_groups_position_translational_velocity_rotational():
    """A third-order position-output x, y, z beside a second-order rate-output phi, theta, psi
    (the px4_sih set): sigma_X from position alone, sigma_Theta from the measured rates."""
    g = ObserverGains(3, "position", 0.01, (0.15, 0.0075, 0.000125), (0.4, 0.04),
                      rotational_order=2, rotational_output="velocity")
    c = 1.5  # constant z acceleration, m/s^2, level attitude

    def climb(t):
        # no measured velocity at all: NaN must not leak into the position-output axes
        return [0.0, 0.0, 0.5 * c * t * t, 0.0, 0.0, 0.0], [math.nan] * 3 + [0.0] * 3

    obs = Ehgo(g, AF.mass, AF.g, AF.inertia)
    _run(obs, 0.004, 10.0, climb)
    assert abs(obs.s[2] - c) < 1e-3 and abs(obs.q2[2] - c * 10.0) < 1e-2

    def roll(t):  # phi = 0.1 sin t with zero torque: sigma_phi = phi'' = -0.1 sin t
        return [0.0, 0.0, 0.0, 0.1 * math.sin(t), 0.0, 0.0], \
            [math.nan] * 3 + [0.1 * math.cos(t), 0.0, 0.0]

    obs = Ehgo(g, AF.mass, AF.g, AF.inertia)
    t = _run(obs, 0.004, 10.0, roll)
    assert abs(obs.s[3] + 0.1 * math.sin(t)) < 0.01
    assert all(math.isfinite(v) for v in obs.q1 + obs.q2 + obs.s)


def test_update_integrates_the_true_sample_interval():
    """Fed at irregular times (PX4 SITL streams ATTITUDE at 4-12 ms), the controller's
    observer follows the same trajectory as one fed at 4 ms: a 1.2 m/s climb is estimated as
    1.2 m/s either way, where a fixed-T step would read 1.2 * T / h."""
    rng = np.random.default_rng(1)
    est = []
    for irregular in (False, True):
        c = build_controller("ehgo-fl", AF, "paper_hw")
        ref = Reference([0.0, 0.0, -3.0])
        t = 0.0
        m = Measurement(t, [0.0, 0.0, -3.0], [0.0, 0.0, 0.0])
        c.reset(m, ref)
        while t < 6.0:
            t += float(rng.choice([0.004, 0.008, 0.012])) if irregular else 0.004
            ref = Reference([0.0, 0.0, -3.0 - 1.2 * t], velocity=[0.0, 0.0, -1.2])
            cmd = c.update(Measurement(t, [0.0, 0.0, -3.0 - 1.2 * t], [0.0, 0.0, 0.0]), ref)
        est.append(cmd.estimates["X_hat"][5])
    assert est[0] == pytest.approx(-1.2, abs=0.02)
    assert est[1] == pytest.approx(-1.2, abs=0.02)


def test_a_repeated_sample_time_integrates_nothing():
    c = build_controller("ehgo-rls-di", AF, "paper_hw")
    ref = Reference([0.0, 0.0, -3.0])
    m = Measurement(0.0, [0.1, 0.0, -3.0], [0.0, 0.0, 0.0])
    c.reset(m, ref)
    c.update(dataclasses.replace(m, t=0.004), ref)
    before = c.initial_state().copy()
    c.update(dataclasses.replace(m, t=0.004), ref)  # the same sample again
    assert np.array_equal(c.initial_state()[:18], before[:18])
