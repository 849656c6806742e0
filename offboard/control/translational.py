"""Translational output-feedback law (12): desired acceleration f and its exact inversion
through F_X into the collective thrust u1 and the virtual attitude (phi_v, theta_v).

    f_i = -k_i1 (i1 - i_r) - k_i2 (i^_2s - i_r') + i_r'' - sigma^_is      i = x, y, z
    theta_v = atan((f_y sin psi_r + f_x cos psi_r) / (f_z - g))           (computed first)
    phi_v   = atan((f_x sin psi_r - f_y cos psi_r) cos theta_v / (f_z - g))
    u1      = -m (f_z - g) / (cos phi_v cos theta_v)

so that F_X(phi_v, theta_v, psi_r, u1) = f exactly (NED: f_z - g < 0 while thrust lifts).
Guards not in the paper (documented in the gains file): f_z - g is capped at -min_lift so the
inversion is never singular or upside down, and phi_v, theta_v are clamped to +-max_tilt (the
inversion is then no longer exact, by design).
"""

from __future__ import annotations

import math


def desired_accel(pos, vel_hat_s, sigma_hat_s, ref_pos, ref_vel, ref_acc, k1, k2
                  ) -> tuple[float, float, float]:
    """f of (12), NED m/s^2. pos: measured position m (x1, y1, z1); vel_hat_s: saturated
    velocity estimate m/s; sigma_hat_s: saturated disturbance estimate m/s^2; reference
    position m, velocity m/s, acceleration m/s^2; k1 (1/s^2), k2 (1/s) per axis."""
    return tuple(-k1[i] * (pos[i] - ref_pos[i]) - k2[i] * (vel_hat_s[i] - ref_vel[i])
                 + ref_acc[i] - sigma_hat_s[i] for i in range(3))  # type: ignore[return-value]


def invert(fx: float, fy: float, fz: float, psi_r: float, mass: float, g: float,
           min_lift: float = 0.0, max_tilt: float = math.pi / 2) -> tuple[float, float, float]:
    """(12): (u1 N, phi_v rad, theta_v rad) such that F_X(phi_v, theta_v, psi_r, u1) = f."""
    az = fz - g
    if az > -min_lift:
        az = -min_lift
    if az >= 0.0:  # min_lift = 0 and f_z >= g: no upright attitude produces f
        az = -1e-9
    cps, sps = math.cos(psi_r), math.sin(psi_r)
    theta_v = math.atan((fy * sps + fx * cps) / az)
    if theta_v > max_tilt:
        theta_v = max_tilt
    elif theta_v < -max_tilt:
        theta_v = -max_tilt
    phi_v = math.atan((fx * sps - fy * cps) * math.cos(theta_v) / az)
    if phi_v > max_tilt:
        phi_v = max_tilt
    elif phi_v < -max_tilt:
        phi_v = -max_tilt
    u1 = -mass * az / (math.cos(phi_v) * math.cos(theta_v))
    return u1, phi_v, theta_v
