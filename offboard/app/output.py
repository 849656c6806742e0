"""Output adapters: a controller Command -> one MAVSDK offboard setpoint.

"actuator": normalised (roll, pitch, yaw torque in [-1, 1], thrust in [0, 1]) through
    offboard.allocation.Normalizer -> SET_ACTUATOR_CONTROL_TARGET (bundled vehicle, PX4 <= 1.13).
"rates": Command.body_rates (rad/s; the link converts to deg/s) + normalised collective thrust
    -> SET_ATTITUDE_TARGET (current PX4). The controller fills body_rates with
    omega_sp = omega_hat + t_r I^-1 (tau - omega_hat x I omega_hat): the rate that, tracked by
    the autopilot's own rate loop with time constant ~t_r, produces the commanded torque
    (derivation in docs/px4.md, section "Rates output").

A setpoint is a (4,) array, so it can be logged, held and re-sent without knowing the mode.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from offboard.airframe import Airframe
from offboard.allocation import Normalizer
from offboard.types import Command

#: what our own controllers fly (position setpoints are for PX4's own controller, px4-native)
CONTROL_OUTPUTS = ("actuator", "rates")
OUTPUTS = (*CONTROL_OUTPUTS, "position")
class Output(Protocol):
    name: str
    columns: tuple[str, str, str, str]

    def convert(self, cmd: Command) -> np.ndarray: ...
    def neutral(self) -> np.ndarray: ...
    def send(self, link, setpoint: np.ndarray) -> None: ...


class ActuatorOutput:
    """Normalised torques + thrust (roll, pitch, yaw, thrust)."""

    name = "actuator"
    columns = ("sp_roll", "sp_pitch", "sp_yaw", "sp_thrust")

    def __init__(self, airframe: Airframe) -> None:
        self.norm = Normalizer(airframe)
        self.hover = self.norm.thrust_to_normalized(airframe.mass * airframe.g)

    def convert(self, cmd: Command) -> np.ndarray:
        return self.norm.to_actuator(cmd.thrust, cmd.torque)

    def neutral(self) -> np.ndarray:
        """Level hover thrust, zero torque: the pre-stream setpoint before the first command."""
        return np.array([0.0, 0.0, 0.0, self.hover])

    def send(self, link, setpoint: np.ndarray) -> None:
        link.send_actuator(setpoint)


class RatesOutput:
    """Body-rate setpoint (p, q, r rad/s) + normalised thrust."""

    name = "rates"
    columns = ("sp_p", "sp_q", "sp_r", "sp_thrust")

    def __init__(self, airframe: Airframe) -> None:
        self.norm = Normalizer(airframe)
        self.hover = self.norm.thrust_to_normalized(airframe.mass * airframe.g)

    def convert(self, cmd: Command) -> np.ndarray:
        return np.array([*np.asarray(cmd.body_rates, float), self.norm.thrust_to_normalized(
            cmd.thrust)])

    def neutral(self) -> np.ndarray:
        return np.array([0.0, 0.0, 0.0, self.hover])

    def send(self, link, setpoint: np.ndarray) -> None:
        link.send_rates(setpoint[:3], setpoint[3])


def followed_outputs(version: tuple[int, int, int] | None) -> tuple[str, ...]:
    """The outputs an autopilot with flight software `version` (major, minor, patch from
    AUTOPILOT_VERSION; None = not reported) actually follows in offboard mode.

    PX4 <= 1.13: actuator and rates; PX4 >= 1.14: rates only (its MAVLink handler of
    SET_ACTUATOR_CONTROL_TARGET is gone, and PX4 ACKs an actuator offboard start it then
    refuses: evidence in docs/px4.md, "Outputs PX4 follows"). Unknown version: rates only (fail
    closed). Position setpoints (px4-native) are followed by every PX4."""
    if version is not None and tuple(version[:2]) <= (1, 13):
        return ("actuator", "rates", "position")
    return ("rates", "position")


class PositionOutput:
    """Position + velocity + acceleration feed-forward + yaw for the autopilot's own position
    controller (SET_POSITION_TARGET_LOCAL_NED), taken from the px4-native Command's estimates."""

    name = "position"
    columns = ("sp_x", "sp_y", "sp_z", "sp_vx", "sp_vy", "sp_vz", "sp_ax", "sp_ay", "sp_az",
               "sp_yaw")

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe

    def convert(self, cmd: Command) -> np.ndarray:
        e = cmd.estimates
        if "position_sp" not in e:
            raise ValueError("position output needs the px4-native controller")
        return np.concatenate([e["position_sp"], e["velocity_sp"], e["acceleration_sp"],
                               e["yaw_sp"]])

    def neutral(self) -> np.ndarray:
        return np.full(10, np.nan)  # never sent: the loop sends only converted setpoints

    def send(self, link, setpoint: np.ndarray) -> None:
        if np.all(np.isfinite(setpoint)):
            link.send_position(setpoint[0:3], setpoint[3:6], setpoint[6:9], setpoint[9])


def make_output(name: str, airframe: Airframe) -> Output:
    if name == "actuator":
        return ActuatorOutput(airframe)
    if name == "rates":
        return RatesOutput(airframe)
    if name == "position":
        return PositionOutput(airframe)
    raise ValueError(f"unknown output {name!r} (expected one of {', '.join(OUTPUTS)})")
