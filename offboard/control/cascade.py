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

from offboard.rotation import quat_from_dcm_elements

# --------------------------------------------------------------------------------------------
# Vector helpers (rotations: offboard.rotation)


def cross(a, b) -> np.ndarray:
    """3-vector cross product (np.cross is ~10x slower on tiny arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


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
        self._int = (0.0, 0.0, 0.0)  # integral of velocity error times I gain, m/s^2
        self._prev_vel: tuple[float, float, float] | None = None
        self._vel_dot = (0.0, 0.0, 0.0)  # filtered acceleration estimate, m/s^2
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
        # Scalar arithmetic on purpose: on 3-vectors it is several times faster than numpy,
        # and this runs every control period in the vehicle and in the "pid" baseline.
        k = self.gains
        g = self.g
        px, py, pz = _f3(position)
        vx, vy, vz = _f3(velocity)
        fx, fy, fz = (0.0, 0.0, 0.0) if vel_ff is None else _f3(vel_ff)
        ax_ff, ay_ff, az_ff = (0.0, 0.0, 0.0) if acc_ff is None else _f3(acc_ff)
        # --- position P with velocity feedforward and limits
        if pos_sp is None:
            sx, sy, sz = fx, fy, fz
        else:
            # a NaN axis of pos_sp means "velocity control only on that axis" (PX4 convention)
            qx, qy, qz = _f3(pos_sp)
            sx = fx + (k.xy_p * (qx - px) if math.isfinite(qx) else 0.0)
            sy = fy + (k.xy_p * (qy - py) if math.isfinite(qy) else 0.0)
            sz = fz + (k.z_p * (qz - pz) if math.isfinite(qz) else 0.0)
        vxy = math.hypot(sx, sy)
        if vxy > k.vel_max_xy:
            sc = k.vel_max_xy / vxy
            sx, sy = sx * sc, sy * sc
        sz = min(max(sz, -k.vel_max_up), k.vel_max_down)
        self.vel_sp = np.array([sx, sy, sz])

        # --- acceleration estimate for the D term (filtered finite difference)
        dx, dy, dz = self._vel_dot
        if self._prev_vel is not None and dt > 0:
            a = _lowpass_alpha(dt, k.vel_dterm_cutoff)
            ox, oy, oz = self._prev_vel
            dx = (1 - a) * dx + a * (vx - ox) / dt
            dy = (1 - a) * dy + a * (vy - oy) / dt
            dz = (1 - a) * dz + a * (vz - oz) / dt
            self._vel_dot = (dx, dy, dz)
        self._prev_vel = (vx, vy, vz)

        # --- velocity PID -> acceleration setpoint
        ex, ey, ez = sx - vx, sy - vy, sz - vz
        ix, iy, iz = self._int
        ax = ax_ff + k.xy_vel_p * ex + ix - k.xy_vel_d * dx
        ay = ay_ff + k.xy_vel_p * ey + iy - k.xy_vel_d * dy
        az = az_ff + k.z_vel_p * ez + iz - k.z_vel_d * dz
        self.acc_sp = np.array([ax, ay, az])

        tx, ty, tz = self._acceleration_to_thrust(ax, ay, az)

        # --- vertical anti-windup: stop integrating into a saturated direction
        if (tz >= -k.thr_min and ez >= 0) or (tz <= -k.thr_max and ez <= 0):
            ez = 0.0
        # --- prioritise vertical thrust but keep a horizontal margin
        txy_norm = math.hypot(tx, ty)
        allocated_xy = min(txy_norm, k.thr_xy_margin)
        tz_max = math.sqrt(max(k.thr_max**2 - allocated_xy**2, 0.0))
        tz = max(tz, -tz_max)
        txy_max = math.sqrt(max(k.thr_max**2 - tz * tz, 0.0))
        if txy_norm > txy_max:
            sc = txy_max / txy_norm
            tx, ty = tx * sc, ty * sc
        # --- horizontal tracking anti-windup (Rundqwist): bleed the integrator by the excess
        gx, gy = tx * (g / k.thr_hover), ty * (g / k.thr_hover)
        if ax * ax + ay * ay > gx * gx + gy * gy:
            arw_gain = 2.0 / max(k.xy_vel_p, 1e-6)
            ex -= arw_gain * (ax - gx)
            ey -= arw_gain * (ay - gy)
        ix += k.xy_vel_i * ex * dt
        iy += k.xy_vel_i * ey * dt
        # an integral larger than g would mean the hover thrust is wildly wrong
        iz = min(max(iz + k.z_vel_i * ez * dt, -g), g)
        self._int = (ix, iy, iz)
        self.thrust_sp = np.array([tx, ty, tz])
        return self.thrust_sp.copy()

    def reset_integral(self) -> None:
        """Drop the integral term (PX4 does while landed, so nothing winds up on the ground)."""
        self._int = (0.0, 0.0, 0.0)

    @property
    def vel_int(self) -> np.ndarray:
        """Integral term, m/s^2 (NED)."""
        return np.array(self._int)

    @property
    def vel_dot(self) -> np.ndarray:
        """Filtered acceleration estimate used by the D term, m/s^2 (NED)."""
        return np.array(self._vel_dot)

    def _acceleration_to_thrust(self, ax: float, ay: float, az: float
                                ) -> tuple[float, float, float]:
        """Acceleration setpoint (NED, m/s^2) -> normalised thrust vector, tilt-limited."""
        k = self.gains
        # -thrust direction (FRD z in NED); coupled: the vertical acceleration tilts it too
        z_force = self.g if k.decouple_acc else self.g - az
        bx, by, bz = _limit_tilt(-ax, -ay, z_force, k.tilt_max)
        thrust_ned_z = az * (k.thr_hover / self.g) - k.thr_hover
        collective = min(thrust_ned_z / bz, -k.thr_min)  # negative: upward
        return bx * collective, by * collective, bz * collective


def _f3(v) -> tuple[float, float, float]:
    """Three Python floats from a 3-vector (array, list or tuple)."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    return float(v[0]), float(v[1]), float(v[2])


