"""Control allocation: the mixer (28), its inverse, the PWM polynomial, MAVLink normalisation.

Rotor numbering and geometry (PX4 "Generic Quadcopter" quad-X numbering, FRD body frame,
rotor offset d = airframe.arm_length along body x AND y, as Section 6.3 states):

    rotor  position (x, y)   spin (seen from above)   sign of (u2, u3, u4) in f_i
      1    front-right (+d, +d)      CCW                 (-, +, +)   <- (28) exactly as printed
      2    rear-left   (-d, -d)      CCW                 (+, -, +)
      3    front-left  (+d, -d)      CW                  (+, +, -)
      4    rear-right  (-d, +d)      CW                  (-, -, -)

Each rotor pushes f_i (N) along -z body. Its moment about the centre of mass is
r_i x (0, 0, -f_i) = (-y_i f_i, x_i f_i, 0), and its reaction (drag) torque is +c f_i about body
z for a CCW rotor (a CCW rotor drags the body clockwise seen from above, which is +yaw in FRD)
and -c f_i for a CW rotor, with c = airframe.yaw_coefficient (m). Hence

    u1 = f1 + f2 + f3 + f4
    u2 = d (-f1 + f2 + f3 - f4)          roll, N m
    u3 = d ( f1 - f2 + f3 - f4)          pitch, N m
    u4 = c ( f1 + f2 - f3 - f4)          yaw, N m

and its exact inverse f_i = u1/4 + s2_i u2/(4d) + s3_i u3/(4d) + s4_i u4/(4c) with the signs of
the table. The paper prints (28) once "for i = 1..4" with the sign pattern (-, +, +); that is
the row of rotor 1 above, the other rows follow from the geometry. The signs match PX4's legacy
quad_x mixer table (roll -0.707, pitch +0.707, yaw +1 for motor 1, ...).

Saturation (PX4-like priority, airmode off): every rotor must stay in
[rotor_min_thrust, rotor_max_thrust].
  1. roll/pitch first: if the roll/pitch differential alone spans more than the rotor range,
     it is scaled down (direction kept) to fit exactly;
  2. collective second: the collective is shifted (never the roll/pitch part) so the
     roll/pitch-mixed rotors fit, i.e. thrust is given up (or added) before attitude authority;
  3. yaw last: the yaw differential is scaled by the largest k in [0, 1] that keeps every rotor
     inside the range with 1.-2. untouched.
Inside the limits the saturation is the identity, so wrench_to_rotors and rotors_to_wrench are
exact inverses there.

Normalisation (MAVLink actuator controls, group 0, as PX4 <= 1.13 and the bundled vehicle use
them): thrust_n = u1 / (4 rotor_max_thrust) in [0, 1]; roll/pitch/yaw in [-1, 1] are the torque
divided by the largest torque the mixer can produce about that axis at hover with the other
axes at zero, i.e. every rotor at f_h = m g / 4 moved by delta = min(f_h - f_min, f_max - f_h):
    tau_max = (4 d delta, 4 d delta, 4 c delta)  N m.
Sender (app) and receiver (vehicle) both use Normalizer, so this scale is one source of truth.
"""

from __future__ import annotations

import math

import numpy as np

from offboard.airframe import Airframe

#: Sign of (u2, u3, u4) in f_i for rotors 1..4 (rows), see the module docstring.
ROTOR_SIGNS = np.array(
    [
        [-1.0, +1.0, +1.0],  # 1 front-right CCW: (28) as printed
        [+1.0, -1.0, +1.0],  # 2 rear-left   CCW
        [+1.0, +1.0, -1.0],  # 3 front-left  CW
        [-1.0, -1.0, -1.0],  # 4 rear-right  CW
    ]
)
#: Rotor positions (x, y) in units of d, FRD body frame.
ROTOR_POSITIONS = np.array([[1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0]])
#: Spin direction seen from above: +1 CCW, -1 CW.
ROTOR_SPIN = np.array([1.0, 1.0, -1.0, -1.0])

#: PWM polynomial of Section 6.3 exactly as printed: M = G1 f^3 + G2 f^2 + G3 f + G4.
PAPER_PWM = (2.269e-7, -3.5e-3, 2.598e-3, 9.676e3)


