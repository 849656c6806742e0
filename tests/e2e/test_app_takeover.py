"""The pilot and PX4 stay in charge (offboard/app/authority.py): a mode change the app did not ask
for ends the app's authority at once, on the bundled vehicle and on PX4 SITL. The pilot is
tools.pilot.Pilot, a second MAVLink client on the vehicle's ground-station link, as PX4 sees a
ground station with a joystick. Each test flies the real app through MAVSDK."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from app_support import assert_log_intact, fly_against, vehicle, wait_until

from offboard.app.authority import End, Start, TakeoverKind
from sim.command_log import AUTHORITY_COMMANDS, from_app
from tools.pilot import Pilot

pytestmark = pytest.mark.slow

#: 37 s of 1 m/s legs from 3 m: short to fly, and its 4 m legs leave a 1.5 m fence
MISSION = "square"
#: the pilot acts this far into the mission (s of vehicle time after OFFBOARD)
SWITCH_AT = 8.0
#: and the vehicle must stay in the pilot's mode at least this long afterwards (the issue's 10 s)
HOLD_FOR = 10.0


class FlightThread(threading.Thread):
    """The app's flight (fly_against) in a thread, so the test can act as the pilot."""

    def __init__(self, fn) -> None:
        super().__init__(daemon=True)
        self.fn, self.result, self.error = fn, None, None

    def run(self) -> None:
        try:
            self.result = self.fn()
        except BaseException as e:  # noqa: BLE001 - re-raised in the test
            self.error = e


def _tracking_for(ap, seconds: float, timeout: float) -> bool:
    """The bundled autopilot has been in OFFBOARD for `seconds` of sim time."""
    t0: list[float] = []

    def pred() -> bool:
        if ap.mode != "OFFBOARD":
            t0.clear()
            return False
        if not t0:
            t0.append(ap._last_t or 0.0)
        return (ap._last_t or 0.0) - t0[0] >= seconds

    return wait_until(pred, timeout, poll=0.02)


def _take_over_bundled(tmp_path: Path, mode: str, joystick: bool):
    with vehicle(gcs=True) as ep:
        ap = ep.vehicle.autopilot
        fl = FlightThread(lambda: fly_against(ep, tmp_path, mission=MISSION,
                                              controller="ehgo-rls-di", output="actuator"))
        with Pilot.for_bundled(ep) as pilot:
            assert pilot.wait_heartbeat(5.0)
            pilot.joystick(joystick)
            fl.start()
            ev = tmp_path / "run" / "events.txt"
            assert _tracking_for(ap, SWITCH_AT, 120.0), \
                f"never tracked: mode {ap.mode}\n{ev.read_text() if ev.exists() else ''}"
            n_sp = ap.stats["setpoints"]
            t_switch = ap._last_t
            assert pilot.set_mode(mode) == 0  # MAV_RESULT_ACCEPTED
            modes, setpoints = [], []
            # the pilot's mode must stay for HOLD_FOR s of vehicle time, the app silent
            while ap._last_t - t_switch < HOLD_FOR:
                modes.append(ap.mode)
                setpoints.append(ap.stats["setpoints"])
                time.sleep(0.02)
                assert fl.is_alive(), "the app ended while the vehicle was still flying"
            sp_after = ap.stats["setpoints"] - n_sp
            # the pilot lands; the app's run ends at the disarm
            assert pilot.set_mode("AUTO.LAND") == 0
            fl.join(120.0)
        assert not fl.is_alive()
        if fl.error:
            raise fl.error
        # counted at the vehicle: the app's commands after the pilot's switch (none), and
        # before it (its takeoff and offboard start: the count sees the app's commands)
        log = ep.vehicle.command_log
        after = from_app(log, since=t_switch, commands=AUTHORITY_COMMANDS)
        before = from_app(log, until=t_switch, commands=AUTHORITY_COMMANDS)
        assert after == [], after
        assert len(before) >= 3, before  # arm, takeoff, offboard start
        return fl.result, modes, setpoints, sp_after, ap


