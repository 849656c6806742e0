"""6-DoF rigid-body quadrotor plant (1): quaternion attitude, forces and torques.

Written independently of offboard/model.py (the controllers' Euler-angle model): attitude is a
unit quaternion q = (w, x, y, z) rotating body FRD vectors into world NED, the body rates obey
Euler's equation, and the Euler angles exist only in measurement() and where the paper defines a
quantity in Euler-angle coordinates (sigma_Theta and the B_d perturbation, below).

State x (17,): position p (NED, m) [0:3], velocity v (NED, m/s) [3:6], quaternion q [6:10],
body rates w (FRD, rad/s) [10:13], rotor thrusts f (N) [13:17] (used at rotor level only).

Equations (R = R(q), e3 = (0, 0, 1), T = collective thrust N along -z body):
    p' = v
    v' = g e3 - (T/m) R e3 + R F_drag / m + sigma_X(t)
    q' = 1/2 q (x) (0, w)
    w' = I^-1 (tau - w x I w) + Psi^-1 (D tau + sigma_Theta(t))
    f' = (sat(f_cmd) - f) / tau_m                        (rotor level with motor lag)
- sigma_X (m/s^2) enters exactly as in the paper's state equation X'' = F_X + sigma_X.
- sigma_Theta (rad/s^2) is defined by the paper as an angular acceleration of the Euler angles,
  Theta'' = F_Theta + sigma_Theta. Since Theta' = Psi w, Theta'' = Psi' w + Psi w', so adding
  sigma_Theta to Theta'' is adding Psi^-1 sigma_Theta to w'. Psi^-1 = [[1, 0, -s th],
  [0, c ph, s ph c th], [0, -s ph, c ph c th]], computed from R without trigonometry.
- Input-Jacobian perturbation (Section 5, "the same diagonal matrix is added on each of the
  input Jacobian"): the true Theta'' = F_Theta1 + (B_d + D) tau with B_d = Psi I^-1 the nominal
  Jacobian every controller uses and D = diag(perturbation) (1/(kg m^2)). In body rates this is
  the extra term Psi^-1 D tau above. Near level flight Psi ~ identity, so D is simply added to
  I^-1: D = 0.5 I^-1 makes the true torque effectiveness 1.5 times the nominal one.
- Drag: F_drag = -(c_lin v_a + c_quad |v_a| v_a) per body axis, with the air-relative velocity
  v_a = R^T (v - wind) (airframe.drag_linear / drag_quadratic).
- Inputs: a wrench (T, tau) applied directly (Section 5 and the ideal plant), or, with
  env.rotor_level, 4 rotor thrusts: a wrench is mixed by offboard.allocation.Mixer (thrust
  limits, priority saturation), rotor commands are clipped to the per-rotor limits, each rotor
  follows a first-order lag with airframe.motor_time_constant when env.motor_lag is on, and the
  applied wrench is Mixer.rotors_to_wrench(f) (a linear map, taken from the mixer once).
- Ground contact (env.ground_contact): z = 0 (NED) is solid ground. While the vehicle is on it
  and the forces push it down, it rests there (level, keeping its heading, no motion); it
  lifts off as soon as the net vertical force is upward; it never ends a step below z = 0.
Inputs and disturbances are held or sampled inside one step: the command and the wind are
constant over a step (zero-order hold, as from a digital controller), sigma_X / sigma_Theta are
evaluated at every RK4 stage time.

Speed: the right-hand side and the fixed-step RK4 are plain float code compiled by numba when it
is installed (a pure-Python fallback runs the same functions, slower); one 4 ms control step of
four 1 ms RK4 substeps costs a few microseconds.
"""

from __future__ import annotations

import math

import numpy as np

from offboard.airframe import Airframe
from offboard.rotation import dcm_from_quat, euler_from_quat, quat_from_euler
from offboard.types import Measurement
from sim.environment import Environment
from sim.wind import WindField

try:  # numba makes the RHS ~50x faster; everything still works without it
    from numba import njit as _njit

    def _jit(fn):
        return _njit(cache=True, fastmath=False, nogil=True)(fn)
except ImportError:  # pragma: no cover - exercised only where numba is missing
    def _jit(fn):
        return fn

NX = 17
P, V, Q, W, F = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), slice(13, 17)

# Parameter vector layout for the compiled kernel.
_M, _G, _IXX, _IYY, _IZZ = 0, 1, 2, 3, 4
_LIN, _QUAD, _PERT = 5, 8, 11          # 3 each
_TAUM, _LAG, _GROUND, _ROTOR, _FMIN, _FMAX = 14, 15, 16, 17, 18, 19
_MIX = 20                              # 16 entries: 4x4 row-major wrench = MIX @ f
_NPAR = 36