def pwm_polynomial(f, coeffs) -> np.ndarray:
    """M = G1 f^3 + G2 f^2 + G3 f + G4 for rotor force(s) f (N), coefficients as given.

    Note on the printed constants (paper: G1 = 2.269e-7, G2 = -3.5e-3, G3 = 2.598e-3,
    G4 = 9.676e3): a PWM command for an ESC lives in about 1000-2000 us, so G4 = 9676 looks
    off by 10^1 (967.6 us would be a typical idle pulse). Worse, with f in newtons the f-terms
    contribute < 0.3 us over the whole thrust range, so the printed curve is flat whatever G4
    is; the other coefficients are likely garbled too (units or exponents). Decision: we
    evaluate the polynomial exactly as printed (config/airframes/paper_hw.yaml keeps the
    printed values visible) and use it only for display/logging. Nothing in the control path
    depends on it: PX4 (and the bundled vehicle) do their own thrust-to-PWM mapping.
    """
    g1, g2, g3, g4 = (float(c) for c in coeffs)
    f = np.asarray(f, dtype=float)
    return ((g1 * f + g2) * f + g3) * f + g4


def _floats3(v) -> tuple[float, float, float]:
    """Three plain floats from an ndarray or a sequence (tolist() avoids numpy scalars)."""
    a = v.tolist() if isinstance(v, np.ndarray) else v
    x, y, z = a
    return float(x), float(y), float(z)


class Mixer:
    """Mixer (28) for an X quadrotor: wrench (u1 N, tau N m) <-> 4 rotor forces (N)."""

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe
        self.d = float(airframe.arm_length)
        self.c = float(airframe.yaw_coefficient)
        self.f_min = float(airframe.rotor_min_thrust)
        self.f_max = float(airframe.rotor_max_thrust)
        # wrench = A @ f with wrench = (u1, u2, u3, u4); the rows of inv are (28) per rotor.
        scale = np.array([self.d, self.d, self.c])
        self.matrix = np.vstack([np.ones(4), (ROTOR_SIGNS * scale).T])
        self.inverse = np.hstack([np.full((4, 1), 0.25), ROTOR_SIGNS / (4.0 * scale)])
        self._k_rp = 1.0 / (4.0 * self.d)
        self._k_yaw = 1.0 / (4.0 * self.c)

    def wrench_to_rotors(self, thrust: float, torque, saturate: bool = True) -> np.ndarray:
        """Rotor forces (4,) N for collective thrust u1 (N, up) and torque (u2, u3, u4) N m.

        With saturate=True (default) the result lies in [rotor_min_thrust, rotor_max_thrust]
        with roll/pitch > collective > yaw priority (module docstring); with saturate=False it
        is (28) unclipped, the exact inverse of rotors_to_wrench."""
        # Plain floats: this runs every plant / autopilot step, where numpy's per-call
        # overhead (~18 us for the array version) would dominate.
        t0, t1, t2 = _floats3(torque)
        base = float(thrust) * 0.25
        r, p, y = t0 * self._k_rp, t1 * self._k_rp, t2 * self._k_yaw
        # Unrolled ROTOR_SIGNS: roll/pitch part and yaw part per rotor 1..4.
        rp = [p - r, r - p, r + p, -r - p]
        yaw = [y, y, -y, -y]
        if not saturate:
            return np.array([base + rp[0] + y, base + rp[1] + y, base + rp[2] - y,
                             base + rp[3] - y])
        lo, hi = self.f_min, self.f_max
        rp_min, rp_max = min(rp), max(rp)
        span = rp_max - rp_min
        if span > hi - lo:
            k = (hi - lo) / span
            rp = [v * k for v in rp]
            rp_min, rp_max = rp_min * k, rp_max * k
        # Shift collective so roll/pitch fit (upper bound applied last: if both bind, rp spans
        # exactly the range and the two bounds coincide).
        base = min(max(base, lo - rp_min), hi - rp_max)
        f = [base + v for v in rp]
        k = 1.0
        for fi, yi in zip(f, yaw, strict=True):
            if yi > 0.0 and fi + yi > hi:
                k = min(k, (hi - fi) / yi)
            elif yi < 0.0 and fi + yi < lo:
                k = min(k, (lo - fi) / yi)
        k = max(k, 0.0)
        return np.array([min(max(fi + k * yi, lo), hi) for fi, yi in zip(f, yaw, strict=True)])

    def rotors_to_wrench(self, f) -> tuple[float, np.ndarray]:
        """(u1 N, torque (3,) N m) produced by rotor forces f (4,) N."""
        w = self.matrix @ np.asarray(f, dtype=float).reshape(4)
        return float(w[0]), w[1:].copy()

    def saturate_wrench(self, thrust: float, torque) -> tuple[float, np.ndarray]:
        """The wrench the rotors can actually produce for a request (mix, saturate, unmix)."""
        return self.rotors_to_wrench(self.wrench_to_rotors(thrust, torque))

    def pwm(self, f) -> np.ndarray:
        """PWM polynomial of Section 6.3 with this airframe's G1..G4 (see pwm_polynomial)."""
        if self.airframe.pwm is None:
            raise ValueError(f"airframe {self.airframe.name!r} has no rotor.pwm coefficients")
        return pwm_polynomial(f, self.airframe.pwm)

    def max_torque_at_hover(self) -> np.ndarray:
        """Largest |torque| (3,) N m about each axis alone with every rotor near hover thrust."""
        f_h = self.airframe.mass * self.airframe.g / 4.0
        delta = max(min(f_h - self.f_min, self.f_max - f_h), 0.0)
        return 4.0 * delta * np.array([self.d, self.d, self.c])


