"""The paper's nominal quadrotor model in state-space form (2).

Frames: world NED, body FRD, ZYX Euler angles Theta_1 = (phi, theta, psi) rad, Euler rates
Theta_2 = (phi', theta', psi') rad/s. Thrust u1 (N, > 0) acts along -z body, gravity is +g
along world z (down), so hover is u1 = m g at zero attitude.

    X'' = F_X(Theta_1, u1)                    (translational, m/s^2)
    Theta'' = F_Theta1(Theta) + B_d(Theta_1) tau   (rotational, rad/s^2)
    F_X = -(u1/m) R(Theta_1) e3 + g e3
    F_Theta1 = Psi'(Theta) omega + Psi(Theta_1) [-I^-1 (omega x I omega)],  omega = Psi^-1 Theta_2
    B_d = Psi(Theta_1) I^-1

Each quantity has a scalar core (plain floats, used by the 250 Hz controllers where numpy's
per-call overhead would dominate) and a numpy wrapper (for tests, plots and users). The wrappers
call the cores, so there is one copy of every equation.
"""

from __future__ import annotations

import math

import numpy as np

# ---------------------------------------------------------------- scalar cores (floats)


def f_x(phi: float, theta: float, psi: float, u1: float, m: float, g: float
        ) -> tuple[float, float, float]:
    """F_X of (2): translational acceleration (NED, m/s^2) for thrust u1 N, mass m kg."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    a = u1 / m
    return (-(cph * sth * cps + sph * sps) * a,
            -(cph * sth * sps - sph * cps) * a,
            -(cph * cth) * a + g)


def body_rates(phi: float, theta: float, dphi: float, dtheta: float, dpsi: float
               ) -> tuple[float, float, float]:
    """omega = Psi^-1(Theta_1) Theta_2: body rates (p, q, r) rad/s from Euler rates."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    return (dphi - sth * dpsi,
            cph * dtheta + sph * cth * dpsi,
            -sph * dtheta + cph * cth * dpsi)


def euler_rates(phi: float, theta: float, p: float, q: float, r: float
                ) -> tuple[float, float, float]:
    """Theta_2 = Psi(Theta_1) omega: Euler rates rad/s from body rates (p, q, r) rad/s."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    return (p + (sph * q + cph * r) * tth,
            cph * q - sph * r,
            (sph * q + cph * r) / cth)


def f_theta1(phi: float, theta: float, dphi: float, dtheta: float, dpsi: float,
             ixx: float, iyy: float, izz: float) -> tuple[float, float, float]:
    """F_Theta1 of (2): the torque-free part of Theta'' (rad/s^2), inertia diag kg m^2."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    tth = sth / cth
    sec2 = 1.0 / (cth * cth)
    p = dphi - sth * dpsi
    q = cph * dtheta + sph * cth * dpsi
    r = -sph * dtheta + cph * cth * dpsi
    # -I^-1 (omega x I omega)
    g1 = q * r * (iyy - izz) / ixx
    g2 = r * p * (izz - ixx) / iyy
    g3 = p * q * (ixx - iyy) / izz
    # Psi g + Psi' omega (Psi' first column is zero)
    a0 = g1 + (sph * g2 + cph * g3) * tth
    a1 = cph * g2 - sph * g3
    a2 = (sph * g2 + cph * g3) / cth
    d01 = cph * tth * dphi + sph * sec2 * dtheta
    d02 = -sph * tth * dphi + cph * sec2 * dtheta
    d11 = -sph * dphi
    d12 = -cph * dphi
    d21 = cph / cth * dphi + sph * sth * sec2 * dtheta
    d22 = -sph / cth * dphi + cph * sth * sec2 * dtheta
    return (a0 + d01 * q + d02 * r, a1 + d11 * q + d12 * r, a2 + d21 * q + d22 * r)


def b_d(phi: float, theta: float, ixx: float, iyy: float, izz: float
        ) -> tuple[float, float, float, float, float, float, float, float, float]:
    """B_d = Psi(Theta_1) I^-1 of (2), row-major 9-tuple, (rad/s^2) / (N m)."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth = math.cos(theta)
    tth = math.tan(theta)
    return (1.0 / ixx, sph * tth / iyy, cph * tth / izz,
            0.0, cph / iyy, -sph / izz,
            0.0, sph / cth / iyy, cph / cth / izz)


def b_d_solve(phi: float, theta: float, ixx: float, iyy: float, izz: float,
              v0: float, v1: float, v2: float) -> tuple[float, float, float]:
    """B_d^-1 v = I Psi^-1 v: the torque (N m) that produces Euler acceleration v (rad/s^2)."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    return (ixx * (v0 - sth * v2),
            iyy * (cph * v1 + sph * cth * v2),
            izz * (-sph * v1 + cph * cth * v2))


