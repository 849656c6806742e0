"""The pilot and PX4 stay in charge, on real PX4 SITL (SIH quad): a pilot's switch to Position
mode, a ground station's Hold and PX4's own geofence failsafe each end the app's authority for
good; a pilot-engaged flight (the pilot arms, takes off and switches to OFFBOARD) flies the
mission. The pilot is tools.pilot.Pilot on PX4's ground-station link; what the app sent is counted
at the vehicle, in PX4's ULog (vehicle_command, sim.command_log). Real time, ~1-2 min each.

Each flight boots its own PX4 (open_vehicle): sharing one boot was measured and is slower. PX4
is ready 5.4 s after start, while a takeover flight left in AUTO.LAND takes 10.7-11.7 s of PX4
time to disarm from 3 m; and after a joystick has been on, PX4 refuses to arm without one ("No
manual control input"), so the no-joystick flight could not follow a joystick one."""

from __future__ import annotations

import contextlib
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from app_support import assert_log_intact

from offboard.app.authority import End, Start, TakeoverKind
from offboard.app.flight import FlyOptions, fly
from offboard.px4_sitl import find_px4_sitl, sitl_params
from offboard.vehicles import VehicleKind, open_vehicle
from sim.command_log import AUTHORITY_COMMANDS, PILOT_SYSTEM, first, from_app, from_ulog
from tests.conftest import TEST_INSTANCES
from tools.pilot import Pilot

pytestmark = [pytest.mark.slow, pytest.mark.timeout(420)]

SWITCH_AT = 8.0  # s of OFFBOARD before the pilot acts
HOLD_FOR = 10.0  # s the vehicle must stay in the pilot's mode afterwards (the 10 s)
MAV_CMD_DO_SET_MODE = 176
#: PX4 SITL smooth-mission RMSe with the app's own (auto) start, px4_sih gains, docs/results.md
#: (0.111, 2026-12-17); a pilot start must be no worse, within run-to-run spread (~5 %)
AUTO_START_SMOOTH_TOTAL = 0.111


@contextlib.contextmanager
def _px4(tmp_path: Path, **params):
    if find_px4_sitl() is None:
        pytest.skip("no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")
    with open_vehicle(VehicleKind.PX4, tmp_path / "ulog", px4_instances=TEST_INSTANCES,
                      px4_params=sitl_params(params)) as v:
        yield v.px4


class FlightThread(threading.Thread):
    def __init__(self, opts: FlyOptions) -> None:
        super().__init__(daemon=True)
        self.opts, self.result, self.error = opts, None, None

    def run(self) -> None:
        import asyncio

        try:
            self.result = asyncio.run(fly(self.opts))
        except BaseException as e:  # noqa: BLE001 - re-raised in the test
            self.error = e


def _opts(sitl, tmp_path: Path, start: Start = Start.AUTO, mission: str = "square"
          ) -> FlyOptions:
    """square: 37 s of 1 m/s legs from 3 m (short; its 4 m legs leave a 1.5 m fence)."""
    return FlyOptions(url=sitl.offboard_url, mission=mission, output="rates",
                      airframe="px4_sih", gains="px4_sih", log_dir=str(tmp_path / "run"),
                      echo_events=False, start=start, fc_log=False)


def _events(tmp_path: Path) -> str:
    """The flight's events so far (for a failure message)."""
    p = tmp_path / "run" / "events.txt"
    return p.read_text()[-3000:] if p.exists() else "(no events.txt)"


def _offboard_for(pilot: Pilot, seconds: float, timeout: float) -> bool:
    t_end = time.monotonic() + timeout
    since = None
    while time.monotonic() < t_end:
        if pilot.mode == "OFFBOARD":
            since = since or time.monotonic()
            if time.monotonic() - since >= seconds:
                return True
        else:
            since = None
        time.sleep(0.05)
    return False


def _stay(pilot: Pilot, fl: FlightThread, seconds: float) -> set[str]:
    modes = set()
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        modes.add(pilot.mode)
        assert fl.is_alive(), "the app ended while the vehicle was flying"
        time.sleep(0.05)
    return modes


def _app_commands_after_switch(sitl, t_after_mission: float = 0.0):
    """(the pilot's DO_SET_MODE, the app's authority commands after it), from PX4's ULog."""
    sitl.stop()
    cmds = from_ulog(sitl.newest_ulog())
    switch = first(cmds, source_system=PILOT_SYSTEM, commands=[MAV_CMD_DO_SET_MODE])
    assert switch is not None, [c.name for c in cmds]
    app = from_app(cmds, since=switch.t, commands=AUTHORITY_COMMANDS)
    before = from_app(cmds, until=switch.t, commands=AUTHORITY_COMMANDS)
    return switch, app, before


def _check_takeover(res, mode: str, kind: TakeoverKind) -> None:
    assert res.end is End.TAKEOVER and res.takeover is not None, (res.end, res.failsafe)
    assert res.takeover.kind is kind and res.takeover.mode == mode, res.takeover
    msgs = [m for _, m in res.events]
    assert any(res.takeover.describe() in m for m in msgs), msgs
    d = json.loads((Path(res.log).parent / "result.json").read_text())
    assert d["end"] == "takeover" and d["takeover"]["kind"] == kind.value
    log = assert_log_intact(res.log)
    yielded = log["phase"] == "yielded"
    assert yielded.sum() > 100 and np.all(np.isnan(log["thrust"][yielded]))