@_jit
def _rhs(x, u, prm, sig, wind, out):
    """dx/dt into out. u: wrench (T, tx, ty, tz) or rotor thrust commands (rotor level).
    sig: (sigma_X, sigma_Theta) (6,) at this time; wind (3,) NED m/s."""
    m = prm[0]
    g = prm[1]
    ixx = prm[2]
    iyy = prm[3]
    izz = prm[4]
    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    p_ = x[10]
    q_ = x[11]
    r_ = x[12]
    # rotation body -> NED
    r11 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r12 = 2.0 * (qx * qy - qw * qz)
    r13 = 2.0 * (qx * qz + qw * qy)
    r21 = 2.0 * (qx * qy + qw * qz)
    r22 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r23 = 2.0 * (qy * qz - qw * qx)
    r31 = 2.0 * (qx * qz - qw * qy)
    r32 = 2.0 * (qy * qz + qw * qx)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)

    if prm[17] > 0.5:  # rotor level: wrench from the actual rotor thrusts
        if prm[15] > 0.5:  # lagged rotors: their state
            f1 = x[13]
            f2 = x[14]
            f3 = x[15]
            f4 = x[16]
        else:  # ideal rotors: the (clipped) command itself
            f1 = min(max(u[0], prm[18]), prm[19])
            f2 = min(max(u[1], prm[18]), prm[19])
            f3 = min(max(u[2], prm[18]), prm[19])
            f4 = min(max(u[3], prm[18]), prm[19])
        T = prm[20] * f1 + prm[21] * f2 + prm[22] * f3 + prm[23] * f4
        tx = prm[24] * f1 + prm[25] * f2 + prm[26] * f3 + prm[27] * f4
        ty = prm[28] * f1 + prm[29] * f2 + prm[30] * f3 + prm[31] * f4
        tz = prm[32] * f1 + prm[33] * f2 + prm[34] * f3 + prm[35] * f4
        if prm[15] > 0.5:
            inv = 1.0 / prm[14]
            fmin = prm[18]
            fmax = prm[19]
            for i in range(4):
                c = min(max(u[i], fmin), fmax)
                out[13 + i] = (c - x[13 + i]) * inv
        else:
            for i in range(4):
                out[13 + i] = 0.0
    else:
        T = u[0]
        tx = u[1]
        ty = u[2]
        tz = u[3]
        for i in range(4):
            out[13 + i] = 0.0

    # drag from the air-relative velocity, in body axes
    fx = 0.0
    fy = 0.0
    fz = 0.0
    if prm[5] + prm[6] + prm[7] + prm[8] + prm[9] + prm[10] > 0.0:
        ax = x[3] - wind[0]
        ay = x[4] - wind[1]
        az = x[5] - wind[2]
        bx = r11 * ax + r21 * ay + r31 * az
        by = r12 * ax + r22 * ay + r32 * az
        bz = r13 * ax + r23 * ay + r33 * az
        dbx = -(prm[5] * bx + prm[8] * abs(bx) * bx)
        dby = -(prm[6] * by + prm[9] * abs(by) * by)
        dbz = -(prm[7] * bz + prm[10] * abs(bz) * bz)
        fx = r11 * dbx + r12 * dby + r13 * dbz
        fy = r21 * dbx + r22 * dby + r23 * dbz
        fz = r31 * dbx + r32 * dby + r33 * dbz

    out[0] = x[3]
    out[1] = x[4]
    out[2] = x[5]
    tm = T / m
    out[3] = -tm * r13 + fx / m + sig[0]
    out[4] = -tm * r23 + fy / m + sig[1]
    out[5] = g - tm * r33 + fz / m + sig[2]

    out[6] = 0.5 * (-qx * p_ - qy * q_ - qz * r_)
    out[7] = 0.5 * (qw * p_ + qy * r_ - qz * q_)
    out[8] = 0.5 * (qw * q_ + qz * p_ - qx * r_)
    out[9] = 0.5 * (qw * r_ + qx * q_ - qy * p_)

    # Euler's equation
    wdx = (tx - (q_ * izz * r_ - r_ * iyy * q_)) / ixx
    wdy = (ty - (r_ * ixx * p_ - p_ * izz * r_)) / iyy
    wdz = (tz - (p_ * iyy * q_ - q_ * ixx * p_)) / izz
    # Euler-angle-space terms: Psi^-1 (D tau + sigma_Theta)
    ex = prm[11] * tx + sig[3]
    ey = prm[12] * ty + sig[4]
    ez = prm[13] * tz + sig[5]
    if ex != 0.0 or ey != 0.0 or ez != 0.0:
        cth = math.sqrt(r32 * r32 + r33 * r33)
        sth = -r31
        if cth > 1e-9:
            cph = r33 / cth
            sph = r32 / cth
        else:
            cph = 1.0
            sph = 0.0
        wdx += ex - sth * ez
        wdy += cph * ey + r32 * ez
        wdz += -sph * ey + r33 * ez
    out[10] = wdx
    out[11] = wdy
    out[12] = wdz