def _limit_tilt(x: float, y: float, z: float, tilt_max: float) -> tuple[float, float, float]:
    """Normalise (x, y, z) and rotate it towards (0, 0, 1) until its tilt is <= tilt_max rad."""
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-9:
        return 0.0, 0.0, 1.0
    x, y, z = x / n, y / n, z / n
    if math.acos(min(max(z, -1.0), 1.0)) <= tilt_max:
        return x, y, z
    h = math.hypot(x, y)
    if h < 1e-9:
        return 0.0, 0.0, 1.0
    s = math.sin(tilt_max) / h
    return x * s, y * s, math.cos(tilt_max)


def thrust_to_attitude(thrust_ned: np.ndarray, yaw: float) -> tuple[np.ndarray, float]:
    """Normalised NED thrust vector + yaw setpoint (rad) -> (attitude quaternion, collective).

    Body z is opposite to the thrust; body x lies in the vertical plane of the desired heading
    (PX4 ControlMath::bodyzToAttitude). Collective thrust is |thrust_ned| in [0, 1].
    """
    tx, ty, tz = _f3(thrust_ned)
    collective = math.sqrt(tx * tx + ty * ty + tz * tz)
    if collective > 1e-9:
        zx, zy, zz = -tx / collective, -ty / collective, -tz / collective
    else:
        zx, zy, zz = 0.0, 0.0, 1.0
    # body x = y_c x body_z, y_c = (-sin yaw, cos yaw, 0): the heading rotated by pi/2
    cx, cy = -math.sin(yaw), math.cos(yaw)
    xx, xy, xz = cy * zz, -cx * zz, cx * zy - cy * zx
    if zz < 0:  # upside-down: keep the nose towards the heading
        xx, xy, xz = -xx, -xy, -xz
    if abs(zz) < 1e-6:
        xx, xy, xz = 0.0, 0.0, 1.0
    n = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / n, xy / n, xz / n
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx  # body_z x body_x
    # R = [body_x body_y body_z] as columns
    return quat_from_dcm_elements(xx, yx, zx, xy, yy, zy, xz, yz, zz), collective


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
        q = _unit4(q)
        qd = _unit4(q_sp)
        yaw_w = min(max(k.yaw_weight, 0.0), 1.0)
        # reduced setpoint: only the rotation of the thrust axis (full authority, no yaw)
        ez = _dcm_z(q)
        ezd = _dcm_z(qd)
        dot = ez[0] * ezd[0] + ez[1] * ezd[1] + ez[2] * ezd[2]
        if dot < -1.0 + 1e-7:
            qd_red = qd  # 180 deg tilt: the yaw of the reduced attitude is undefined
        else:
            cx = ez[1] * ezd[2] - ez[2] * ezd[1]
            cy = ez[2] * ezd[0] - ez[0] * ezd[2]
            cz = ez[0] * ezd[1] - ez[1] * ezd[0]
            n = math.sqrt((1.0 + dot) ** 2 + cx * cx + cy * cy + cz * cz)
            red = ((1.0 + dot) / n, cx / n, cy / n, cz / n)  # shortest rotation ez -> ezd
            if abs(red[1]) > 1 - 1e-5 or abs(red[2]) > 1 - 1e-5:
                qd_red = qd
            else:
                qd_red = _qmul(red, q)
        # mix in the remaining yaw rotation, scaled by the yaw weight
        qm = _qmul(_qconj(qd_red), qd)
        if qm[0] < 0:
            qm = (-qm[0], -qm[1], -qm[2], -qm[3])
        w0 = min(max(qm[0], -1.0), 1.0)
        w3 = min(max(qm[3], -1.0), 1.0)
        qd = _qmul(qd_red, (math.cos(yaw_w * math.acos(w0)), 0.0, 0.0,
                            math.sin(yaw_w * math.asin(w3))))
        qe = _qmul(_qconj(q), qd)
        sgn = 2.0 if qe[0] >= 0 else -2.0  # 2 * imag of the canonical (w >= 0) error
        yaw_p = k.yaw_p / yaw_w if yaw_w > 1e-4 else k.yaw_p
        r = [k.roll_p * sgn * qe[1], k.pitch_p * sgn * qe[2], yaw_p * sgn * qe[3]]
        if math.isfinite(yaw_rate_ff) and yaw_rate_ff != 0.0:
            # world-z yaw rate in body axes: R^T e_z, i.e. the third row of R
            w, x, y, z = q
            r[0] += 2 * (x * z - w * y) * yaw_rate_ff
            r[1] += 2 * (y * z + w * x) * yaw_rate_ff
            r[2] += (1 - 2 * (x * x + y * y)) * yaw_rate_ff
        lim = k.rate_max
        return np.array([min(max(r[i], -lim[i]), lim[i]) for i in range(3)])


