"""The app's MAVLink identity: system and component id (config/app/link.yaml), an onboard
computer (MAV_COMP_ID_ONBOARD_COMPUTER = 191) by default instead of MAVSDK's ground station.

MAVSDK 4's native binding offers `Configuration.create_with_component_type(COMPANION_COMPUTER)`,
which takes component 195 (MAV_COMP_ID_PATHPLANNER in common.xml); the explicit
`Configuration.create_manual(system_id, component_id, always_send_heartbeats=True)` gives the
documented onboard-computer id, and the heartbeat (MAV_TYPE_ONBOARD_CONTROLLER for a
non-GCS id) is what mavlink-router and QGC see.

Environment override for a run (tests, a second app on one bench): OFFBOARD_MAV_SYSID /
OFFBOARD_MAV_COMPID.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from offboard.config import CONFIG_DIR, ConfigError, Section

LINK_CONFIG = CONFIG_DIR / "app" / "link.yaml"
MAV_COMP_ID_ONBOARD_COMPUTER = 191
ENV_SYSID, ENV_COMPID = "OFFBOARD_MAV_SYSID", "OFFBOARD_MAV_COMPID"


@dataclass(frozen=True)
class Identity:
    """MAVLink system id (1..255) and component id (1..255) the app sends with."""

    system_id: int = 1
    component_id: int = MAV_COMP_ID_ONBOARD_COMPUTER


def log_download_max_time(path=LINK_CONFIG) -> float:
    """log_download_max_time (s) of config/app/link.yaml: the longest flight-log download the
    app starts after a flight (offboard.app.link.fc_log)."""
    return _read(path)[2]


def _read(path) -> tuple[int, int, float]:
    s = Section.from_file(path)
    sysid = int(s.number("system_id", 1, integer=True, min=1, max=255))
    compid = int(s.number("component_id", MAV_COMP_ID_ONBOARD_COMPUTER, integer=True, min=1,
                          max=255))
    max_time = float(s.number("log_download_max_time", 60.0, min=0.0))
    s.done()
    return sysid, compid, max_time


def load_identity(path=LINK_CONFIG, environ=None) -> Identity:
    """config/app/link.yaml, then the environment overrides. ConfigError on a bad value."""
    sysid, compid, _ = _read(path)
    env = os.environ if environ is None else environ
    for name in (ENV_SYSID, ENV_COMPID):
        v = env.get(name)
        if v is None:
            continue
        if not v.isdigit() or not 1 <= int(v) <= 255:
            raise ConfigError(f"{name}: expected an integer 1..255, got {v!r}")
        if name == ENV_SYSID:
            sysid = int(v)
        else:
            compid = int(v)
    return Identity(sysid, compid)


def identity_configuration(identity: Identity | None = None):
    """The MAVSDK Configuration for `identity` (default: load_identity())."""
    from mavsdk.asyncio import Configuration

    ident = identity or load_identity()
    return Configuration.create_manual(ident.system_id, ident.component_id, True)
