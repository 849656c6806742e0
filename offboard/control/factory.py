"""build_controller(name, airframe, gains=None, dt=0.004) -> Controller.

Names: "ehgo-rls-di", "ehgo-fl" (this package, gains from config/gains/, default paper_hw),
"dob-csmc" and "pid" (baselines, imported lazily: offboard.control.dob_csmc.build and
offboard.control.pid.build(airframe, gains, dt)). `airframe` is an Airframe or a path / bare
name for load_airframe; `gains` a path / bare name or None for the controller's default file
(the EHGO controllers also take a loaded offboard.control.gains.Gains, e.g. a
dataclasses.replace()d one for a sweep).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from offboard.config import ConfigError

CONTROLLERS = ("ehgo-rls-di", "ehgo-fl", "dob-csmc", "pid")  # control laws of ours
#: what a flight can fly: ours, and "px4-native" (the autopilot's own position controller fed
#: the reference: offboard.control.px4_native; no offline form, it needs a real autopilot)
FLIGHT_CONTROLLERS = (*CONTROLLERS, "px4-native")
DEFAULT_GAINS = "paper_hw"
# What the flying commands (fly, demo, compare) use for the EHGO controllers when no --gains is
# given: the paper's hardware set as flown in Section 6.4, whose second-order EHGO observes
# (velocity, sigma) from the EKF's velocities (Section 6.2). Every PX4 streams them, and without
# the disturbance estimate (paper_hw) the vehicle sits ~0.35 m downwind in a 3.2 m/s wind.
FLIGHT_GAINS = "paper_hw_ekf"
EHGO_CONTROLLERS = ("ehgo-rls-di", "ehgo-fl")
_BASELINES = {"dob-csmc": "offboard.control.dob_csmc", "pid": "offboard.control.pid",
              "px4-native": "offboard.control.px4_native"}


def build_controller(name: str, airframe, gains=None, dt: float = 0.004):
    """Build a controller by name (see module docstring). Raises ConfigError (one line) for an
    unknown name, a baseline that is not installed, or a bad gains file."""
    if isinstance(airframe, (str, Path)):
        from offboard.airframe import load_airframe

        airframe = load_airframe(airframe)
    if name in EHGO_CONTROLLERS:
        from offboard.control.gains import Gains, load_gains

        g = gains if isinstance(gains, Gains) else load_gains(
            gains if gains is not None else DEFAULT_GAINS)
        if name == "ehgo-rls-di":
            from offboard.control.rls_di import EhgoRlsDi

            return EhgoRlsDi(airframe, g, dt)
        from offboard.control.ehgo_fl import EhgoFl

        return EhgoFl(airframe, g, dt)
    if name in _BASELINES:
        try:
            mod = importlib.import_module(_BASELINES[name])
        except ModuleNotFoundError as e:
            if e.name and _BASELINES[name].startswith(e.name):
                raise ConfigError(f"controller '{name}' not available (module "
                                  f"{_BASELINES[name]} is not installed)") from None
            raise
        return mod.build(airframe, gains, dt)
    raise ConfigError(f"controller: unknown controller {name!r}; expected one of "
                      f"{', '.join(FLIGHT_CONTROLLERS)}")
