"""Nominal model (2) and translational law (12) against hand-derived cases."""

import math

import numpy as np
import pytest

from offboard import model
from offboard.airframe import load_airframe
from offboard.control.translational import desired_accel, invert
from offboard.rotation import wrap_angle

EUL = (0.3, -0.2, 1.1)
RATES = (0.4, -0.7, 0.25)


def test_rotation_is_orthonormal_and_gravity_only_at_zero_thrust():
    R = model.rotation(EUL)
    assert np.allclose(R @ R.T, np.eye(3)) and math.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(model.translational_accel(EUL, 0.0, 1.0, 9.81), [0, 0, 9.81])


def test_f_x_is_thrust_along_minus_body_z():
    m, u1 = 1.3, 17.0
    R = model.rotation(EUL)
    expect = -u1 / m * R @ np.array([0, 0, 1.0]) + np.array([0, 0, 9.81])
    assert np.allclose(model.translational_accel(EUL, u1, m, 9.81), expect)


def test_psi_inverse_and_derivative():
    Psi = model.euler_rate_matrix(EUL)
    w = model.body_rates_from_euler_rates(EUL, RATES)
    assert np.allclose(Psi @ w, RATES)
    assert np.allclose(model.euler_rates_from_body_rates(EUL, w), RATES)
    h = 1e-6
    e2 = np.array(EUL) + h * np.array(RATES)
    fd = (model.euler_rate_matrix(e2) - Psi) / h
    assert np.allclose(model.euler_rate_matrix_dot(EUL, RATES), fd, atol=1e-5)


def test_f_theta_matches_euler_equations():
    """Theta'' from (2) equals d/dt (Psi omega) with omega' from Euler's equations (1)."""
    I = np.array([0.0134, 0.0143, 0.0235])
    tau = np.array([0.02, -0.05, 0.01])
    w = model.body_rates_from_euler_rates(EUL, RATES)
    wdot = (tau - np.cross(w, I * w)) / I
    expect = model.euler_rate_matrix_dot(EUL, RATES) @ w + model.euler_rate_matrix(EUL) @ wdot
    assert np.allclose(model.rotational_accel(EUL, RATES, tau, I), expect)
    B = model.input_jacobian(EUL, I)
    assert np.allclose(B, model.euler_rate_matrix(EUL) @ np.diag(1 / I))
    v = B @ tau
    assert np.allclose(model.b_d_solve(EUL[0], EUL[1], *I, *v), tau)


def test_hover_equilibrium():
    af = load_airframe("paper_hw")
    f = desired_accel([1, 2, -3], [0, 0, 0], [0, 0, 0], [1, 2, -3], [0, 0, 0], [0, 0, 0],
                      (4, 4, 5), (5, 5, 7.5))
    u1, phv, thv = invert(*f, 0.0, af.mass, af.g)
    assert math.isclose(u1, af.mass * af.g) and phv == 0.0 and thv == 0.0
    w = model.rotational_accel((0, 0, 0.4), (0, 0, 0), (0, 0, 0), af.inertia)
    assert np.allclose(w, 0.0)


@pytest.mark.parametrize("psi_r", [0.0, 0.7, -2.5, 3.1])
@pytest.mark.parametrize("f", [(1.0, -2.0, 0.5), (-3.0, 0.2, -4.0), (0.0, 0.0, 2.0),
                               (4.0, 3.0, -1.0)])
def test_translational_law_inverts_f_x_exactly(f, psi_r):
    m, g = 1.164, 9.81
    u1, phv, thv = invert(*f, psi_r, m, g)
    assert u1 > 0
    assert np.allclose(model.translational_accel((phv, thv, psi_r), u1, m, g), f, atol=1e-12)


def test_translational_guards():
    m, g = 1.0, 9.81
    u1, phv, thv = invert(0.0, 0.0, 20.0, 0.0, m, g, min_lift=1.0)  # asks for > g downwards
    assert math.isclose(u1, 1.0)  # capped at min_lift m
    u1, phv, thv = invert(50.0, 0.0, 0.0, 0.0, m, g, max_tilt=0.5)
    assert thv == -0.5


def test_wrap_angle():
    assert math.isclose(wrap_angle(3 * math.pi / 2), -math.pi / 2)
    assert math.isclose(wrap_angle(-0.1), -0.1)
