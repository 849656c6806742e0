"""DOB-CSMC baseline: disturbance-observer-based continuous sliding-mode control.

The paper benchmarks against "DOB-CSMC" (its reference [4]: a disturbance observer with
continuous sliding-mode control for matched and mismatched uncertainty) but prints neither the
law nor its gains, and our copy has no reference list. We implement the standard form of that
family, per channel of the paper's model (2), and say exactly what it is:

Plant channels (nominal model, offboard.model), i in {x, y, z} and j in {phi, theta, psi}:
    x_i'' = F_Xn,i(Theta, u1) + sigma_i            F_Xn = -(R e3) u1 / m + g e3
    Theta_j'' = F_Theta1,j(Theta, omega) + (B_d tau)_j + sigma_j,   B_d = Psi I^-1

Disturbance observer (output feedback: position and Euler angles only, no velocity or body
rate is read): a linear extended-state observer per channel, the disturbance observer of
Gao's bandwidth parameterisation (Z. Gao, "Scaling and bandwidth-parameterization based
controller tuning", ACC 2003; used as a DOB in S. Li, J. Yang, W.-H. Chen, X. Chen,
"Disturbance Observer-Based Control", CRC 2014, ch. 3), with y the measured output:
    y1_hat' = y2_hat + 3 w (y - y1_hat)
    y2_hat' = f_n + b_n u + d_hat + 3 w^2 (y - y1_hat)
    d_hat'  = w^3 (y - y1_hat)
where f_n + b_n u is the nominal channel acceleration with the applied input and the measured
attitude, and w the observer bandwidth (rad/s; all three poles at -w).

Continuous sliding-mode control (Slotine & Li, "Applied Nonlinear Control", 1991, sec. 7.2:
boundary-layer SMC; disturbance compensation in the surface dynamics as in J. Yang, S. Li,
X. Yu, "Sliding-mode control for systems with mismatched uncertainties via a disturbance
observer", IEEE TIE 60(1), 2013):
    e = y - y_r,  e' = y2_hat - y_r',  s = e' + lambda e
    a_des = y_r'' - lambda e' - k s - eta sat(s / phi) - sat_D(d_hat)
so that, with d_hat = d, s' = -k s - eta sat(s / phi) (continuous: no chattering; inside the
boundary layer the closed loop has poles -lambda and -(k + eta / phi)).
  Translational: a_des (NED, m/s^2) is the specific force F_Xn(Theta_v, u1) to realise,
    inverted exactly as the paper's (12) (offboard.control.translational.invert: theta_v
    first, phi_v uses it), with f_z - g capped at -min_lift, tilt limited to max_tilt and u1
    to [0, 4 rotor_max_thrust].
  Rotational: reference (phi_v, theta_v, psi_r) with zero reference rates for phi_v, theta_v
    (as the paper's (9)) and (yaw_rate, yaw_accel) for psi; torque by inverting the nominal
    input Jacobian: tau = B_d^-1 (a_des - F_Theta1(Theta, omega_hat)),
    omega_hat = Psi^-1 Theta2_hat. The nominal B_d is used as is: an input-Jacobian
    perturbation shows up only as extra "disturbance" for the DOB to absorb.

update() is the forward-Euler discretisation of the same equations (as the paper's (26)):
observer advanced from the previous sample with the new measurement and the previously
applied input, then the law evaluated on the updated estimates. derivative() gives the
continuous right-hand side of the 18 observer states for the Section 5 reproduction.

Gains: config/controllers/dob-csmc.yaml (ours, not the paper's; see that file).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard import model
from offboard.airframe import Airframe
from offboard.config import CONFIG_DIR, Section, resolve
from offboard.control.ehgo import THETA_GUARD
from offboard.control.timing import sample_interval
from offboard.control.translational import invert
from offboard.rotation import wrap_angle
from offboard.types import Command, Measurement, Reference

CONTROLLERS_DIR = CONFIG_DIR / "controllers"
DEFAULT_GAINS = CONTROLLERS_DIR / "dob-csmc.yaml"
N_STATE = 18  # 3 translational + 3 rotational channels x (output, rate, disturbance)


@dataclass(frozen=True)
class LoopGains:
    """Per-axis gains of one loop (arrays of 3): lam 1/s, k 1/s, eta accel units,
    phi rate units (boundary layer); bandwidth w rad/s; d_max accel units."""

    lam: tuple[float, float, float]
    k: tuple[float, float, float]
    eta: tuple[float, float, float]
    phi: tuple[float, float, float]
    bandwidth: float
    d_max: float


@dataclass(frozen=True)
class DobCsmcGains:
    translational: LoopGains
    rotational: LoopGains
    max_tilt: float  # rad
    min_lift: float  # m/s^2: f_z - g is capped at -min_lift in the inversion (12)
    rate_lookahead: tuple[float, float, float]  # s, roll, pitch, yaw
    source: str = ""


def _loop(s: Section) -> LoopGains:
    lam = tuple(s.vector("lambda", 3, positive=True))
    k = tuple(s.vector("k", 3))
    s.check("k", min(k) >= 0, f"expected gains >= 0, got {list(k)}")
    eta = tuple(s.vector("eta", 3))
    s.check("eta", min(eta) >= 0, f"expected gains >= 0, got {list(eta)}")
    phi = tuple(s.vector("phi", 3, positive=True))
    w = s.number("observer_bandwidth", positive=True)
    d_max = s.number("disturbance_limit", positive=True)
    return LoopGains(lam, k, eta, phi, w, d_max)


def load_gains(path: str | Path | None = None, dt: float | None = None) -> DobCsmcGains:
    """Load and validate a DOB-CSMC gains file (path or bare name in config/controllers/).

    With dt given, also checks that the forward-Euler observer is stable at that period
    (bandwidth * dt < 1, a margin inside the exact limit 2 of the triple pole)."""
    p = resolve(path or DEFAULT_GAINS, CONTROLLERS_DIR)
    s = Section.from_file(p)
    s.string("name", "dob-csmc", choices=["dob-csmc"])
    ts = s.section("translational")
    trans = _loop(ts)
    max_tilt = ts.number("max_tilt", 1.2, positive=True, max=1.4)
    min_lift = ts.number("min_lift", 1.0, min=0.0)
    ts.done()
    rs = s.section("rotational")
    rot = _loop(rs)
    rs.done()
    t_r = tuple(s.vector("rate_lookahead", 3, [0.05, 0.05, 0.05]))
    s.check("rate_lookahead", min(t_r) >= 0, f"expected numbers >= 0 s, got {list(t_r)}")
    source = s.string("source", "")
    s.done()
    if dt is not None:
        for key, lg in (("translational", trans), ("rotational", rot)):
            if lg.bandwidth * dt >= 1.0:
                raise s.error(f"{key}.observer_bandwidth",
                              f"expected observer_bandwidth * T < 1 for T = {dt} s "
                              f"(forward-Euler observer would not be stable), got "
                              f"{lg.bandwidth:g}")
    return DobCsmcGains(trans, rot, max_tilt, min_lift, t_r, source)


def _guard(theta: float) -> float:
    """Keep pitch off +-pi/2 where Psi and B_d are singular (same guard as the EHGO)."""
    return min(max(theta, -THETA_GUARD), THETA_GUARD)


class DobCsmc:
    """DOB-CSMC controller (see module docstring). Controller protocol of offboard.control."""

    name = "dob-csmc"

    def __init__(self, airframe: Airframe, gains: DobCsmcGains, dt: float = 0.004) -> None:
        self.airframe = airframe
        self.gains = gains
        self.dt = float(dt)
        self.m = float(airframe.mass)
        self.g = float(airframe.g)
        self.inertia = np.asarray(airframe.inertia, dtype=float)
        self._inertia = tuple(float(v) for v in self.inertia)
        self.u1_max = float(airframe.max_total_thrust)
        self._x = np.zeros(N_STATE)
        self._u1 = self.m * self.g
        self._tau = np.zeros(3)
        self._t: float | None = None

    # -- state layout: [trans (3, 3) rows x,y,z of (pos, vel, d); rot (3, 3) rows phi,theta,psi]
    @staticmethod
    def _split(xc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(xc, dtype=float)
        return x[:9].reshape(3, 3), x[9:].reshape(3, 3)

    def reset(self, meas: Measurement, ref: Reference) -> None:
        """Estimates start at the measured position / attitude, zero rates and disturbances;
        the stored input is hover thrust and zero torque."""
        tr = np.zeros((3, 3))
        ro = np.zeros((3, 3))
        tr[:, 0] = meas.position
        ro[:, 0] = meas.euler
        self._x = np.concatenate([tr.ravel(), ro.ravel()])
        self._u1 = self.m * self.g
        self._tau = np.zeros(3)
        self._t = float(meas.t)

    def initial_state(self) -> np.ndarray:
        return self._x.copy()

    # -- the law (scalar floats: numpy's per-call overhead would dominate at 250 Hz) ---------
    def _law(self, xc, meas: Measurement, ref: Reference) -> Command:
        tg, rg = self.gains.translational, self.gains.rotational
        x = xc.tolist() if isinstance(xc, np.ndarray) else [float(v) for v in xc]
        pos, eul = meas.position.tolist(), meas.euler.tolist()
        phi, theta = eul[0], _guard(eul[1])

        # Translational CSMC -> desired acceleration f -> (u1, phi_v, theta_v) by (12).
        rpos, rvel, racc = (ref.position.tolist(), ref.velocity.tolist(),
                            ref.acceleration.tolist())
        f = [0.0, 0.0, 0.0]
        s_all = [0.0] * 6
        for i in range(3):
            e = pos[i] - rpos[i]
            de = x[3 * i + 1] - rvel[i]
            s = de + tg.lam[i] * e
            d = min(max(x[3 * i + 2], -tg.d_max), tg.d_max)
            sat = min(max(s / tg.phi[i], -1.0), 1.0)
            f[i] = (racc[i] - tg.lam[i] * de - tg.k[i] * s
                    - tg.eta[i] * sat - d)
            s_all[i] = s
        psi_r = float(ref.yaw)
        u1, phi_v, theta_v = self._invert_translational(f, psi_r)

        # Rotational CSMC on Euler angles -> torque through the nominal input Jacobian.
        th_ref = (phi_v, theta_v, psi_r)
        dth_ref = (0.0, 0.0, float(ref.yaw_rate))
        ddth_ref = (0.0, 0.0, float(ref.yaw_accel))
        rates = (x[10], x[13], x[16])
        a = [0.0, 0.0, 0.0]
        for j in range(3):
            e = wrap_angle(eul[j] - th_ref[j])
            de = rates[j] - dth_ref[j]
            s = de + rg.lam[j] * e
            d = min(max(x[9 + 3 * j + 2], -rg.d_max), rg.d_max)
            sat = min(max(s / rg.phi[j], -1.0), 1.0)
            a[j] = ddth_ref[j] - rg.lam[j] * de - rg.k[j] * s - rg.eta[j] * sat - d
            s_all[3 + j] = s
        ixx, iyy, izz = self._inertia
        drift = model.f_theta1(phi, theta, *rates, ixx, iyy, izz)
        tau = model.b_d_solve(phi, theta, ixx, iyy, izz,
                              a[0] - drift[0], a[1] - drift[1], a[2] - drift[2])

        # Body-rate setpoint of the contract: omega + t_r I^-1 (tau - omega x I omega).
        rates_sp = model.rate_setpoint(model.body_rates(phi, theta, *rates), tau,
                                       self._inertia, self.gains.rate_lookahead)
        xa = np.asarray(xc, dtype=float)
        est = {
            "X_hat": xa[[0, 1, 3, 4, 6, 7]],  # (x1, x2, y1, y2, z1, z2)
            "sigma_X": xa[[2, 5, 8]],
            "Theta_hat": xa[[9, 10, 12, 13, 15, 16]],  # (phi1, phi2, theta1, theta2, ...)
            "sigma_Theta": xa[[11, 14, 17]],
            "s": np.array(s_all),
        }
        return Command(u1, tau, th_ref, rates_sp, est)

    def _invert_translational(self, f, psi: float) -> tuple[float, float, float]:
        """(12) via offboard.control.translational.invert (theta_v first, phi_v uses it):
        u1, phi_v, theta_v realising the NED acceleration f at yaw psi, f_z - g capped at
        -min_lift, tilt limited to max_tilt; u1 then limited to [0, 4 rotor_max_thrust]."""
        g = self.gains
        u1, phi_v, theta_v = invert(f[0], f[1], f[2], psi, self.m, self.g, g.min_lift,
                                    g.max_tilt)
        return min(max(u1, 0.0), self.u1_max), phi_v, theta_v

    # -- observer -----------------------------------------------------------------------------
    def _observer_rhs(self, xc, meas: Measurement, u1: float, tau) -> np.ndarray:
        """d/dt of the 18 ESO states for the applied input (u1 N, tau N m)."""
        tg, rg = self.gains.translational, self.gains.rotational
        x = xc.tolist() if isinstance(xc, np.ndarray) else [float(v) for v in xc]
        pos, eul = meas.position.tolist(), meas.euler.tolist()
        phi, theta, psi = eul[0], _guard(eul[1]), eul[2]
        ixx, iyy, izz = self._inertia
        acc_t = model.f_x(phi, theta, psi, float(u1), self.m, self.g)
        rates = (x[10], x[13], x[16])
        drift = model.f_theta1(phi, theta, *rates, ixx, iyy, izz)
        bd = model.b_d(phi, theta, ixx, iyy, izz)
        t0, t1, t2 = float(tau[0]), float(tau[1]), float(tau[2])
        acc_r = (drift[0] + bd[0] * t0 + bd[1] * t1 + bd[2] * t2,
                 drift[1] + bd[3] * t0 + bd[4] * t1 + bd[5] * t2,
                 drift[2] + bd[6] * t0 + bd[7] * t1 + bd[8] * t2)
        out = [0.0] * N_STATE
        w = tg.bandwidth
        for i in range(3):
            k = 3 * i
            innov = pos[i] - x[k]
            out[k] = x[k + 1] + 3.0 * w * innov
            out[k + 1] = acc_t[i] + x[k + 2] + 3.0 * w * w * innov
            out[k + 2] = w * w * w * innov
        w = rg.bandwidth
        for j in range(3):
            k = 9 + 3 * j
            innov = wrap_angle(eul[j] - x[k])
            out[k] = x[k + 1] + 3.0 * w * innov
            out[k + 1] = acc_r[j] + x[k + 2] + 3.0 * w * w * innov
            out[k + 2] = w * w * w * innov
        return np.array(out)

    def derivative(self, t: float, xc: np.ndarray, meas: Measurement,
                   ref: Reference) -> tuple[np.ndarray, Command]:
        """Continuous form: (d xc / dt, command) for observer state xc at time t."""
        cmd = self._law(xc, meas, ref)
        return self._observer_rhs(xc, meas, cmd.thrust, cmd.torque), cmd

    def update(self, meas: Measurement, ref: Reference) -> Command:
        """One control period: forward-Euler observer step with the new measurement and the
        previously applied input (step = measured time since the last sample, limited to
        [0, 2 dt] so a late sample cannot destabilise the explicit step), then the law."""
        h = sample_interval(meas.t, self._t, self.dt, 2.0 * self.dt)
        self._t = float(meas.t)
        if h > 0.0:
            self._x = self._x + h * self._observer_rhs(self._x, meas, self._u1, self._tau)
        cmd = self._law(self._x, meas, ref)
        self._u1, self._tau = cmd.thrust, cmd.torque.copy()
        return cmd


def build(airframe: Airframe, gains: str | Path | DobCsmcGains | None = None,
          dt: float = 0.004) -> DobCsmc:
    """Factory hook for offboard.control.build_controller("dob-csmc", ...); gains may be a
    loaded DobCsmcGains (e.g. with the autopilot's rate lookahead)."""
    return DobCsmc(airframe, gains if isinstance(gains, DobCsmcGains) else load_gains(gains, dt),
                   dt)