def _unit4(q) -> tuple[float, float, float, float]:
    w, x, y, z = (q.tolist() if isinstance(q, np.ndarray) else q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


def _qmul(a, b) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def _qconj(q) -> tuple[float, float, float, float]:
    return q[0], -q[1], -q[2], -q[3]


def _dcm_z(q) -> tuple[float, float, float]:
    """Third column of R(q): the body z axis in NED."""
    w, x, y, z = q
    return 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)


# --------------------------------------------------------------------------------------------
# Body rates (PX4 lib/rate_control)


@dataclass
class RateGains:
    """Per axis (roll, pitch, yaw), PX4-normalised torque per rad/s (PX4 names):
    p, i, d, ff [MC_ROLLRATE_P/I/D/FF, MC_PITCHRATE_*, MC_YAWRATE_*], k multiplies p, i, d
    [MC_*RATE_K]; int_lim: integrator limit, normalised torque [MC_RR/PR/YR_INT_LIM];
    dterm_cutoff: low-pass on the rate derivative, Hz [IMU_DGYRO_CUTOFF];
    yaw_torque_cutoff: low-pass on the yaw torque output, Hz, <= 0 off [MC_YAW_TQ_CUTOFF]."""

    p: np.ndarray = field(default_factory=lambda: np.array([0.15, 0.15, 0.2]))
    i: np.ndarray = field(default_factory=lambda: np.array([0.2, 0.2, 0.1]))
    d: np.ndarray = field(default_factory=lambda: np.array([0.003, 0.003, 0.0]))
    ff: np.ndarray = field(default_factory=lambda: np.zeros(3))
    k: np.ndarray = field(default_factory=lambda: np.ones(3))
    int_lim: np.ndarray = field(default_factory=lambda: np.array([0.3, 0.3, 0.3]))
    dterm_cutoff: float = 30.0
    yaw_torque_cutoff: float = 2.0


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
        self._int = (0.0, 0.0, 0.0)  # integral term, normalised torque
        self._prev_rates: tuple[float, float, float] | None = None
        self._rate_dot = (0.0, 0.0, 0.0)  # filtered angular acceleration, rad/s^2
        self.output = np.zeros(3)  # last normalised torque
        self._yaw_out = 0.0  # low-passed yaw output (MC_YAW_TQ_CUTOFF), normalised

    def update(
        self,
        dt: float,
        rates: np.ndarray,
        rates_sp: np.ndarray,
        saturated_pos: np.ndarray | None = None,
        saturated_neg: np.ndarray | None = None,
    ) -> np.ndarray:
        k = self.gains
        w = _f3(rates)
        sp = _f3(rates_sp)
        d = self._rate_dot
        if self._prev_rates is not None and dt > 0:
            a = _lowpass_alpha(dt, k.dterm_cutoff)
            o = self._prev_rates
            d = tuple((1 - a) * d[i] + a * (w[i] - o[i]) / dt for i in range(3))
            self._rate_dot = d
        self._prev_rates = w
        gk, gp, gi, gd, gff, lim = (k.k.tolist(), k.p.tolist(), k.i.tolist(), k.d.tolist(),
                                    k.ff.tolist(), k.int_lim.tolist())
        integ = self._int
        u = [0.0, 0.0, 0.0]
        new_int = list(integ)
        big = math.radians(400.0)
        for i in range(3):
            e = sp[i] - w[i]
            u[i] = gk[i] * (gp[i] * e - gd[i] * d[i]) + integ[i] + gff[i] * sp[i]
            # integrator with anti-windup: frozen towards a saturated actuator direction
            if saturated_pos is not None and saturated_pos[i] and e > 0:
                continue
            if saturated_neg is not None and saturated_neg[i] and e < 0:
                continue
            # fade the integration for big errors (flips, large setpoint steps)
            i_factor = max(0.0, 1.0 - (e / big) ** 2)
            val = integ[i] + i_factor * gk[i] * gi[i] * e * dt
            if math.isfinite(val):
                new_int[i] = min(max(val, -lim[i]), lim[i])
        self._int = tuple(new_int)
        # PX4 low-passes the yaw torque (MulticopterRateControl, MC_YAW_TQ_CUTOFF, 2 Hz by
        # default): an 80 ms lag any yaw loop around this one must respect
        if k.yaw_torque_cutoff > 0 and dt > 0:
            a = _lowpass_alpha(dt, k.yaw_torque_cutoff)
            u[2] = self._yaw_out = (1 - a) * self._yaw_out + a * u[2]
        self.output = np.array(u)
        return self.torque_scale * self.output

    def reset_integral(self) -> None:
        """Drop the integral term (PX4 does while landed, so nothing winds up on the ground)."""
        self._int = (0.0, 0.0, 0.0)

    @property
    def integral(self) -> np.ndarray:
        """Integral term, PX4-normalised torque (3,)."""
        return np.array(self._int)

    @property
    def rate_dot(self) -> np.ndarray:
        """Filtered angular acceleration used by the D term, rad/s^2 (3,)."""
        return np.array(self._rate_dot)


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
    if "MC_YAW_TQ_CUTOFF" in params:
        rate.yaw_torque_cutoff = float(params["MC_YAW_TQ_CUTOFF"])
    return pos, att, rate
