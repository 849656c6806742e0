"""sim.plant.Plant seen as a ContinuousPlant (offboard/repro/continuous.py): the right-hand side
and exact (noise-free) outputs of ANY state vector, so a stiff solver can evaluate trial
states. The plant itself (quaternion rigid body, disturbances, B_d perturbation) is job 4's
sim/plant.py; nothing of its physics is repeated here."""

from __future__ import annotations

import numpy as np

from offboard import model
from offboard.rotation import euler_from_quat
from offboard.types import Measurement
from sim.plant import NX, Plant

N_RIGID = 13  # position, velocity, quaternion, body rates


class PlantAdapter:
    """Wrench-input plant for the continuous closed loop (Section 5 uses ideal wrench input).

    Only the 13 rigid-body states are integrated: the plant's 4 rotor-thrust states do nothing
    with a wrench input, and a state with no effect at all breaks scipy's finite-difference
    Jacobian (its step factor grows by 10x per evaluation until it overflows to inf)."""

    n = N_RIGID

    def __init__(self, airframe, env) -> None:
        if env.rotor_level:
            raise ValueError("the continuous reproduction uses the ideal wrench input; "
                             "rotor_level must be off")
        self.plant = Plant(airframe, env)
        self._u = np.zeros(4)
        self._x = np.zeros(NX)

    def initial_state(self, position, velocity, euler, euler_rates) -> np.ndarray:
        """State vector from the paper's initial conditions: position (NED m), velocity (NED
        m/s), Euler angles (rad) and Euler rates (rad/s; converted to body rates by Psi^-1)."""
        phi, theta, _ = (float(v) for v in euler)
        rates = model.body_rates(phi, theta, *(float(v) for v in euler_rates))
        return Plant.make_state(position, velocity, euler, rates)[:N_RIGID]

    def rhs(self, t: float, x: np.ndarray, thrust: float, torque: np.ndarray) -> np.ndarray:
        u = self._u
        u[0] = thrust
        u[1:] = torque
        self._x[:N_RIGID] = x
        return self.plant.derivative(t, self._x, u)[:N_RIGID]

    def measure(self, t: float, x: np.ndarray) -> Measurement:
        return Measurement(t, x[0:3], euler_from_quat(x[6:10]), x[3:6], x[10:13])

    @staticmethod
    def failure(t: float, x: np.ndarray) -> str | None:
        """Tilt beyond 90 deg (body z axis pointing up: R33 = 1 - 2 (qx^2 + qy^2) < 0) is a
        loss of control, as offboard.simulate counts it; the solver would crawl after it."""
        if 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8]) < 0.0:
            return "tilt beyond 90 deg (flipped over)"
        return None

    def disturbances(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = self.plant.disturbances(t)
        return d[:3], d[3:]

    @staticmethod
    def euler_rates(euler: np.ndarray, body_rates: np.ndarray) -> np.ndarray:
        """Theta_2 = Psi(Theta_1) omega, rad/s (for the Fig. 3 (h) panel)."""
        return np.array(model.euler_rates(float(euler[0]), float(euler[1]),
                                          *(float(v) for v in body_rates)))