@pytest.mark.parametrize("mode,joystick,kind", [
    ("POSCTL", True, TakeoverKind.PILOT),
    ("AUTO.LOITER", False, TakeoverKind.GROUND_STATION),
])
def test_bundled_pilot_takeover_is_final(tmp_path, mode, joystick, kind):
    res, modes, setpoints, sp_after, ap = _take_over_bundled(tmp_path, mode, joystick)
    assert set(modes) == {mode}, sorted(set(modes))  # never taken back by the app
    # setpoints: at most the few in flight before the HEARTBEAT (10 Hz) reached the app, then
    # none (MAVSDK's own 20 Hz re-send stops when it sees the vehicle out of OFFBOARD)
    assert setpoints[-1] - setpoints[len(setpoints) // 3] == 0, (setpoints[0], setpoints[-1])
    assert sp_after < 250 * 1.0, sp_after
    assert res.end is End.TAKEOVER and res.takeover is not None
    assert res.takeover.kind is kind and res.takeover.mode == mode, res.takeover
    text = " ".join(m for _, m in res.events)
    assert f"{res.takeover.describe()}" in text
    after = [m for t, m in res.events if t >= res.takeover.t]
    assert not any(m.startswith(("landing", "offboard stop", "FAILSAFE")) for m in after), after
    d = json.loads((Path(res.log).parent / "result.json").read_text())
    assert d["end"] == "takeover" and d["takeover"]["mode"] == mode
    log = assert_log_intact(res.log)
    yielded = log["phase"] == "yielded"
    assert yielded.sum() > 100  # logging went on after the takeover
    assert np.all(np.isnan(log["thrust"][yielded]))  # and nothing was commanded
    assert not ap.armed


def test_bundled_pilot_engaged_flight_tracks_as_well_as_auto_start(tmp_path):
    """The lab procedure on the bundled vehicle: the pilot arms and takes off, the app only
    streams hold setpoints; the pilot's switch to OFFBOARD starts the mission, which ends in
    Hold for the pilot. Tracking no worse than the app's own start on the same mission."""
    mission = MISSION
    with vehicle(seed=3) as ep:
        auto = fly_against(ep, tmp_path / "auto", mission=mission, output="actuator")
    assert auto.end is End.COMPLETE, auto.failsafe
    with vehicle(gcs=True, seed=3) as ep:
        ap = ep.vehicle.autopilot
        fl = FlightThread(lambda: fly_against(ep, tmp_path / "pilot", mission=mission,
                                              output="actuator", start=Start.PILOT))
        with Pilot.for_bundled(ep) as pilot:
            assert pilot.wait_heartbeat(5.0)
            pilot.joystick(True)
            time.sleep(1.0)  # the transmitter is on before the app starts (its preflight wants it)
            fl.start()
            time.sleep(6.0)  # preflight, then the app waits
            assert fl.is_alive(), fl.error
            assert not ap.armed and ap.mode != "OFFBOARD"  # the app armed nothing
            assert pilot.arm() == 0
            assert pilot.takeoff(5.0) == 0
            # the mode before takeoff is Hold too: see the takeoff first (HEARTBEAT at 1 Hz)
            assert pilot.wait_mode("AUTO.TAKEOFF", 5.0)
            assert pilot.wait_mode("AUTO.LOITER", 60.0)
            time.sleep(2.0)
            assert fl.is_alive(), fl.error
            assert pilot.set_mode("OFFBOARD") == 0
            fl.join(240.0)
            assert not fl.is_alive()
            if fl.error:
                raise fl.error
            res = fl.result
            assert wait_until(lambda: ap.mode == "AUTO.LOITER", 5.0), ap.mode
            assert ap.armed  # left for the pilot to land
    assert res.end is End.COMPLETE, (res.end, res.failsafe)
    assert res.rmse["total"] <= 1.15 * auto.rmse["total"] + 0.005, (res.rmse, auto.rmse)
    msgs = [m for _, m in res.events]
    assert any(m.startswith("pilot switched to OFFBOARD") for m in msgs), msgs
    assert not any(m in ("armed", "landing") or m.startswith("takeoff") for m in msgs), msgs


def _fly_with_params(tmp_path: Path, params: dict, **kw):
    """An auto-start flight of MISSION on a bundled vehicle whose PX4 parameters
    are set first (the vehicle's live parameter store)."""
    with vehicle(**kw) as ep:
        ep.vehicle.autopilot.params.update(params)
        res = fly_against(ep, tmp_path, mission=MISSION, output="actuator")
        return res, ep.vehicle.command_log, ep.vehicle.autopilot


def _app_authority_commands(log):
    return from_app(log, commands=AUTHORITY_COMMANDS)


def test_bundled_geofence_failsafe_is_yielded_to(tmp_path):
    """A ground station sets the vehicle's fence to 1.5 m (action Return) 3 s into the mission
    (before arming the preflight check refuses a fence the mission does not fit in): the 2.5 m
    first leg breaches it, the vehicle's failsafe takes it (Hold, then Return and land); the app
    yields and commands nothing."""
    with vehicle(gcs=True) as ep:
        ap = ep.vehicle.autopilot
        ap.params["GF_ACTION"] = 3
        fl = FlightThread(lambda: fly_against(ep, tmp_path, mission=MISSION,
                                              output="actuator"))
        with Pilot.for_bundled(ep) as pilot:
            assert pilot.wait_heartbeat(5.0)
            fl.start()
            assert _tracking_for(ap, 3.0, 120.0), ap.mode
            pilot.set_param_float("GF_MAX_HOR_DIST", 1.5)
            fl.join(240.0)
        assert not fl.is_alive()
        if fl.error:
            raise fl.error
        res, log = fl.result, ep.vehicle.command_log
    assert res.end is End.TAKEOVER and res.takeover is not None, (res.end, res.failsafe)
    assert res.takeover.kind is TakeoverKind.FAILSAFE, res.takeover
    assert res.takeover.mode in ("AUTO.LOITER", "AUTO.RTL"), res.takeover
    assert "failsafe" in res.takeover.reason.lower(), res.takeover  # PX4's own words
    cmds = _app_authority_commands(log)
    # the app's last command is its offboard start (DO_SET_MODE, main mode 6): none after
    assert cmds[-1].name == "MAV_CMD_DO_SET_MODE" and int(cmds[-1].params[1]) == 6, cmds[-1]
    assert not ap.armed  # the vehicle's return landed it


def test_bundled_battery_below_the_apps_limit_ends_the_mission_the_apps_way(tmp_path):
    """A battery draining to empty in 30 s and PX4's own action off (COM_LOW_BAT_ACT 0): at
    the safety file's 20 % the app leaves offboard itself (Hold, then lands: auto start)."""
    res, log, ap = _fly_with_params(tmp_path, {"SIM_BAT_DRAIN": 30.0, "SIM_BAT_MIN_PCT": 1.0,
                                               "COM_LOW_BAT_ACT": 0})
    assert res.end is End.FAILSAFE and res.takeover is None, (res.end, res.takeover)
    assert res.failsafe.startswith("battery low: "), res.failsafe
    assert not ap.armed


def test_bundled_battery_failsafe_of_the_vehicle_is_yielded_to(tmp_path):
    """The same battery with the app's limit off and PX4's on (COM_LOW_BAT_ACT 2: land at
    BAT_CRIT_THR): the vehicle's failsafe lands it, the app yields."""
    safety = tmp_path / "safety.yaml"
    from offboard.app.safety import APP_DIR

    text = (APP_DIR / "lockstep.yaml").read_text()
    safety.write_text(text + "battery: {min_remaining: 0.0}\n")
    with vehicle() as ep:
        ep.vehicle.autopilot.params.update({"SIM_BAT_DRAIN": 30.0, "SIM_BAT_MIN_PCT": 1.0,
                                            "COM_LOW_BAT_ACT": 2})
        res = fly_against(ep, tmp_path, mission=MISSION, output="actuator",
                          safety=str(safety))
        ap = ep.vehicle.autopilot
    assert res.end is End.TAKEOVER and res.takeover is not None, (res.end, res.failsafe)
    # PX4 holds for COM_FAIL_ACT_T before the action, as the bundled vehicle does
    assert res.takeover.kind is TakeoverKind.FAILSAFE
    assert res.takeover.mode in ("AUTO.LOITER", "AUTO.LAND"), res.takeover
    assert res.takeover.reason, res.takeover  # PX4's message, e.g. "Low battery"
    assert not ap.armed
