"""Rotations, defined once for the controllers, the simulator and the tools.

Conventions: unit quaternions q = (w, x, y, z) rotate body FRD into world NED; Euler angles are
ZYX (phi roll, theta pitch, psi yaw), rad; a rotation matrix R maps body vectors to NED.
Angles wrap to [-pi, pi). Scalar math on 3- and 4-vectors, not numpy calls: these run every
control and physics step, where numpy's per-call overhead would be most of the cost."""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """One angle wrapped to [-pi, pi), rad (yaw errors, yaw innovations)."""
    return (a + math.pi) % TWO_PI - math.pi


def wrap_angles(a) -> np.ndarray:
    """Angles (any shape) wrapped to [-pi, pi), rad."""
    return (np.asarray(a, dtype=float) + math.pi) % TWO_PI - math.pi


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a * b of two quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def quat_normalize(q) -> np.ndarray:
    """q scaled to unit length."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def quat_from_euler(euler) -> np.ndarray:
    """ZYX Euler (phi, theta, psi), rad -> unit quaternion (w, x, y, z)."""
    phi, theta, psi = (0.5 * float(a) for a in euler)
    cr, sr = math.cos(phi), math.sin(phi)
    cp, sp = math.cos(theta), math.sin(theta)
    cy, sy = math.cos(psi), math.sin(psi)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def euler_from_quat(q) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> ZYX Euler (phi, theta, psi), rad."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else (float(v) for v in q)
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - x * z))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([phi, theta, psi])


def dcm_from_quat(q) -> np.ndarray:
    """Rotation matrix R (3, 3), body -> NED, of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_dcm(R) -> np.ndarray:
    """Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method, robust near 180 deg)."""
    return quat_from_dcm_elements(*np.asarray(R, dtype=float).reshape(9).tolist())


def quat_from_dcm_elements(r00, r01, r02, r10, r11, r12, r20, r21, r22) -> np.ndarray:
    """quat_from_dcm of a matrix given row by row as nine floats (the controllers build R
    element-wise, and packing it into an array first would cost more than this)."""
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return np.array([w / n, x / n, y / n, z / n])
