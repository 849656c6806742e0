"""The Controller contract, and the shared outer structure of the two EHGO controllers.

    class Controller(Protocol):
        name: str; dt: float          # control period, s
        reset(meas, ref) -> None
        update(meas, ref) -> Command  # one period
    Continuous form (EHGO-RLS-DI, EHGO-FL, DOB-CSMC):
        initial_state() -> np.ndarray                       # flattened state after reset
        derivative(t, xc, meas, ref) -> (dxc, Command)

`EhgoController` owns the EHGO (3)/(26), the translational law (12), the rotational
reference (9) and the Command assembly; a subclass provides the rotational law (RLS-DI or
FL) in discrete and continuous form. Discrete update() is the forward-difference
discretization of the continuous derivative(): both call the same functions. Order inside one
period k: the controls are computed from the estimates at k and the measurement y_k; the
rotational law is advanced (RLS-DI applies U_R,k+1 as (27)-(28) do); the observer is then
stepped with the applied input.

Flattened controller state xc (continuous form): X_hat (x1,x2,y1,y2,z1,z2), sigma_X (3),
Theta_hat (phi1,phi2,theta1,theta2,psi1,psi2), sigma_Theta (3) = 18 entries, then the
rotational law's own state (RLS-DI: U_R (3), P row-major (9)).
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from offboard.config import ConfigError
from offboard.control.ehgo import THETA_GUARD, Ehgo
from offboard.control.gains import Gains, check_discrete
from offboard.control.timing import MAX_STEP_PERIODS, sample_interval
from offboard.control.translational import invert
from offboard.model import b_d, body_rates, euler_rates, f_theta1, rate_setpoint
from offboard.types import Command, Excitation, Measurement, Reference

_TWO_PI = 2.0 * math.pi


@runtime_checkable
class Controller(Protocol):
    """What every controller provides (see module docstring)."""

    name: str
    dt: float

    def reset(self, meas: Measurement, ref: Reference) -> None: ...

    def update(self, meas: Measurement, ref: Reference) -> Command: ...


def _sat(v: float, M: float) -> float:
    """sat of (11): M sat(v / M)."""
    return M if v > M else (-M if v < -M else v)


class EhgoController:
    """Base of EHGO-RLS-DI and EHGO-FL (not used directly). airframe: offboard.airframe.Airframe
    (nominal m, I, g); gains: offboard.control.gains.Gains; dt: control period s."""

    name = "ehgo"
    n_rot_state = 0

    def __init__(self, airframe, gains: Gains, dt: float = 0.004) -> None:
        self.airframe = airframe
        self.gains = gains
        self.dt = float(dt)
        self.m = float(airframe.mass)
        self.g = float(airframe.g)
        self.inertia = tuple(float(v) for v in airframe.inertia)
        self.obs = Ehgo(gains.observer, self.m, self.g, self.inertia)
        self.substeps: int | None = None
        # longest step integrated (offboard.control.timing): MAX_STEP_PERIODS x dt, or dt when
        # the observer / DI cannot contract at that step; substeps are sized for it
        self.max_step = self.dt
        if gains.time == "discrete":
            self._size_steps()
        sat = gains.saturation
        # saturation.torque: airframe -- the torque the rotors can give at hover (N m per axis).
        # Applying more is a fiction the observer would book as disturbance and wind up on
        # (on PX4 SITL an unclamped yaw command grew to 8 N m against 0.2 N m of authority).
        self._tau_max: tuple[float, float, float] | None = None
        if sat.torque == "airframe":
            from offboard.allocation import Normalizer

            self._tau_max = tuple(float(v) for v in Normalizer(airframe).torque_scale)
        self._Mv, self._Msx, self._Mr, self._Mst = sat.velocity, sat.sigma_X, sat.rate, \
            sat.sigma_Theta
        self._kx1, self._kx2 = gains.kx1, gains.kx2
        self._kt1, self._kt2 = gains.k_theta1, gains.k_theta2
        self._kp1, self._kp2 = gains.k_psi
        self._velocity_output = gains.observer.uses_velocity
        self._vel_axes = self.obs.velocity_axes()
        self._t_last: float | None = None  # vehicle time of the last update, s

    def _size_steps(self) -> None:
        try:
            self.max_step = MAX_STEP_PERIODS * self.dt
            self.substeps = check_discrete(self.gains, self.airframe, self.max_step)
        except ConfigError:
            self.max_step = self.dt
            self.substeps = check_discrete(self.gains, self.airframe, self.dt)

    def _clamp(self, tau) -> tuple[float, float, float]:
        m = self._tau_max
        if m is None:
            return tau
        return (_sat(tau[0], m[0]), _sat(tau[1], m[1]), _sat(tau[2], m[2]))

    # ------------------------------------------------------------ rotational-law hooks
    def _reset_rotational(self) -> None:
        """Reset the rotational law's own state."""

    def _rot_state(self) -> list[float]:
        return []

    def _torque_discrete(self, a, B, ang, h) -> tuple[float, float, float]:
        """Advance the rotational law by h s (one period); return the torque to apply (N m).
        a = F_Theta1 + sigma^_s - f_r (rad/s^2), B = B_d row-major, ang = (phi, theta)."""
        raise NotImplementedError

    def _torque_continuous(self, a, B, ang, rot) -> tuple[tuple[float, float, float], list]:
        """Torque (N m) and the derivative of the rotational state `rot` at this instant."""
        raise NotImplementedError

    def _extra_estimates(self, rot: np.ndarray) -> dict[str, np.ndarray]:
        """Named views of the rotational state (a numpy view into one flat array)."""
        return {}

    # ------------------------------------------------------------ measurement access
    def _outputs(self, meas: Measurement) -> tuple[list[float], list[float] | None]:
        """y = (position, euler); yd = (velocity, Euler rates) when some axis group observes a
        measured velocity (NaN for a group that does not, so a misuse cannot go unnoticed)."""
        y = meas.position.tolist() + meas.euler.tolist()
        if not self._velocity_output:
            return y, None
        o = self.gains.observer
        need_v, need_w = o.output == "velocity", o.rotational_output == "velocity"
        if (need_v and meas.velocity is None) or (need_w and meas.body_rates is None):
            raise ConfigError(f"{self.gains.file}: observer.output: velocity needs "
                              "Measurement.velocity and Measurement.body_rates")
        v = meas.velocity.tolist() if need_v else [math.nan] * 3
        if need_w:
            w = meas.body_rates.tolist()
            rates = list(euler_rates(y[3], y[4], w[0], w[1], w[2]))
        else:
            rates = [math.nan] * 3
        return y, v + rates

    # ------------------------------------------------------------ shared equations
    def _laws(self, y, q1, q2, s, ref: Reference):
        """Translational law (12) and the rotational terms of (8)-(9) at one instant.
        Returns (u1, phi_v, theta_v, psi_r, a, B, (phi, theta)) where the rotational residual
        is F(U) = a + B U with a = F_Theta1(Theta^_s) + sigma^_Theta,s - f_r."""
        rp, rv, ra = ref.position.tolist(), ref.velocity.tolist(), ref.acceleration.tolist()
        Mv, Msx = self._Mv, self._Msx
        kx1, kx2 = self._kx1, self._kx2
        f = [0.0, 0.0, 0.0]
        for i in range(3):
            f[i] = (-kx1[i] * (y[i] - rp[i]) - kx2[i] * (_sat(q2[i], Mv) - rv[i])
                    + ra[i] - _sat(s[i], Msx))
        psi_r = float(ref.yaw)
        g = self.gains
        u1, phv, thv = invert(f[0], f[1], f[2], psi_r, self.m, self.g, g.min_lift, g.max_tilt)
        # rotational reference (9): measured angles, saturated estimated Euler rates
        Mr, Mst = self._Mr, self._Mst
        r3, r4, r5 = _sat(q2[3], Mr), _sat(q2[4], Mr), _sat(q2[5], Mr)
        kt1, kt2 = self._kt1, self._kt2
        epsi = (y[5] - psi_r + math.pi) % _TWO_PI - math.pi
        fr0 = -kt1 * (y[3] - phv) - kt2 * r3
        fr1 = -kt1 * (y[4] - thv) - kt2 * r4
        fr2 = -self._kp1 * epsi - self._kp2 * r5
        # nominal model at the (saturated) estimates, (8)
        phi, theta = q1[3], q1[4]
        if theta > THETA_GUARD:
            theta = THETA_GUARD
        elif theta < -THETA_GUARD:
            theta = -THETA_GUARD
        ixx, iyy, izz = self.inertia
        F1 = f_theta1(phi, theta, r3, r4, r5, ixx, iyy, izz)
        a = (F1[0] + _sat(s[3], Mst) - fr0, F1[1] + _sat(s[4], Mst) - fr1,
             F1[2] + _sat(s[5], Mst) - fr2)
        B = b_d(phi, theta, ixx, iyy, izz)
        return u1, phv, thv, psi_r, a, B, (phi, theta)

    def _command(self, u1, tau, phv, thv, psi_r, q1, q2, s, rot) -> Command:
        # body-rate setpoint: omega_sp = omega^ + t_r I^-1 (tau - omega^ x I omega^)
        Mr = self._Mr
        w = body_rates(q1[3], max(-THETA_GUARD, min(THETA_GUARD, q1[4])),
                       _sat(q2[3], Mr), _sat(q2[4], Mr), _sat(q2[5], Mr))
        wsp = rate_setpoint(w, tau, self.inertia, self.gains.rate_lookahead)
        flat = np.array([q1[0], q2[0], q1[1], q2[1], q1[2], q2[2], s[0], s[1], s[2],
                         q1[3], q2[3], q1[4], q2[4], q1[5], q2[5], s[3], s[4], s[5],
                         *tau, phv, thv, psi_r, *wsp, *rot])
        est = {"X_hat": flat[0:6], "sigma_X": flat[6:9], "Theta_hat": flat[9:15],
               "sigma_Theta": flat[15:18]}
        if rot:
            est.update(self._extra_estimates(flat[27:]))
        return Command(float(u1), flat[18:21], flat[21:24], flat[24:27], est)

    def _excite(self, u1: float, tau, exc: Excitation) -> tuple[float, tuple[float, ...]]:
        """An identification segment's excitation added to the command (u1 N, tau N m): the
        body-rate offset as the torque I dw / t_r, which the rates output turns back into
        exactly dw on omega_sp (and the actuator output sends as torque), the thrust offset
        as a fraction of u1. The observer is stepped with the excited command, so it does not
        book the excitation as disturbance. An axis with t_r = 0 has no torque equivalent
        and is not excited."""
        tr = self.gains.rate_lookahead
        out = tuple(t + (i * w / r if r > 0 else 0.0)
                    for t, i, w, r in zip(tau, self.inertia, exc.body_rates, tr, strict=True))
        return u1 * (1.0 + exc.thrust), out

    # ------------------------------------------------------------ Controller API
    def reset(self, meas: Measurement, ref: Reference) -> None:
        """Initialise the observer (from gains.initial if the file has it, e.g. Section 5,
        else from the measurement with zero rates and disturbances) and the rotational law."""
        ic = self.gains.initial
        if ic is not None:
            X, T = ic.X_hat, ic.Theta_hat
            q1 = [X[0], X[2], X[4], T[0], T[2], T[4]]
            q2 = [X[1], X[3], X[5], T[1], T[3], T[5]]
            s = [*ic.sigma_X, *ic.sigma_Theta]
        else:
            p, e = meas.position, meas.euler
            q1 = [float(v) for v in (*p, *e)]
            v = meas.velocity if meas.velocity is not None else (0.0, 0.0, 0.0)
            w = meas.body_rates if meas.body_rates is not None else (0.0, 0.0, 0.0)
            q2 = [float(v[0]), float(v[1]), float(v[2]),
                  *euler_rates(q1[3], q1[4], float(w[0]), float(w[1]), float(w[2]))]
            s = [0.0] * 6
        self.obs.set_state(q1, q2, s)
        self._reset_rotational()
        self._t_last = None

    def update(self, meas: Measurement, ref: Reference,
               applied: tuple[float, tuple[float, float, float]] | None = None) -> Command:
        """One control period: Measurement (position m, euler rad) and Reference -> Command.

        applied: the input the vehicle really gets over this period, (u1 N, tau (3,) N m),
        when it is not this controller's own (a shadow that is never flown, offboard.app.shadow);
        the observer is stepped with it instead of the computed command, so sigma books only
        what the model does not explain, not the difference between our command and the
        vehicle's. None (flying): the computed (clamped) command, as (26) assumes."""
        if self.substeps is None:  # a `time: continuous` file used discretely: check once now
            self._size_steps()
        h = sample_interval(meas.t, self._t_last, self.dt, self.max_step)
        self._t_last = float(meas.t)
        y, yd = self._outputs(meas)
        obs = self.obs
        for i in range(6):
            if self._vel_axes[i]:
                obs.q1[i] = y[i]
        q1, q2, s = obs.q1, obs.q2, obs.s
        u1, phv, thv, psi_r, a, B, ang = self._laws(y, q1, q2, s, ref)
        tau = self._clamp(self._torque_discrete(a, B, ang, h))
        if ref.excitation is not None:
            u1, tau = self._excite(u1, tau, ref.excitation)
        cmd = self._command(u1, tau, phv, thv, psi_r, q1, q2, s, self._rot_state())
        if applied is None:
            obs.step(h, y, yd, u1, tau)
        else:
            t0, t1, t2 = applied[1]  # applied: what the rotors gave, not clamped to our limit
            obs.step(h, y, yd, float(applied[0]), (float(t0), float(t1), float(t2)))
        return cmd

    # ------------------------------------------------------------ continuous form
    def initial_state(self) -> np.ndarray:
        """Flattened controller state after reset() (layout in the module docstring)."""
        q1, q2, s = self.obs.q1, self.obs.q2, self.obs.s
        return np.array(_pack(q1, q2, s) + self._rot_state())

    def derivative(self, t: float, xc, meas: Measurement, ref: Reference
                   ) -> tuple[np.ndarray, Command]:
        """d xc / dt of the continuous controller (3), (7)-(12), and the Command at (t, xc)."""
        x = xc.tolist() if isinstance(xc, np.ndarray) else [float(v) for v in xc]
        q1, q2, s = _unpack(x[:18])
        rot = x[18:]
        y, yd = self._outputs(meas)
        q1 = [y[i] if self._vel_axes[i] else q1[i] for i in range(6)]
        u1, phv, thv, psi_r, a, B, ang = self._laws(y, q1, q2, s, ref)
        tau, drot = self._torque_continuous(a, B, ang, rot)
        tau = self._clamp(tau)
        d1, d2, ds = self.obs.derivative(q1, q2, s, y, yd, u1, tau)
        ds = [d if self.obs.has_sigma(i) else 0.0 for i, d in enumerate(ds)]
        cmd = self._command(u1, tau, phv, thv, psi_r, q1, q2, s, rot)
        return np.array(_pack(d1, d2, ds) + list(drot)), cmd


def _pack(q1, q2, s) -> list[float]:
    return [q1[0], q2[0], q1[1], q2[1], q1[2], q2[2], s[0], s[1], s[2],
            q1[3], q2[3], q1[4], q2[4], q1[5], q2[5], s[3], s[4], s[5]]


def _unpack(x) -> tuple[list[float], list[float], list[float]]:
    q1 = [x[0], x[2], x[4], x[9], x[11], x[13]]
    q2 = [x[1], x[3], x[5], x[10], x[12], x[14]]
    s = [x[6], x[7], x[8], x[15], x[16], x[17]]
    return q1, q2, s
