"""Extended high-gain observer (3)-(4) and its forward-Euler discretization (26).

Six decoupled axes (x, y, z, phi, theta, psi), each a chain (q1, q2, sigma):

    e = y - q1
    q1' = q2 + (a1/eps3) e
    q2' = F_n + sigma + (a2/eps3^2) e          F_n = F_X(Theta_1^, u1) or F_Theta(Theta^, tau)
    sigma' = (a3/eps3^3) e

Variants (gains file observer.order / observer.output, chosen per axis group: x, y, z and
phi, theta, psi may use different ones):
  order 3, output position  - the paper's EHGO (3): states and disturbance from y = q1.
  order 2, output position  - (q1, q2) from y = q1 with gains (a1/eps3, a2/eps3^2); no
                              disturbance estimate (sigma stays 0). Works from position and
                              attitude only (our reading of Section 6.4 for output feedback).
  order 2, output velocity  - (q2, sigma) from a measured q2 with gains (a1/eps3, a2/eps3^2):
                              the other reading of Section 6.4, where the Pixhawk EKF supplies
                              x2..psi2 (Section 6.2); q1 is the measurement itself.
A mixed set (order 3 position for x, y, z; order 2 velocity for phi, theta, psi) is what a real
PX4 wants: its EKF velocity wanders 0.15-0.25 m/s (std) away from both the derivative of its own
position and the ground truth, while its gyro rates are clean (see config/gains/px4_sih.yaml).

Section 6.4 prints "alpha_i2 = 0.074, alpha_i3 = 0.0001, alpha_i2 = 0.166, alpha_i3 = 0.0001"
with eps3 = 0.0012. We read it as one second-order polynomial per axis group: s^2 + 0.074 s +
0.0001 (translational) and s^2 + 0.166 s + 0.0001 (rotational); divided by eps3 the observer
poles are -1.15 and -60.5 1/s (translational), -0.50 and -138 1/s (rotational). The subscripts
"2, 3" fit the velocity reading (the q2 and sigma rows of the third-order observer), so both
readings are implemented; see config/gains/paper_hw.yaml.

The yaw innovation is wrapped to [-pi, pi) so a yaw measurement crossing +-pi does not kick
the observer. The model is evaluated with |theta^| clamped below pi/2 - 0.1 so a peaking
estimate cannot make Psi (1/cos theta) blow up.
"""

from __future__ import annotations

import math

from offboard.control.gains import ObserverGains
from offboard.model import b_d, f_theta1, f_x

THETA_GUARD = math.pi / 2 - 0.1
_TWO_PI = 2.0 * math.pi


class Ehgo:
    """The observer's state (plain floats) and its continuous / discrete update.

    q1, q2, s: lists of 6 floats, axis order x, y, z, phi, theta, psi. Units: m, m/s, m/s^2
    for x..z; rad, rad/s, rad/s^2 for phi..psi. `mass` kg, `g` m/s^2, `inertia` kg m^2.
    """

    def __init__(self, gains: ObserverGains, mass: float, g: float, inertia) -> None:
        self.gains = gains
        self.order = gains.order
        self.velocity_output = gains.uses_velocity  # some axis group needs measured velocity
        self.m, self.gravity = float(mass), float(g)
        self.inertia = tuple(float(v) for v in inertia)
        e = gains.eps3
        self.L: list[tuple[float, ...]] = []
        self._third: list[bool] = []  # per axis: third-order (estimates sigma from position)
        self._vel: list[bool] = []  # per axis: observes a measured velocity
        for i in range(6):
            group = "translational" if i < 3 else "rotational"
            order, output = gains.group(group)
            a = gains.alpha_translational if i < 3 else gains.alpha_rotational
            self.L.append(tuple(a[j] / e ** (j + 1) for j in range(len(a))))
            self._third.append(order == 3)
            self._vel.append(output == "velocity")
        self.q1 = [0.0] * 6
        self.q2 = [0.0] * 6
        self.s = [0.0] * 6

    def set_state(self, q1, q2, s) -> None:
        self.q1 = [float(v) for v in q1]
        self.q2 = [float(v) for v in q2]
        # an axis without a disturbance estimate keeps sigma at 0
        self.s = [float(v) if (self._third[i] or self._vel[i]) else 0.0
                  for i, v in enumerate(s)]

    def has_sigma(self, i: int) -> bool:
        """Axis i (0..5) estimates a disturbance."""
        return self._third[i] or self._vel[i]

    def velocity_axes(self) -> list[bool]:
        """Per axis: q1 is the measurement itself (velocity-output observer)."""
        return list(self._vel)

    def nominal(self, q1, q2, u1: float, tau) -> list[float]:
        """F_X(Theta_1^, u1) and F_Theta(Theta^, tau) of (2) at the estimates (6 floats)."""
        phi, theta, psi = q1[3], q1[4], q1[5]
        if theta > THETA_GUARD:
            theta = THETA_GUARD
        elif theta < -THETA_GUARD:
            theta = -THETA_GUARD
        ax, ay, az = f_x(phi, theta, psi, u1, self.m, self.gravity)
        ixx, iyy, izz = self.inertia
        r0, r1, r2 = f_theta1(phi, theta, q2[3], q2[4], q2[5], ixx, iyy, izz)
        B = b_d(phi, theta, ixx, iyy, izz)
        t0, t1, t2 = tau[0], tau[1], tau[2]
        return [ax, ay, az,
                r0 + B[0] * t0 + B[1] * t1 + B[2] * t2,
                r1 + B[4] * t1 + B[5] * t2,
                r2 + B[7] * t1 + B[8] * t2]

    def derivative(self, q1, q2, s, y, yd, u1: float, tau
                   ) -> tuple[list[float], list[float], list[float]]:
        """Right-hand side of (3): (q1', q2', sigma'). y: measured (position, euler);
        yd: measured (velocity, Euler rates), used only by the velocity-output variant."""
        Fn = self.nominal(q1, q2, u1, tau)
        d1, d2, ds = [0.0] * 6, [0.0] * 6, [0.0] * 6
        L = self.L
        for i in range(6):
            li = L[i]
            if self._vel[i]:
                e = yd[i] - q2[i]
                d1[i] = yd[i]
                d2[i] = Fn[i] + s[i] + li[0] * e
                ds[i] = li[1] * e
                continue
            e = y[i] - q1[i]
            if i == 5:
                e = (e + math.pi) % _TWO_PI - math.pi
            d1[i] = q2[i] + li[0] * e
            if self._third[i]:
                d2[i] = Fn[i] + s[i] + li[1] * e
                ds[i] = li[2] * e
            else:
                d2[i] = Fn[i] + li[1] * e
        return d1, d2, ds

    def step(self, T: float, y, yd, u1: float, tau) -> None:
        """One forward-Euler step (26) of period T s, in place, with the input applied over
        the period (u1 N, tau N m)."""
        d1, d2, ds = self.derivative(self.q1, self.q2, self.s, y, yd, u1, tau)
        q1, q2, s = self.q1, self.q2, self.s
        for i in range(6):
            q1[i] += T * d1[i]
            q2[i] += T * d2[i]
            s[i] += T * ds[i]
        for i in range(6):
            if self._vel[i]:
                q1[i] = y[i]
        # keep the yaw estimate in [-pi, pi) next to the wrapped measurement
        q1[5] = (q1[5] + math.pi) % _TWO_PI - math.pi