@_jit
def _ground(x, prm):
    """Resolve contact with the z = 0 plane after a substep. Returns 1.0 if on the ground."""
    if x[2] < 0.0:
        return 0.0
    # rest on the ground: level with the same heading, no motion
    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    yaw = math.atan2(2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
    x[2] = 0.0
    for i in range(3, 6):
        x[i] = 0.0
    x[6] = math.cos(0.5 * yaw)
    x[7] = 0.0
    x[8] = 0.0
    x[9] = math.sin(0.5 * yaw)
    for i in range(10, 13):
        x[i] = 0.0
    return 1.0


@_jit
def _step(x, u, prm, sigs, wind, h, n, on_ground, work):
    """n RK4 substeps of h seconds, in place on x. sigs: (2n+1, 6) disturbances at the stage
    times t0, t0+h/2, t0+h, ... work: (6, 17) scratch. Returns 1.0 if the vehicle ends resting
    on the ground."""
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xt = work[4]
    keep = work[5]
    ground = prm[16] > 0.5
    for s in range(n):
        s0 = sigs[2 * s]
        s1 = sigs[2 * s + 1]
        s2 = sigs[2 * s + 2]
        _rhs(x, u, prm, s0, wind, k1)
        # on the ground and pushed down (NED +z): the ground carries it, only the rotors evolve
        resting = ground and on_ground > 0.5 and k1[5] >= 0.0
        if resting:
            for i in range(13):
                keep[i] = x[i]
        for i in range(17):
            xt[i] = x[i] + 0.5 * h * k1[i]
        _rhs(xt, u, prm, s1, wind, k2)
        for i in range(17):
            xt[i] = x[i] + 0.5 * h * k2[i]
        _rhs(xt, u, prm, s1, wind, k3)
        for i in range(17):
            xt[i] = x[i] + h * k3[i]
        _rhs(xt, u, prm, s2, wind, k4)
        for i in range(17):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if resting:
            for i in range(13):
                x[i] = keep[i]
            continue
        nq = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
        for i in range(6, 10):
            x[i] /= nq
        if ground:
            on_ground = _ground(x, prm)
    return on_ground


class Plant:
    """The simulated quadrotor. Time is owned by the caller: step(t, dt, ...) advances from t.

    airframe: physical parameters (config/airframes). env: the world (sim/environment.py;
    default: calm, ideal). rng_seed: seeds the Dryden gusts and the sensor noise (None: the
    environment's wind.seed); one seed -> one wind and one noise sequence.
    """

    def __init__(self, airframe: Airframe, env: Environment | None = None,
                 rng_seed: int | None = None, *, position=(0.0, 0.0, 0.0),
                 velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0),
                 body_rates=(0.0, 0.0, 0.0), t: float = 0.0) -> None:
        self.airframe = airframe
        self.env = env if env is not None else Environment()
        seed = self.env.wind.seed if rng_seed is None else int(rng_seed)
        self.seed = seed
        w = self.env.wind
        self.wind = WindField(w.mean_speed, w.direction_deg, w.gusts, seed, w.altitude)
        self._noise_rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
        self._noisy = self.env.noise.any
        self.mixer = None
        self._mix = np.zeros((4, 4))
        if self.env.rotor_level:
            from offboard.allocation import Mixer  # job 2's mixer: one source of the geometry

            self.mixer = Mixer(airframe)
            for i in range(4):
                e = np.zeros(4)
                e[i] = 1.0
                T, tau = self.mixer.rotors_to_wrench(e)
                self._mix[:, i] = [T, *tau]
        self.params = self._build_params()
        self.x = np.zeros(NX)
        self._work = np.zeros((6, NX))  # RK4 scratch for the kernel
        self._euler_key: tuple = ()
        self._euler = np.zeros(3)
        self.on_ground = False
        self.t = float(t)
        self._ubuf = np.zeros(4)
        self._zero_sig: dict[int, np.ndarray] = {}
        self.reset(position=position, velocity=velocity, euler=euler, body_rates=body_rates, t=t)

    def _build_params(self) -> np.ndarray:
        a, e = self.airframe, self.env
        prm = np.zeros(_NPAR)
        prm[_M], prm[_G] = a.mass, a.g
        prm[_IXX:_IZZ + 1] = a.inertia
        prm[_LIN:_LIN + 3] = a.drag_linear
        prm[_QUAD:_QUAD + 3] = a.drag_quadratic
        prm[_PERT:_PERT + 3] = e.perturbation
        lag = e.rotor_level and e.motor_lag and a.motor_time_constant > 0
        prm[_TAUM] = a.motor_time_constant if lag else 1.0
        prm[_LAG] = 1.0 if lag else 0.0
        prm[_GROUND] = 1.0 if e.ground_contact else 0.0
        prm[_ROTOR] = 1.0 if e.rotor_level else 0.0
        prm[_FMIN], prm[_FMAX] = a.rotor_min_thrust, a.rotor_max_thrust
        prm[_MIX:_MIX + 16] = self._mix.reshape(16)
        return prm

    # ---------------------------------------------------------------- state
    @staticmethod
    def make_state(position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0),
                   body_rates=(0.0, 0.0, 0.0), rotor_thrust=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
        """A state vector (17,) from physical quantities (euler ZYX rad, rates FRD rad/s)."""
        x = np.zeros(NX)
        x[P], x[V] = position, velocity
        x[Q] = quat_from_euler(euler)
        x[W], x[F] = body_rates, rotor_thrust
        return x

    def reset(self, position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0),
              body_rates=(0.0, 0.0, 0.0), t: float = 0.0, rotor_thrust=None) -> None:
        """Put the vehicle somewhere. Rotors start at hover thrust when airborne, 0 on ground."""
        position = np.asarray(position, dtype=float)
        self.on_ground = bool(self.env.ground_contact and position[2] >= 0.0)
        if self.env.ground_contact and position[2] > 0.0:
            raise ValueError(f"initial z = {position[2]} m is below the ground (z = 0, NED)")
        if rotor_thrust is None:
            hover = self.airframe.mass * self.airframe.g / 4.0
            rotor_thrust = np.zeros(4) if self.on_ground else np.full(4, hover)
        self.x = self.make_state(position, velocity, euler, body_rates, rotor_thrust)
        self.t = float(t)

    def set_state(self, x: np.ndarray, t: float | None = None) -> None:
        self.x = np.array(x, dtype=float).reshape(NX)
        if t is not None:
            self.t = float(t)

    @property
    def state(self) -> np.ndarray:
        return self.x.copy()

    @property
    def position(self) -> np.ndarray:
        return self.x[P].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[V].copy()

    @property
    def quaternion(self) -> np.ndarray:
        return self.x[Q].copy()

    @property
    def body_rates(self) -> np.ndarray:
        return self.x[W].copy()

    @property
    def rotor_thrust(self) -> np.ndarray:
        return self.x[F].copy()

    @property
    def euler(self) -> np.ndarray:
        """True Euler angles (phi, theta, psi), rad (cached until the state changes)."""
        x = self.x
        key = (x[6], x[7], x[8], x[9])
        if key != self._euler_key:
            self._euler_key = key
            self._euler = euler_from_quat(x[Q])
        return self._euler.copy()

    @property
    def rotation(self) -> np.ndarray:
        return dcm_from_quat(self.x[Q])

    def applied_wrench(self, thrust: float = 0.0, torque=(0.0, 0.0, 0.0)) -> tuple[float,
                                                                              np.ndarray]:
        """The wrench acting now: from the rotor states at rotor level, else the given one."""
        if self.env.rotor_level:
            w = self._mix @ self.x[F]
            return float(w[0]), w[1:].copy()
        return float(thrust), np.asarray(torque, dtype=float).reshape(3)

    def energy(self) -> float:
        """Kinetic (translational + rotational) + potential energy, J (potential 0 at z = 0)."""
        a = self.airframe
        v, w = self.x[V], self.x[W]
        return float(0.5 * a.mass * v @ v + 0.5 * w @ (a.inertia * w) - a.mass * a.g * self.x[2])

    # ---------------------------------------------------------------- dynamics
    def disturbances(self, t: float) -> np.ndarray:
        """(sigma_X m/s^2, sigma_Theta rad/s^2) at t as one (6,) array."""
        out = np.zeros(6)
        if self.env.sigma_x is not None:
            out[:3] = self.env.sigma_x(t)
        if self.env.sigma_theta is not None:
            out[3:] = self.env.sigma_theta(t)
        return out

    def _disturbance_table(self, t0: float, h: float, n: int) -> np.ndarray:
        if self.env.sigma_x is None and self.env.sigma_theta is None:
            z = self._zero_sig.get(n)
            if z is None:
                z = self._zero_sig[n] = np.zeros((2 * n + 1, 6))
            return z
        sig = np.zeros((2 * n + 1, 6))
        ts = t0 + 0.5 * h * np.arange(2 * n + 1)
        if self.env.sigma_x is not None:
            sig[:, :3] = self.env.sigma_x.batch(ts)
        if self.env.sigma_theta is not None:
            sig[:, 3:] = self.env.sigma_theta.batch(ts)
        return sig

    def _input(self, thrust, torque, rotor_thrust) -> np.ndarray:
        """The kernel input: a wrench (T, tau), or rotor thrust commands at rotor level."""
        if rotor_thrust is not None:
            if not self.env.rotor_level:
                T, tau = self._mix_direct(rotor_thrust)
                return np.array([T, *tau])
            return np.clip(np.asarray(rotor_thrust, dtype=float).reshape(4),
                           self.airframe.rotor_min_thrust, self.airframe.rotor_max_thrust)
        T = 0.0 if thrust is None else float(thrust)
        if self.env.rotor_level:
            tau = np.zeros(3) if torque is None else np.asarray(torque, dtype=float).reshape(3)
            return self.mixer.wrench_to_rotors(T, tau)
        u = self._ubuf  # reused: the kernel reads it only during the call
        u[0] = T
        if torque is None:
            u[1] = u[2] = u[3] = 0.0
        else:
            u[1:4] = torque
        return u

    def _mix_direct(self, rotor_thrust) -> tuple[float, np.ndarray]:
        from offboard.allocation import Mixer

        if self.mixer is None:
            self.mixer = Mixer(self.airframe)
        f = np.clip(np.asarray(rotor_thrust, dtype=float).reshape(4),
                    self.airframe.rotor_min_thrust, self.airframe.rotor_max_thrust)
        return self.mixer.rotors_to_wrench(f)

    def derivative(self, t: float, x: np.ndarray, u) -> np.ndarray:
        """dx/dt (17,) for a stiff or adaptive solver (scipy solve_ivp).

        u: (4,) = wrench (T N, tau_x, tau_y, tau_z N m); at rotor level, the wrench is mixed
        into rotor commands (with saturation) and the rotors follow their lag. The wind is the
        wind at t; ground contact is not applied here (use step() for that)."""
        u = np.asarray(u, dtype=float).reshape(4)
        uk = self._input(u[0], u[1:], None)
        out = np.empty(NX)
        _rhs(np.asarray(x, dtype=float), uk, self.params, self.disturbances(t), self.wind(t), out)
        return out

    def step(self, t: float, dt: float, thrust: float | None = None, torque=None,
             rotor_thrust=None, max_substep: float = 0.001) -> None:
        """Advance from time t by dt seconds with the command held constant (RK4 substeps of at
        most max_substep s, i.e. >= 1 kHz). Give either thrust (N) + torque (3,) N m, or
        rotor_thrust (4,) N (the vehicle's autopilot output)."""
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        n = max(1, int(math.ceil(dt / max_substep - 1e-9)))
        h = dt / n
        u = self._input(thrust, torque, rotor_thrust)
        if self.env.rotor_level and not self.params[_LAG] > 0.5:
            self.x[F] = u  # ideal motors: the rotors produce the command at once
        wind = self.wind.mean if not self.wind.gusts else self.wind(t)
        sig = self._disturbance_table(t, h, n)
        g = _step(self.x, u, self.params, sig, wind, h, n, 1.0 if self.on_ground else 0.0,
                  self._work)
        self.on_ground = bool(g > 0.5)
        self.t = t + dt

    # ---------------------------------------------------------------- sensing
    def measurement(self, t: float | None = None) -> Measurement:
        """What the sensors report now: position, Euler angles, velocity and body rates with the
        environment's white noise (std from env.noise)."""
        n = self.env.noise
        x = self.x
        pos = x[0:3].copy()
        eul = self.euler
        vel = x[3:6].copy()
        rates = x[10:13].copy()
        if self._noisy:
            z = self._noise_rng.standard_normal(12)
            pos += n.position * z[0:3]
            eul += n.euler * z[3:6]
            vel += n.velocity * z[6:9]
            rates += n.body_rates * z[9:12]
        # The fields are already float (3,) arrays: skip Measurement.__post_init__'s
        # conversions (this runs every control period of the offline loop).
        m = object.__new__(Measurement)
        m.t = self.t if t is None else float(t)
        m.position, m.euler, m.velocity, m.body_rates = pos, eul, vel, rates
        return m

