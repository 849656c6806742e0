"""Records that flow through one control cycle.

Frames and units (everywhere in this project): world NED (x north, y east, z down), body FRD,
Euler angles ZYX as (phi, theta, psi) in rad, SI units. MAVSDK's degrees are converted only in
offboard/app/link/.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _vec3(v) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(3)
    return a


@dataclass
class Measurement:
    """What the controller is allowed to see (output feedback: position and attitude only).

    t: time, s. position: NED, m. euler: (phi, theta, psi), rad.
    velocity (NED, m/s) and body_rates (FRD, rad/s) are optional: the PX4-style cascade uses
    them, and so does the EHGO's velocity-output variant (gains paper_hw_ekf: the paper's
    hardware set, fed by the autopilot's EKF); the strict output-feedback gains never read them.
    """

    t: float
    position: np.ndarray
    euler: np.ndarray
    velocity: np.ndarray | None = None
    body_rates: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.position = _vec3(self.position)
        self.euler = _vec3(self.euler)
        if self.velocity is not None:
            self.velocity = _vec3(self.velocity)
        if self.body_rates is not None:
            self.body_rates = _vec3(self.body_rates)


@dataclass(frozen=True)
class Excitation:
    """An identification input added to the controller's command: body_rates (p, q, r) rad/s
    added to the body-rate setpoint (as the torque I omega / t_r it asks of the autopilot's
    rate loop, so the actuator output carries it too), thrust a fraction of the commanded
    collective thrust added to it (0.2: 20 % more)."""

    body_rates: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thrust: float = 0.0


@dataclass
class Reference:
    """Desired trajectory at one instant. position m, velocity m/s, acceleration m/s^2 (NED);
    yaw rad, yaw_rate rad/s, yaw_accel rad/s^2. excitation: None, or an Excitation an
    identification segment superposes on the controller's command (offboard.control.base)."""

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_accel: float = 0.0
    excitation: Excitation | None = None

    def __post_init__(self) -> None:
        self.position = _vec3(self.position)
        self.velocity = _vec3(self.velocity)
        self.acceleration = _vec3(self.acceleration)


@dataclass
class Command:
    """One controller output.

    thrust: collective thrust u1, N (positive = up, along -z body).
    torque: body torques (u2, u3, u4), N m (FRD).
    attitude: attitude setpoint (phi_v, theta_v, psi_r), rad.
    body_rates: body-rate setpoint (p, q, r), rad/s (for the "rates" output).
    estimates: observer/internal state for logging, e.g. {"X_hat": (6,), "sigma_X": (3,),
        "Theta_hat": (6,), "sigma_Theta": (3,), "P": (3, 3)}; keys are controller-specific.
    """

    thrust: float
    torque: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    estimates: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.torque = _vec3(self.torque)
        self.attitude = _vec3(self.attitude)
        self.body_rates = _vec3(self.body_rates)

    def is_finite(self) -> bool:
        vals = [np.asarray(self.thrust), self.torque, self.attitude, self.body_rates]
        vals += [np.asarray(v) for v in self.estimates.values()]
        return all(bool(np.all(np.isfinite(v))) for v in vals)
