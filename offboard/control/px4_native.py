""""px4-native": the autopilot's own controller as a baseline, flown through the same app.

Not a controller of ours: each cycle it hands PX4's position controller (mc_pos_control ->
mc_att_control -> mc_rate_control) the mission reference -- position, velocity and
acceleration feed-forward and yaw -- as one SET_POSITION_TARGET_LOCAL_NED (offboard.app.output
PositionOutput). Everything else is the same flight as for our controllers: the same loop,
mission clock, safety monitor, log and RMSe, so the comparison is like for like.

The Command it returns is what the reference asks of the vehicle, for the log and the
not-following check: thrust m |g - a_z| and the attitude that produces the reference
acceleration (the inversion of (12) with f = x_r''), zero torque, zero body rates; the
reference itself is in estimates ("position_sp", "velocity_sp", "acceleration_sp", "yaw_sp").
"""

from __future__ import annotations

import numpy as np

from offboard.airframe import Airframe
from offboard.control.translational import invert
from offboard.types import Command, Measurement, Reference


class Px4Native:
    """Pass the mission reference to the autopilot's position controller (name "px4-native")."""

    name = "px4-native"

    def __init__(self, airframe: Airframe, dt: float = 0.004) -> None:
        self.airframe = airframe
        self.dt = float(dt)

    def reset(self, meas: Measurement, ref: Reference) -> None:
        """Nothing to reset: the autopilot holds the state."""

    def update(self, meas: Measurement, ref: Reference) -> Command:
        a = np.asarray(ref.acceleration, dtype=float)
        af = self.airframe
        u1, phi, theta = invert(float(a[0]), float(a[1]), float(a[2]), float(ref.yaw),
                                af.mass, af.g, 1.0, 1.2)
        return Command(
            thrust=u1, torque=np.zeros(3), attitude=np.array([phi, theta, float(ref.yaw)]),
            body_rates=np.zeros(3),
            estimates={"position_sp": np.array(ref.position, dtype=float),
                       "velocity_sp": np.array(ref.velocity, dtype=float),
                       "acceleration_sp": a.copy(), "yaw_sp": np.array([float(ref.yaw)])})


def build(airframe: Airframe, gains=None, dt: float = 0.004) -> Px4Native:
    """Factory hook for offboard.control.build_controller("px4-native", ...); no gains."""
    if gains is not None:
        from offboard.config import ConfigError

        raise ConfigError("--gains: px4-native has no gains of ours (it is PX4's own "
                          "position controller: tune it with PX4's MPC_* parameters)")
    return Px4Native(airframe, dt)