def px4_torque_scale(airframe: Airframe) -> np.ndarray:
    """N m per unit of PX4-normalised torque (roll, pitch, yaw) on a quad X, as PX4's control
    allocator (v1.14+) maps it: the pseudo-inverse of the effectiveness matrix, with roll and
    pitch columns normalised to unit rms over half the rotors and yaw to a unit maximum
    (ControlAllocationPseudoInverse::updateControlAllocationMatrixScale). For four rotors at
    (+-d, +-d) that puts +-1/sqrt(2) on each rotor per unit roll or pitch and +-1 per unit yaw,
    so roll/pitch = 4 d f_max / sqrt(2) = 2 sqrt(2) d f_max and yaw = 4 c f_max.
    This is the torque PX4's rate loop produces per unit of its output (MC_*RATE_P etc. act on
    it), not the authority at hover (Normalizer.torque_scale / Mixer.max_torque_at_hover)."""
    d, c, f = float(airframe.arm_length), float(airframe.yaw_coefficient), float(
        airframe.rotor_max_thrust)
    return np.array([2.0 * math.sqrt(2.0) * d * f, 2.0 * math.sqrt(2.0) * d * f, 4.0 * c * f])


class Normalizer:
    """Thrust (N) / torque (N m) <-> normalised actuator controls, from the airframe limits.

    thrust_n = u1 / (4 rotor_max_thrust); torque_n = tau / Mixer.max_torque_at_hover().
    to_actuator and from_actuator are exact inverses inside the limits; outside, to_actuator
    clamps (thrust to [0, 1], torques to [-1, 1]) and from_actuator clamps its input first.
    NaN passes through unchanged so the caller's safety checks still see it."""

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe
        self.max_thrust = 4.0 * float(airframe.rotor_max_thrust)
        self.torque_scale = Mixer(airframe).max_torque_at_hover()
        self._scale = tuple(float(v) for v in self.torque_scale)
        if not np.all(self.torque_scale > 0):
            raise ValueError(f"airframe {airframe.name!r}: no torque authority at hover")

    def thrust_to_normalized(self, thrust: float) -> float:
        """Collective thrust u1 (N) -> PX4 normalised thrust in [0, 1] (clamped)."""
        return min(max(float(thrust) / self.max_thrust, 0.0), 1.0)

    def normalized_to_thrust(self, thrust_n: float) -> float:
        """PX4 normalised thrust in [0, 1] (clamped) -> collective thrust u1, N."""
        return min(max(float(thrust_n), 0.0), 1.0) * self.max_thrust

    def to_actuator(self, thrust: float, torque) -> np.ndarray:
        """(roll, pitch, yaw, thrust) (4,): torques in [-1, 1], thrust in [0, 1]."""
        # min(max(nan, .), .) keeps NaN (comparisons with NaN are false): deliberate.
        out = [min(max(v / sc, -1.0), 1.0)
               for v, sc in zip(_floats3(torque), self._scale, strict=True)]
        out.append(self.thrust_to_normalized(thrust))
        return np.array(out)

    def from_actuator(self, controls, pitch=None, yaw=None, thrust=None
                      ) -> tuple[float, np.ndarray]:
        """(u1 N, torque (3,) N m) from controls (roll, pitch, yaw, thrust) given as one
        sequence of 4 or as four numbers."""
        if pitch is None and yaw is None and thrust is None:
            c = np.asarray(controls, dtype=float).reshape(4)
        else:
            c = np.array([controls, pitch, yaw, thrust], dtype=float)
        tau = np.clip(c[:3], -1.0, 1.0) * self.torque_scale
        return self.normalized_to_thrust(c[3]), tau
