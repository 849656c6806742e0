"""PX4-style cascaded multicopter loops, one small class per loop.

    position P -> velocity PID -> acceleration to attitude + collective thrust
               -> attitude P on the quaternion error -> body-rate PID -> torque

Written after reading PX4 v1.14 (mc_pos_control/PositionControl, mc_att_control/AttitudeControl,
lib/rate_control); the structure and the meaning of each gain follow PX4, the code is our own.
These classes are the ONE implementation of each loop: the "pid" baseline controller
(offboard/control/pid.py) and the bundled vehicle's autopilot (sim/autopilot.py) both use them.

Conventions: world NED, body FRD, quaternions (w, x, y, z) rotating body to NED, SI units.
Thrust in these loops is *normalised* like PX4's: a thrust vector in NED whose norm is the
collective thrust in [0, 1] of the vehicle's maximum, so hover is MPC_THR_HOVER. The rate loop
produces PX4-normalised torques (actuator units, [-1, 1] ~ full authority) that are scaled to
N m by a per-axis `torque_scale` (N m per unit), so PX4's default gains keep their meaning.
Pure computation: no I/O, no clock; `dt` (s) is passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# --------------------------------------------------------------------------------------------
# Quaternion / rotation helpers (w, x, y, z), body -> NED.


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def cross(a, b) -> np.ndarray:
    """3-vector cross product (np.cross is ~10x slower on tiny arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """Rotation matrix R (body -> NED) of a unit quaternion."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def dcm_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method, robust near 180 deg)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def euler_to_quat(euler: np.ndarray) -> np.ndarray:
    """ZYX Euler (phi, theta, psi), rad -> quaternion (w, x, y, z)."""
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


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """Quaternion -> ZYX Euler (phi, theta, psi), rad."""
    w, x, y, z = q
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([phi, theta, psi])


def _shortest_rotation(v1: np.ndarray, v2: np.ndarray) -> np.ndarray:
    """Quaternion of the smallest rotation taking unit vector v1 onto v2."""
    cr = cross(v1, v2)
    dt = float(np.dot(v1, v2))
    if dt < -1.0 + 1e-7:
        # opposite vectors: rotate pi about any axis orthogonal to v1
        axis = cross(v1, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = cross(v1, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return np.array([0.0, *axis])
    q = np.array([1.0 + dt, *cr])
    return q / np.linalg.norm(q)


def _lowpass_alpha(dt: float, cutoff_hz: float) -> float:
    """First-order low-pass blend factor for a sample period dt (s); cutoff <= 0 = no filter."""
    if cutoff_hz <= 0 or dt <= 0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (rc + dt)


# --------------------------------------------------------------------------------------------
# Position and velocity (PX4 PositionControl)


@dataclass
class PositionGains:
    """PX4 names in brackets. Gains per axis; accelerations in m/s^2.

    xy_p, z_p: position P, 1/s [MPC_XY_P, MPC_Z_P].
    xy_vel_p/i/d, z_vel_p/i/d: velocity PID giving acceleration, (m/s^2)/(m/s), 1/s^2 and
        dimensionless [MPC_XY_VEL_P_ACC, MPC_XY_VEL_I_ACC, MPC_XY_VEL_D_ACC, MPC_Z_VEL_*_ACC].
    vel_max_xy, vel_max_up, vel_max_down: velocity limits, m/s
        [MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN].
    tilt_max: largest tilt of the thrust vector, rad [MPC_TILTMAX_AIR, degrees in PX4].
    thr_min, thr_max, thr_hover: normalised collective thrust limits and hover value
        [MPC_THR_MIN, MPC_THR_MAX, MPC_THR_HOVER]; thr_xy_margin [MPC_THR_XY_MARG].
    vel_dterm_cutoff: low-pass on the velocity derivative used by the D term, Hz.
    decouple_acc: tilt from the horizontal acceleration against g alone (PX4 default) rather
        than against g - a_z [MPC_ACC_DECOUPLE]; coupling tracks large vertical accelerations.
    """

    xy_p: float = 0.95
    z_p: float = 1.0
    xy_vel_p: float = 1.8
    xy_vel_i: float = 0.4
    xy_vel_d: float = 0.2
    z_vel_p: float = 4.0
    z_vel_i: float = 2.0
    z_vel_d: float = 0.0
    vel_max_xy: float = 12.0
    vel_max_up: float = 3.0
    vel_max_down: float = 1.5
    tilt_max: float = math.radians(45.0)
    thr_min: float = 0.12
    thr_max: float = 1.0
    thr_hover: float = 0.5
    thr_xy_margin: float = 0.3
    vel_dterm_cutoff: float = 5.0
    decouple_acc: bool = True


class PositionController:
    """Position P -> velocity PID -> normalised NED thrust vector (PX4 PositionControl).

    update(dt, position, velocity, pos_sp, vel_ff, acc_ff) returns the thrust vector (3,) in
    NED, normalised (|T| = collective thrust in [0, 1]; z < 0 means upward). pos_sp None (or a
    NaN entry) gives velocity control on vel_ff alone (on that axis). Vertical and horizontal
    accelerations are decoupled and scaled by the hover thrust (the loops' only mass model).
    """

    def __init__(self, gains: PositionGains, g: float = 9.81) -> None:
        self.gains = gains
        self.g = g
        self.reset()

    def reset(self) -> None:
        self.vel_int = np.zeros(3)  # integral of velocity error times I gain, m/s^2
        self._prev_vel: np.ndarray | None = None
        self.vel_dot = np.zeros(3)  # filtered acceleration estimate, m/s^2
        self.vel_sp = np.zeros(3)
        self.acc_sp = np.zeros(3)
        self.thrust_sp = np.array([0.0, 0.0, -self.gains.thr_hover])

    def update(
        self,
        dt: float,
        position: np.ndarray,
        velocity: np.ndarray,
        pos_sp: np.ndarray | None,
        vel_ff: np.ndarray | None = None,
        acc_ff: np.ndarray | None = None,
    ) -> np.ndarray:
        k = self.gains
        vel_ff = np.zeros(3) if vel_ff is None else np.asarray(vel_ff, dtype=float)
        acc_ff = np.zeros(3) if acc_ff is None else np.asarray(acc_ff, dtype=float)
        # --- position P with velocity feedforward and limits
        if pos_sp is None:
            vel_sp = vel_ff.copy()
        else:
            # a NaN axis of pos_sp means "velocity control only on that axis" (PX4 convention)
            pos_sp = np.asarray(pos_sp, dtype=float)
            err = np.where(np.isfinite(pos_sp), pos_sp - position, 0.0)
            vel_sp = vel_ff + np.array([k.xy_p, k.xy_p, k.z_p]) * err
        vxy = float(np.hypot(vel_sp[0], vel_sp[1]))
        if vxy > k.vel_max_xy:
            vel_sp[:2] *= k.vel_max_xy / vxy
        vel_sp[2] = min(max(vel_sp[2], -k.vel_max_up), k.vel_max_down)
        self.vel_sp = vel_sp

        # --- acceleration estimate for the D term (filtered finite difference)
        if self._prev_vel is not None and dt > 0:
            a = _lowpass_alpha(dt, k.vel_dterm_cutoff)
            self.vel_dot = (1 - a) * self.vel_dot + a * (velocity - self._prev_vel) / dt
        self._prev_vel = np.array(velocity, dtype=float)

        # --- velocity PID -> acceleration setpoint
        vel_err = vel_sp - velocity
        kp = np.array([k.xy_vel_p, k.xy_vel_p, k.z_vel_p])
        ki = np.array([k.xy_vel_i, k.xy_vel_i, k.z_vel_i])
        kd = np.array([k.xy_vel_d, k.xy_vel_d, k.z_vel_d])
        acc_sp = acc_ff + kp * vel_err + self.vel_int - kd * self.vel_dot
        self.acc_sp = acc_sp

        thr = self._acceleration_to_thrust(acc_sp)

        # --- vertical anti-windup: stop integrating into a saturated direction
        if (thr[2] >= -k.thr_min and vel_err[2] >= 0) or (thr[2] <= -k.thr_max and vel_err[2] <= 0):
            vel_err[2] = 0.0
        # --- prioritise vertical thrust but keep a horizontal margin
        txy = thr[:2]
        txy_norm = float(np.hypot(*txy))
        allocated_xy = min(txy_norm, k.thr_xy_margin)
        tz_max = math.sqrt(max(k.thr_max**2 - allocated_xy**2, 0.0))
        thr[2] = max(thr[2], -tz_max)
        txy_max = math.sqrt(max(k.thr_max**2 - thr[2] ** 2, 0.0))
        if txy_norm > txy_max:
            thr[:2] = txy / txy_norm * txy_max
        # --- horizontal tracking anti-windup (Rundqwist): bleed the integrator by the excess
        acc_xy_produced = thr[:2] * (self.g / k.thr_hover)
        if float(acc_sp[:2] @ acc_sp[:2]) > float(acc_xy_produced @ acc_xy_produced):
            arw_gain = 2.0 / max(k.xy_vel_p, 1e-6)
            vel_err[:2] -= arw_gain * (acc_sp[:2] - acc_xy_produced)
        self.vel_int = self.vel_int + ki * vel_err * dt
        # an integral larger than g would mean the hover thrust is wildly wrong
        self.vel_int[2] = float(np.clip(self.vel_int[2], -self.g, self.g))
        self.thrust_sp = thr
        return thr.copy()

    def _acceleration_to_thrust(self, acc_sp: np.ndarray) -> np.ndarray:
        """Acceleration setpoint (NED, m/s^2) -> normalised thrust vector, tilt-limited."""
        k = self.gains
        # -thrust direction (FRD z in NED); coupled: the vertical acceleration tilts it too
        z_force = self.g if k.decouple_acc else self.g - acc_sp[2]
        body_z = np.array([-acc_sp[0], -acc_sp[1], z_force])
        n = float(np.linalg.norm(body_z))
        body_z = body_z / n if n > 1e-9 else np.array([0.0, 0.0, 1.0])
        body_z = limit_tilt(body_z, k.tilt_max)
        thrust_ned_z = acc_sp[2] * (k.thr_hover / self.g) - k.thr_hover
        collective = thrust_ned_z / body_z[2]  # negative: upward
        collective = min(collective, -k.thr_min)
        return body_z * collective


def limit_tilt(body_z: np.ndarray, tilt_max: float) -> np.ndarray:
    """Rotate unit vector body_z towards world z (0, 0, 1) until its tilt is <= tilt_max rad."""
    cos_t = float(np.clip(body_z[2], -1.0, 1.0))
    angle = math.acos(cos_t)
    if angle <= tilt_max:
        return body_z
    horiz = body_z.copy()
    horiz[2] = 0.0
    n = float(np.linalg.norm(horiz))
    if n < 1e-9:
        return np.array([0.0, 0.0, 1.0])
    horiz /= n
    return math.sin(tilt_max) * horiz + np.array([0.0, 0.0, math.cos(tilt_max)])


def thrust_to_attitude(thrust_ned: np.ndarray, yaw: float) -> tuple[np.ndarray, float]:
    """Normalised NED thrust vector + yaw setpoint (rad) -> (attitude quaternion, collective).

    Body z is opposite to the thrust; body x lies in the vertical plane of the desired heading
    (PX4 ControlMath::bodyzToAttitude). Collective thrust is |thrust_ned| in [0, 1].
    """
    t = np.asarray(thrust_ned, dtype=float)
    collective = float(np.linalg.norm(t))
    body_z = -t / collective if collective > 1e-9 else np.array([0.0, 0.0, 1.0])
    y_c = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    body_x = cross(y_c, body_z)
    if body_z[2] < 0:  # upside-down: keep the nose towards the heading
        body_x = -body_x
    if abs(body_z[2]) < 1e-6:
        body_x = np.array([0.0, 0.0, 1.0])
    body_x /= np.linalg.norm(body_x)
    body_y = cross(body_z, body_x)
    R = np.column_stack([body_x, body_y, body_z])
    return dcm_to_quat(R), collective


# --------------------------------------------------------------------------------------------
# Attitude (PX4 AttitudeControl)


@dataclass
class AttitudeGains:
    """roll_p, pitch_p, yaw_p: attitude P, (rad/s)/rad [MC_ROLL_P, MC_PITCH_P, MC_YAW_P].
    yaw_weight: how much yaw error counts against roll/pitch, 0..1 [MC_YAW_WEIGHT].
    rate_max: body-rate setpoint limits (p, q, r), rad/s
        [MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX, degrees/s in PX4]."""

    roll_p: float = 6.5
    pitch_p: float = 6.5
    yaw_p: float = 2.8
    yaw_weight: float = 0.4
    rate_max: np.ndarray = field(
        default_factory=lambda: np.radians([220.0, 220.0, 200.0]))


class AttitudeController:
    """Quaternion attitude P (PX4): tilt first, yaw weighted; output body-rate setpoint rad/s.

    update(q, q_sp, yaw_rate_ff) with q, q_sp (w, x, y, z) body -> NED and yaw_rate_ff the
    yaw-rate feedforward about world z (rad/s), projected into body axes.
    """

    def __init__(self, gains: AttitudeGains) -> None:
        self.gains = gains

    def reset(self) -> None:
        """Stateless; present so every loop has the same life cycle."""

    def update(self, q: np.ndarray, q_sp: np.ndarray, yaw_rate_ff: float = 0.0) -> np.ndarray:
        k = self.gains
        q = quat_normalize(q)
        qd = quat_normalize(q_sp)
        yaw_w = min(max(k.yaw_weight, 0.0), 1.0)
        # reduced setpoint: only the rotation of the thrust axis (full authority, no yaw)
        e_z = quat_to_dcm(q)[:, 2]
        e_z_d = quat_to_dcm(qd)[:, 2]
        qd_red = _shortest_rotation(e_z, e_z_d)
        if abs(qd_red[1]) > 1 - 1e-5 or abs(qd_red[2]) > 1 - 1e-5:
            qd_red = qd  # 180 deg tilt: the yaw of the reduced attitude is undefined
        else:
            qd_red = quat_mul(qd_red, q)
        # mix in the remaining yaw rotation, scaled by the yaw weight
        q_mix = quat_mul(quat_conj(qd_red), qd)
        if q_mix[0] < 0:
            q_mix = -q_mix
        w0 = min(max(q_mix[0], -1.0), 1.0)
        w3 = min(max(q_mix[3], -1.0), 1.0)
        qd = quat_mul(qd_red, np.array([math.cos(yaw_w * math.acos(w0)), 0.0, 0.0,
                                        math.sin(yaw_w * math.asin(w3))]))
        qe = quat_mul(quat_conj(q), qd)
        if qe[0] < 0:
            qe = -qe
        eq = 2.0 * qe[1:]
        gain = np.array([k.roll_p, k.pitch_p, k.yaw_p / yaw_w if yaw_w > 1e-4 else k.yaw_p])
        rates_sp = gain * eq
        if math.isfinite(yaw_rate_ff) and yaw_rate_ff != 0.0:
            # world-z yaw rate expressed in body axes: third row of R^T
            rates_sp = rates_sp + quat_to_dcm(q)[2, :] * yaw_rate_ff
        return np.clip(rates_sp, -k.rate_max, k.rate_max)


# --------------------------------------------------------------------------------------------
# Body rates (PX4 lib/rate_control)


@dataclass
class RateGains:
    """Per axis (roll, pitch, yaw), PX4-normalised torque per rad/s (PX4 names):
    p, i, d, ff [MC_ROLLRATE_P/I/D/FF, MC_PITCHRATE_*, MC_YAWRATE_*], k multiplies p, i, d
    [MC_*RATE_K]; int_lim: integrator limit, normalised torque [MC_RR/PR/YR_INT_LIM];
    dterm_cutoff: low-pass on the rate derivative, Hz [IMU_DGYRO_CUTOFF]."""

    p: np.ndarray = field(default_factory=lambda: np.array([0.15, 0.15, 0.2]))
    i: np.ndarray = field(default_factory=lambda: np.array([0.2, 0.2, 0.1]))
    d: np.ndarray = field(default_factory=lambda: np.array([0.003, 0.003, 0.0]))
    ff: np.ndarray = field(default_factory=lambda: np.zeros(3))
    k: np.ndarray = field(default_factory=lambda: np.ones(3))
    int_lim: np.ndarray = field(default_factory=lambda: np.array([0.3, 0.3, 0.3]))
    dterm_cutoff: float = 30.0


class RateController:
    """Body-rate PID with feedforward and anti-windup (PX4 RateControl) -> torque, N m.

    torque_scale (3,): N m per unit of PX4-normalised torque, so u_norm = P e + I - D w_dot +
    FF w_sp and torque = torque_scale * u_norm. The integrator freezes in a direction the
    actuators report saturated and fades for large errors (PX4's i_factor at 400 deg/s).
    """

    def __init__(self, gains: RateGains, torque_scale: np.ndarray) -> None:
        self.gains = gains
        self.torque_scale = np.asarray(torque_scale, dtype=float).reshape(3)
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(3)  # normalised torque
        self._prev_rates: np.ndarray | None = None
        self.rate_dot = np.zeros(3)  # filtered angular acceleration, rad/s^2
        self.output = np.zeros(3)  # last normalised torque

    def update(
        self,
        dt: float,
        rates: np.ndarray,
        rates_sp: np.ndarray,
        saturated_pos: np.ndarray | None = None,
        saturated_neg: np.ndarray | None = None,
    ) -> np.ndarray:
        k = self.gains
        rates = np.asarray(rates, dtype=float)
        rates_sp = np.asarray(rates_sp, dtype=float)
        if self._prev_rates is not None and dt > 0:
            a = _lowpass_alpha(dt, k.dterm_cutoff)
            self.rate_dot = (1 - a) * self.rate_dot + a * (rates - self._prev_rates) / dt
        self._prev_rates = rates.copy()
        err = rates_sp - rates
        kp, ki, kd = k.k * k.p, k.k * k.i, k.k * k.d
        u = kp * err + self.integral - kd * self.rate_dot + k.ff * rates_sp
        self.output = u
        # integrator with anti-windup
        for ax in range(3):
            if saturated_pos is not None and saturated_pos[ax] and err[ax] > 0:
                continue
            if saturated_neg is not None and saturated_neg[ax] and err[ax] < 0:
                continue
            # fade the integration for big errors (flips, large setpoint steps)
            i_factor = max(0.0, 1.0 - (err[ax] / math.radians(400.0)) ** 2)
            val = self.integral[ax] + i_factor * ki[ax] * err[ax] * dt
            if math.isfinite(val):
                self.integral[ax] = min(max(val, -k.int_lim[ax]), k.int_lim[ax])
        return self.torque_scale * u


# --------------------------------------------------------------------------------------------
# Gains from PX4-named parameters (used by pid.yaml and the vehicle's parameter table)

POSITION_PARAMS = {
    "MPC_XY_P": "xy_p", "MPC_Z_P": "z_p",
    "MPC_XY_VEL_P_ACC": "xy_vel_p", "MPC_XY_VEL_I_ACC": "xy_vel_i", "MPC_XY_VEL_D_ACC": "xy_vel_d",
    "MPC_Z_VEL_P_ACC": "z_vel_p", "MPC_Z_VEL_I_ACC": "z_vel_i", "MPC_Z_VEL_D_ACC": "z_vel_d",
    "MPC_XY_VEL_MAX": "vel_max_xy", "MPC_Z_VEL_MAX_UP": "vel_max_up",
    "MPC_Z_VEL_MAX_DN": "vel_max_down", "MPC_THR_MIN": "thr_min", "MPC_THR_MAX": "thr_max",
    "MPC_THR_HOVER": "thr_hover", "MPC_THR_XY_MARG": "thr_xy_margin",
}
RATE_AXES = (("MC_ROLLRATE", "MC_RR"), ("MC_PITCHRATE", "MC_PR"), ("MC_YAWRATE", "MC_YR"))


def gains_from_params(params: dict[str, float]) -> tuple[PositionGains, AttitudeGains, RateGains]:
    """Build the three gain records from PX4-named parameters; missing names keep PX4 defaults.
    Angles given in degrees by PX4 (MPC_TILTMAX_AIR, MC_*RATE_MAX) are converted to rad."""
    pos = PositionGains()
    for name, attr in POSITION_PARAMS.items():
        if name in params:
            setattr(pos, attr, float(params[name]))
    if "MPC_ACC_DECOUPLE" in params:
        pos.decouple_acc = bool(round(float(params["MPC_ACC_DECOUPLE"])))
    if "MPC_TILTMAX_AIR" in params:
        pos.tilt_max = math.radians(float(params["MPC_TILTMAX_AIR"]))
    att = AttitudeGains()
    for name, attr in (("MC_ROLL_P", "roll_p"), ("MC_PITCH_P", "pitch_p"), ("MC_YAW_P", "yaw_p"),
                       ("MC_YAW_WEIGHT", "yaw_weight")):
        if name in params:
            setattr(att, attr, float(params[name]))
    for i, name in enumerate(("MC_ROLLRATE_MAX", "MC_PITCHRATE_MAX", "MC_YAWRATE_MAX")):
        if name in params:
            att.rate_max[i] = math.radians(float(params[name]))
    rate = RateGains()
    for i, (pre, lim) in enumerate(RATE_AXES):
        for suffix, arr in (("_P", rate.p), ("_I", rate.i), ("_D", rate.d), ("_FF", rate.ff),
                            ("_K", rate.k)):
            if pre + suffix in params:
                arr[i] = float(params[pre + suffix])
        if lim + "_INT_LIM" in params:
            rate.int_lim[i] = float(params[lim + "_INT_LIM"])
    return pos, att, rate