@pytest.mark.parametrize("mode,joystick,kind", [
    ("POSCTL", True, TakeoverKind.PILOT),
    ("AUTO.LOITER", False, TakeoverKind.GROUND_STATION),
])
def test_px4_pilot_takeover_is_final(tmp_path, mode, joystick, kind):
    with _px4(tmp_path) as sitl, Pilot.for_px4(sitl.instance) as pilot:
        assert pilot.wait_heartbeat(10.0)
        pilot.joystick(joystick)
        if joystick:
            time.sleep(3.0)  # PX4's arming checks settle once manual control appears (~1-3 s)
        fl = FlightThread(_opts(sitl, tmp_path))
        fl.start()
        assert _offboard_for(pilot, SWITCH_AT, 150.0), \
            f"never tracked: {pilot.mode}, {fl.error!r}\n{_events(tmp_path)}"
        assert pilot.set_mode(mode) == 0
        # PX4's GCS link says it with its 1 Hz HEARTBEAT
        assert pilot.wait_mode(mode, 2.0), (pilot.mode_changes[-4:], pilot.statustexts[-6:],
                                            pilot.manual_max_gap)
        modes = _stay(pilot, fl, HOLD_FOR)
        assert modes == {mode}, modes  # held: the app never took it back
        assert pilot.set_mode("AUTO.LAND") == 0
        fl.join(120.0)
        assert not fl.is_alive()
        if fl.error:
            raise fl.error
        switch, app_after, app_before = _app_commands_after_switch(sitl)
    assert app_after == [], app_after  # counted at the vehicle: nothing after the switch
    assert any(c.command == MAV_CMD_DO_SET_MODE for c in app_before)  # (the count can see it)
    _check_takeover(fl.result, mode, kind)


def test_px4_geofence_failsafe_is_yielded_to(tmp_path):
    """PX4 booted with Return as its fence action and no fence (the preflight check refuses a
    fence the mission does not fit in); 3 s into the mission a ground station sets a 1.5 m
    fence: the first leg breaches it, PX4's failsafe takes the vehicle (Hold, then Return); the
    app yields and commands nothing."""
    with _px4(tmp_path, GF_ACTION=3) as sitl, Pilot.for_px4(sitl.instance) as pilot:
        assert pilot.wait_heartbeat(10.0)
        fl = FlightThread(_opts(sitl, tmp_path))
        fl.start()
        assert _offboard_for(pilot, 3.0, 150.0), f"never tracked\n{_events(tmp_path)}"
        pilot.set_param_float("GF_MAX_HOR_DIST", 1.5)
        assert pilot.wait_mode("AUTO.RTL", 60.0), pilot.mode
        fl.join(200.0)
        assert not fl.is_alive()
        if fl.error:
            raise fl.error
        res = fl.result
        sitl.stop()
        cmds = from_ulog(sitl.newest_ulog())
    assert res.end is End.TAKEOVER and res.takeover is not None, (res.end, res.failsafe)
    assert res.takeover.kind is TakeoverKind.FAILSAFE, res.takeover
    assert res.takeover.mode in ("AUTO.LOITER", "AUTO.RTL"), res.takeover
    app = from_app(cmds, commands=AUTHORITY_COMMANDS)
    # the app's last command is its offboard start (DO_SET_MODE main mode 6): none after it
    assert app[-1].command == MAV_CMD_DO_SET_MODE and int(app[-1].params[1]) == 6, app[-1]
    msgs = [m for _, m in res.events]
    assert not any(m.startswith(("landing", "FAILSAFE", "offboard stop")) for m in msgs), msgs


def test_px4_pilot_engaged_flight(tmp_path):
    """The lab procedure: the pilot arms and takes off, the app streams hold setpoints, the
    pilot switches to OFFBOARD, the mission flies from there and ends in Hold for the pilot."""
    with _px4(tmp_path) as sitl, Pilot.for_px4(sitl.instance) as pilot:
        assert pilot.wait_heartbeat(10.0)
        pilot.joystick(True)
        time.sleep(3.0)  # the transmitter is on before the app starts (its preflight wants it)
        fl = FlightThread(_opts(sitl, tmp_path, start=Start.PILOT,
                                mission="hold_circle_hold_smooth"))
        fl.start()
        time.sleep(8.0)  # preflight (~4 s), then the app waits
        assert fl.is_alive(), (fl.error, _events(tmp_path))
        assert pilot.mode != "OFFBOARD" and not pilot.armed  # the app armed nothing
        assert pilot.arm() == 0
        assert pilot.takeoff(5.0) == 0
        # the mode before takeoff may be Hold too: see the takeoff first (HEARTBEAT at 1 Hz)
        assert pilot.wait_mode("AUTO.TAKEOFF", 10.0)
        assert pilot.wait_mode("AUTO.LOITER", 40.0)  # PX4's takeoff done: Hold
        time.sleep(3.0)
        assert fl.is_alive(), (fl.error, _events(tmp_path))
        assert pilot.set_mode("OFFBOARD") == 0  # the pilot's switch
        fl.join(200.0)
        assert not fl.is_alive()
        if fl.error:
            raise fl.error
        res = fl.result
        assert pilot.wait_mode("AUTO.LOITER", 5.0), pilot.mode  # left in Hold for the pilot
        assert pilot.armed
        assert pilot.set_mode("AUTO.LAND") == 0
        assert pilot.wait_armed(False, 60.0)
        sitl.stop()
        cmds = from_ulog(sitl.newest_ulog())
    assert res.end is End.COMPLETE, (res.end, res.failsafe)
    total = res.rmse["total"]
    assert total <= 1.2 * AUTO_START_SMOOTH_TOTAL, res.rmse
    app = from_app(cmds, commands=AUTHORITY_COMMANDS)
    # the app's only authority command: Hold at the end (MAVSDK's offboard stop: main 4, sub 3)
    assert [(c.command, int(c.params[1])) for c in app] == [(MAV_CMD_DO_SET_MODE, 4)], app
    msgs = [m for _, m in res.events]
    assert any(m.startswith("pilot switched to OFFBOARD") for m in msgs), msgs
