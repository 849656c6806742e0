"""EHGO-RLS-DI output-feedback quadrotor control (Lee, Seo, Lee, Boss, Choi).

Public API (stable names): Measurement, Reference, Command, build_controller, load_airframe,
load_gains, load_mission, ConfigError. See README.md and docs/library.md.
"""

from offboard.airframe import load_airframe
from offboard.config import ConfigError
from offboard.control import build_controller, load_gains
from offboard.mission import Mission, load_mission
from offboard.types import Command, Measurement, Reference

__all__ = ["Command", "ConfigError", "Measurement", "Mission", "Reference", "build_controller",
           "load_airframe", "load_gains", "load_mission"]
