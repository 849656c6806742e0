"""Minimal stand-ins for sim/plant.py and sim/autopilot.py with the same interfaces.

The vehicle uses them only when the real modules are missing (early development, or a broken
checkout); `Vehicle.backend` says which ones run. They are deliberately simple: a rigid body
driven by a wrench with ground contact, and a mode/arming state machine with P/PD loops.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from offboard.airframe import Airframe
from offboard.types import Measurement


class CommandResult(enum.Enum):
    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


@dataclass
class RatesSetpoint:
    rates: np.ndarray
    thrust: float


@dataclass
class AttitudeSetpoint:
    q: np.ndarray
    thrust: float
    body_rates: np.ndarray | None = None


@dataclass
class ActuatorSetpoint:
    controls: np.ndarray


@dataclass
class PositionSetpoint:
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    yaw: float | None = None


@dataclass
class VehicleState:
    position: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray
    body_rates: np.ndarray
    on_ground: bool


@dataclass
class RotorCommand:
    rotor_thrust: np.ndarray | None = None
    thrust: float | None = None
    torque: np.ndarray | None = None


def _rot(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _euler(q):
    w, x, y, z = q
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([phi, theta, psi])


class Plant:
    """Rigid body, wrench input, explicit Euler substeps at 1 kHz, ground at z = 0."""

    def __init__(self, airframe: Airframe, env=None, rng_seed: int = 0) -> None:
        self.af = airframe
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)
        self.quaternion = np.array([1.0, 0, 0, 0])
        self.body_rates = np.zeros(3)
        self.on_ground = True

    def step(self, t, dt, thrust=None, torque=None, rotor_thrust=None):
        af = self.af
        thrust = 0.0 if thrust is None else float(thrust)
        torque = np.zeros(3) if torque is None else np.asarray(torque, float)
        n = max(1, int(math.ceil(dt / 0.001 - 1e-9)))
        h = dt / n
        J = af.inertia
        for _ in range(n):
            R = _rot(self.quaternion)
            acc = np.array([0, 0, af.g]) + R @ np.array([0, 0, -thrust / af.mass])
            w = self.body_rates
            dw = (torque - np.cross(w, J * w)) / J
            self.velocity = self.velocity + h * acc
            self.position = self.position + h * self.velocity
            self.body_rates = w + h * dw
            p, q, r = self.body_rates
            qw, qx, qy, qz = self.quaternion
            dq = 0.5 * np.array([-qx * p - qy * q - qz * r, qw * p + qy * r - qz * q,
                                 qw * q - qx * r + qz * p, qw * r + qx * q - qy * p])
            self.quaternion = self.quaternion + h * dq
            self.quaternion /= np.linalg.norm(self.quaternion)
            self.on_ground = False
            if self.position[2] >= 0.0:
                self.position[2] = 0.0
                self.velocity[2] = min(self.velocity[2], 0.0)
                if thrust < af.mass * af.g:
                    self.velocity[:] = 0.0
                    self.body_rates[:] = 0.0
                    e = _euler(self.quaternion)
                    c, s = math.cos(e[2] / 2), math.sin(e[2] / 2)
                    self.quaternion = np.array([c, 0, 0, s])
                    self.on_ground = True

    def measurement(self, t) -> Measurement:
        return Measurement(t, self.position.copy(), _euler(self.quaternion),
                           self.velocity.copy(), self.body_rates.copy())


@dataclass
class Autopilot:
    """Modes, arming, offboard proof of life (2 Hz, 1 s) and loss failsafe; P/PD loops."""

    airframe: Airframe
    params: dict
    mode: str = "POSCTL"
    armed: bool = False
    stats: dict = field(default_factory=dict)

    def __post_init__(self):
        self._sp = None
        self._sp_times: list[float] = []
        self._texts: list[tuple[int, str]] = []
        self._hold = np.zeros(3)
        self._yaw = 0.0
        self._target_alt = 2.5
        self._land_t = None
        self._sp_t = -1e9
        self.failsafe = False

    def _p(self, k, d):
        return float(self.params.get(k, d))

    def arm(self, now, force=False):
        self.armed = True
        return CommandResult.ACCEPTED

    def disarm(self, now, force=False):
        self.armed = False
        return CommandResult.ACCEPTED

    def _proof(self, now):
        recent = [t for t in self._sp_times if now - t <= 1.0]
        return len(recent) >= 2

    def set_mode(self, now, mode):
        if mode == "OFFBOARD" and not self._proof(now):
            return CommandResult.TEMPORARILY_REJECTED
        if mode not in ("POSCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND"):
            return CommandResult.TEMPORARILY_REJECTED
        self._enter(mode)
        return CommandResult.ACCEPTED

    def _enter(self, mode):
        if mode in ("POSCTL", "AUTO.LOITER") and self._state is not None:
            self._hold = self._state.position.copy()
            self._yaw = _euler(self._state.quaternion)[2]
        self.mode = mode
        self.failsafe = False

    _state = None

    def takeoff(self, now, altitude=None):
        self._target_alt = self._p("MIS_TAKEOFF_ALT", 2.5) if altitude is None else altitude
        self.mode = "AUTO.TAKEOFF"
        if self._state is not None:
            self._hold = self._state.position.copy()
            self._hold[2] = -self._target_alt
        return CommandResult.ACCEPTED

    def land(self, now):
        self.mode = "AUTO.LAND"
        return CommandResult.ACCEPTED

    def offboard_setpoint(self, now, sp):
        self._sp = sp
        self._sp_times = [t for t in self._sp_times if now - t <= 1.0] + [now]
        self._sp_t = now

    def pop_status_texts(self):
        out, self._texts = self._texts, []
        return out

    def update(self, now, st: VehicleState) -> RotorCommand:
        self._state = st
        af = self.airframe
        J = af.inertia
        if not self.armed:
            return RotorCommand(thrust=0.0, torque=np.zeros(3))
        if self.mode == "OFFBOARD" and now - self._sp_t > self._p("COM_OF_LOSS_T", 1.0):
            self._texts.append((4, "Failsafe: offboard control lost, holding"))
            self._enter("AUTO.LOITER")
            self.failsafe = True
        hover = af.mass * af.g
        fmax = af.max_total_thrust
        if self.mode == "OFFBOARD" and isinstance(self._sp, RatesSetpoint):
            rates = np.asarray(self._sp.rates)
            thrust = self._sp.thrust * fmax
        elif self.mode == "OFFBOARD" and isinstance(self._sp, ActuatorSetpoint):
            c = np.asarray(self._sp.controls)
            return RotorCommand(thrust=c[3] * fmax, torque=c[:3] * np.array([1.0, 1.0, 0.2]))
        else:
            p, v = st.position, st.velocity
            target = self._hold.copy()
            if self.mode == "AUTO.LAND":
                target[2] = p[2] + 0.7
            if self.mode == "AUTO.TAKEOFF" and abs(p[2] - target[2]) < 0.1:
                self._enter("AUTO.LOITER")
            acc = 1.0 * (target - p) * 2 - 2.5 * v
            if self.mode == "AUTO.LAND":
                acc[2] = 3.0 * (0.7 - v[2])
                if st.on_ground:
                    self._land_t = self._land_t or now
                    if now - self._land_t > 1.0:
                        self.armed = False
                        self.mode = "AUTO.LOITER"
                        self._land_t = None
            fz = af.mass * (acc - np.array([0, 0, af.g]))
            thrust = float(min(np.linalg.norm(fz), fmax))
            b3 = -fz / max(np.linalg.norm(fz), 1e-6)
            R = _rot(st.quaternion)
            err = np.cross(R[:, 2], -b3)
            e_body = R.T @ err
            yaw_err = (self._yaw - _euler(st.quaternion)[2] + math.pi) % (2 * math.pi) - math.pi
            rates = np.clip(6.0 * e_body + np.array([0, 0, 2.0 * yaw_err]), -3, 3)
            if st.on_ground and self.mode != "AUTO.TAKEOFF":
                thrust = min(thrust, 0.5 * hover)
        w = st.body_rates
        torque = J * 20.0 * (rates - w) + np.cross(w, J * w)
        return RotorCommand(thrust=thrust, torque=torque)
