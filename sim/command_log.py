"""Which commands a vehicle received, counted at the vehicle: who may still be in charge.

Both vehicles keep the record a test needs to assert "no mode, land, arm or takeoff command from
the app after the pilot's switch":
- the bundled vehicle logs every COMMAND_LONG / COMMAND_INT it handles (`Vehicle.command_log`,
  sim time, on which link, with the result it answered);
- PX4 logs every vehicle_command it acts on in its ULog (`from_ulog`): MAVLink commands arrive
  there with from_external = 1 and the sender's system / component id (mavlink_receiver.cpp);
  commander's and navigator's own commands (source system = the vehicle's, from_external 0)
  are left out unless asked for. Measured on PX4 SITL: the pilot's arm (400), takeoff (22) and
  DO_SET_MODE (176) each appear once with source 255/190, timestamps in PX4 boot time (s).

Times are the vehicle's clock (bundled: sim time s; PX4: boot time s, the ULog's), so anchor a
query on a command in the same log, e.g. the pilot's switch:

    cmds = from_ulog(px4.newest_ulog())
    switch = first(cmds, source_system=PILOT_SYSTEM, commands={MAV_CMD_DO_SET_MODE},
                   after=t_mission)
    assert select(cmds, since=switch.t, source_system=APP_SYSTEM,
                  commands=AUTHORITY_COMMANDS) == []
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as M

#: the simulated pilot's ids (tools/pilot.py)
PILOT_SYSTEM, PILOT_COMPONENT = 255, 190


def app_ids() -> tuple[int, int]:
    """(system, component) the app sends with (config/app/link.yaml, offboard.app.link.identity)."""
    from offboard.app.link.identity import load_identity

    ident = load_identity()
    return ident.system_id, ident.component_id


def from_app(cmds: Iterable[ReceivedCommand], **kw) -> list[ReceivedCommand]:
    """select() of the commands the app sent (its system and component id)."""
    sysid, compid = app_ids()
    return select(cmds, source_system=sysid, source_component=compid, **kw)

#: commands that take or use authority over the vehicle: mode changes, land / return / takeoff,
#: arm / disarm, loiter / reposition / mission start, termination
AUTHORITY_COMMANDS = frozenset({
    M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_NAV_LOITER_UNLIM,
    M.MAV_CMD_DO_REPOSITION, M.MAV_CMD_MISSION_START, M.MAV_CMD_DO_FLIGHTTERMINATION,
    M.MAV_CMD_DO_ORBIT,
})


@dataclass(frozen=True)
class ReceivedCommand:
    """One command as the vehicle received it. t: vehicle clock, s. params: param1..7 (for
    COMMAND_INT, x and y as the integers sent). link: 'offboard' / 'gcs' (bundled vehicle), None
    for PX4 (the ULog does not say). result: the MAV_RESULT answered (None if unknown)."""

    t: float
    source_system: int
    source_component: int
    command: int
    params: tuple[float, ...]
    link: str | None = None
    result: int | None = None

    @property
    def name(self) -> str:
        return command_name(self.command)


def command_name(command: int) -> str:
    """'MAV_CMD_DO_SET_MODE' for 176; the number as text for one pymavlink does not know."""
    e = M.enums["MAV_CMD"].get(int(command))
    return e.name if e is not None else str(command)


def select(cmds: Iterable[ReceivedCommand], *, since: float | None = None,
           until: float | None = None, source_system: int | None = None,
           source_component: int | None = None,
           commands: Iterable[int] | None = None) -> list[ReceivedCommand]:
    """The commands with since < t <= until (s, vehicle clock) from that sender, of those kinds
    (None: any)."""
    kinds = None if commands is None else frozenset(int(c) for c in commands)
    return [c for c in cmds
            if (since is None or c.t > since) and (until is None or c.t <= until)
            and (source_system is None or c.source_system == source_system)
            and (source_component is None or c.source_component == source_component)
            and (kinds is None or c.command in kinds)]


def first(cmds: Iterable[ReceivedCommand], *, after: float | None = None,
          **kw) -> ReceivedCommand | None:
    """The earliest command matching select(since=after, **kw), or None."""
    found = select(cmds, since=after, **kw)
    return min(found, key=lambda c: c.t) if found else None


def counts(cmds: Iterable[ReceivedCommand]) -> dict[tuple[int, int, str], int]:
    """{(source_system, source_component, command name): how many} (for a failure message)."""
    out: dict[tuple[int, int, str], int] = {}
    for c in cmds:
        k = (c.source_system, c.source_component, c.name)
        out[k] = out.get(k, 0) + 1
    return out


def from_ulog(path: str | Path, external_only: bool = True) -> list[ReceivedCommand]:
    """The vehicle_command topic of a PX4 ULog as ReceivedCommand rows, t = PX4 boot time s.
    external_only: only commands that came over MAVLink (from_external = 1)."""
    from offboard.ulog import load, topic

    try:
        d = topic(load(path, ["vehicle_command"]), "vehicle_command")
    except KeyError:
        return []  # no command at all was published
    out = []
    for i in range(len(d["t"])):
        if external_only and not int(d["from_external"][i]):
            continue
        params = tuple(float(d[f"param{k}"][i]) for k in range(1, 8))
        out.append(ReceivedCommand(float(d["t"][i]), int(d["source_system"][i]),
                                   int(d["source_component"][i]), int(d["command"][i]),
                                   params))
    return out