# ---------------------------------------------------------------- numpy wrappers


def rotation(euler) -> np.ndarray:
    """R(Theta_1) of (1): body FRD -> world NED rotation matrix for ZYX Euler (phi, theta, psi)."""
    phi, theta, psi = (float(v) for v in euler)
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    return np.array([
        [cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps],
        [cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps],
        [-sth, sph * cth, cph * cth],
    ])


def euler_rate_matrix(euler) -> np.ndarray:
    """Psi(Theta_1) of (1): Theta_2 = Psi omega (dimensionless)."""
    phi, theta = float(euler[0]), float(euler[1])
    cph, sph = math.cos(phi), math.sin(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    return np.array([[1.0, sph * tth, cph * tth],
                     [0.0, cph, -sph],
                     [0.0, sph / cth, cph / cth]])


def euler_rate_matrix_dot(euler, euler_rate) -> np.ndarray:
    """Psi'(Theta) = d/dt Psi(Theta_1(t)), 1/s, for Euler rates Theta_2 rad/s."""
    phi, theta = float(euler[0]), float(euler[1])
    dphi, dtheta = float(euler_rate[0]), float(euler_rate[1])
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    tth, sec2 = sth / cth, 1.0 / (cth * cth)
    return np.array([
        [0.0, cph * tth * dphi + sph * sec2 * dtheta, -sph * tth * dphi + cph * sec2 * dtheta],
        [0.0, -sph * dphi, -cph * dphi],
        [0.0, cph / cth * dphi + sph * sth * sec2 * dtheta,
         -sph / cth * dphi + cph * sth * sec2 * dtheta],
    ])


def translational_accel(euler, u1: float, mass: float, g: float = 9.81) -> np.ndarray:
    """F_X(Theta_1, u1) of (2), NED m/s^2."""
    return np.array(f_x(float(euler[0]), float(euler[1]), float(euler[2]), float(u1), mass, g))


def rotational_drift(euler, euler_rate, inertia) -> np.ndarray:
    """F_Theta1(Theta) of (2), rad/s^2; inertia = diag (Ixx, Iyy, Izz) kg m^2."""
    return np.array(f_theta1(float(euler[0]), float(euler[1]), float(euler_rate[0]),
                             float(euler_rate[1]), float(euler_rate[2]), *map(float, inertia)))


def input_jacobian(euler, inertia) -> np.ndarray:
    """B_d(Theta_1) = Psi I^-1 of (2), (3, 3), (rad/s^2)/(N m)."""
    return np.array(b_d(float(euler[0]), float(euler[1]), *map(float, inertia))).reshape(3, 3)


def rotational_accel(euler, euler_rate, torque, inertia) -> np.ndarray:
    """F_Theta = F_Theta1 + B_d tau of (2), rad/s^2, for body torque tau N m."""
    return rotational_drift(euler, euler_rate, inertia) + input_jacobian(euler, inertia) @ \
        np.asarray(torque, dtype=float)


def rate_setpoint(w, tau, inertia, t_r) -> tuple[float, float, float]:
    """Body-rate setpoint (rad/s) that a rate loop of lookahead t_r (s, per axis) turns into the
    torque tau (N m): omega_sp = omega + t_r I^-1 (tau - omega x I omega), w = omega (rad/s,
    FRD), inertia = diag(Ixx, Iyy, Izz) kg m^2 (docs/px4.md, "Rates output")."""
    p, q, r = w
    ixx, iyy, izz = inertia
    return (p + t_r[0] * (tau[0] - q * r * (izz - iyy)) / ixx,
            q + t_r[1] * (tau[1] - r * p * (ixx - izz)) / iyy,
            r + t_r[2] * (tau[2] - p * q * (iyy - ixx)) / izz)


def body_rates_from_euler_rates(euler, euler_rate) -> np.ndarray:
    """omega = Psi^-1 Theta_2, rad/s."""
    return np.array(body_rates(float(euler[0]), float(euler[1]), *map(float, euler_rate)))


def euler_rates_from_body_rates(euler, omega) -> np.ndarray:
    """Theta_2 = Psi omega, rad/s."""
    return np.array(euler_rates(float(euler[0]), float(euler[1]), *map(float, omega)))
