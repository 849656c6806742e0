"""offboard/app/authority.py: who is in charge, decided from the autopilot's HEARTBEATs, and the
link's gate that refuses every command and setpoint after a takeover."""

from __future__ import annotations

import asyncio
import time

import pytest

from offboard.app.authority import Authority, AuthorityYielded, End, TakeoverKind


def _auto_start(a: Authority) -> None:
    """The app's own start: claim in Hold, take off, engage OFFBOARD (heartbeats as PX4's)."""
    a.on_heartbeat("AUTO.LOITER", False)
    a.claim()
    a.on_heartbeat("AUTO.LOITER", True)  # armed by the app
    a.request("AUTO.TAKEOFF")
    a.on_heartbeat("AUTO.LOITER", True)  # the HEARTBEAT before the change: still fine
    a.on_heartbeat("AUTO.TAKEOFF", True)
    a.on_heartbeat("AUTO.LOITER", True)  # PX4 holds once there by itself
    a.request("OFFBOARD")
    a.on_heartbeat("AUTO.LOITER", True)
    a.on_heartbeat("OFFBOARD", True)


def test_the_apps_own_sequence_is_no_takeover():
    a = Authority()
    _auto_start(a)
    a.request("AUTO.LOITER")  # mission complete: Hold
    a.on_heartbeat("OFFBOARD", True)
    a.on_heartbeat("AUTO.LOITER", True)
    a.request("AUTO.LAND", disarm=True)
    a.on_heartbeat("AUTO.LAND", True)
    a.on_heartbeat("AUTO.LAND", False)  # auto-disarm after the app's landing
    a.on_heartbeat("AUTO.LOITER", False)
    assert a.takeover is None and a.may_command()


@pytest.mark.parametrize("mode,kind", [
    ("POSCTL", TakeoverKind.PILOT), ("ALTCTL", TakeoverKind.PILOT),
    ("AUTO.LOITER", TakeoverKind.GROUND_STATION), ("AUTO.RTL", TakeoverKind.GROUND_STATION),
])
def test_leaving_offboard_by_another_hand_ends_authority_for_good(mode, kind):
    seen = []
    a = Authority(clock=lambda: 12.5)
    a.listeners.append(seen.append)
    _auto_start(a)
    a.on_heartbeat(mode, True)
    assert a.takeover is not None and a.takeover.kind is kind and a.takeover.mode == mode
    assert a.takeover.describe().endswith(f"{mode} at t = 12.5 s")
    assert seen == [a.takeover]
    assert not a.may_command()
    # nothing brings it back: not the vehicle returning to OFFBOARD, not a new claim or request
    a.on_heartbeat("OFFBOARD", True)
    a.claim("OFFBOARD")
    a.request("AUTO.LOITER")
    assert not a.may_command() and a.takeover.mode == mode and seen == [a.takeover]
    with pytest.raises(AuthorityYielded, match="not sent"):
        a.check("land")


def test_a_failsafe_message_names_px4_as_the_one_who_took_over():
    texts = []
    a = Authority(texts=lambda: texts)
    _auto_start(a)
    texts.append((time.perf_counter(), "Failsafe activated: entering Hold for 5 seconds"))
    a.on_heartbeat("AUTO.LOITER", True)
    assert a.takeover.kind is TakeoverKind.FAILSAFE
    assert "Failsafe activated" in a.takeover.reason


def test_an_old_failsafe_message_explains_nothing():
    a = Authority(texts=lambda: [(time.perf_counter() - 60.0, "Failsafe activated")])
    _auto_start(a)
    a.on_heartbeat("AUTO.LOITER", True)
    assert a.takeover.kind is TakeoverKind.GROUND_STATION


def test_a_disarm_the_app_did_not_ask_for_is_a_takeover():
    a = Authority()
    _auto_start(a)
    a.on_heartbeat("OFFBOARD", False)  # kill switch
    assert a.takeover.kind is TakeoverKind.DISARMED


def test_switching_during_the_apps_takeoff_or_landing_is_a_takeover():
    a = Authority()
    a.on_heartbeat("AUTO.LOITER", False)
    a.claim()
    a.request("AUTO.TAKEOFF")
    a.on_heartbeat("AUTO.TAKEOFF", True)
    a.on_heartbeat("POSCTL", True)
    assert a.takeover.kind is TakeoverKind.PILOT
    b = Authority()
    _auto_start(b)
    b.request("AUTO.LAND", disarm=True)
    b.on_heartbeat("AUTO.LAND", True)
    b.on_heartbeat("POSCTL", True)
    assert b.takeover.kind is TakeoverKind.PILOT


def test_before_a_claim_nothing_may_be_commanded_and_nothing_is_a_takeover():
    """A pilot start: the pilot flies in any mode; the app may send setpoints (proof of life)
    but no command until the pilot's switch to OFFBOARD gives it the vehicle."""
    a = Authority()
    for m in ("AUTO.LOITER", "AUTO.TAKEOFF", "POSCTL", "ALTCTL", "POSCTL"):
        a.on_heartbeat(m, True)
    assert a.takeover is None and not a.may_command()
    with pytest.raises(AuthorityYielded, match="does not command"):
        a.check("hold")
    a.claim("OFFBOARD")
    assert a.may_command()
    a.on_heartbeat("POSCTL", True)
    assert a.takeover.kind is TakeoverKind.PILOT


def test_the_link_refuses_commands_and_setpoints_after_a_takeover():
    from offboard.app.link.mavsdk_link import MavsdkLink

    link = MavsdkLink()
    calls = []

    async def call():
        calls.append(1)

    _auto_start(link.authority)
    asyncio.run(link._act("land", call))
    assert calls == [1]
    link.authority.on_heartbeat("POSCTL", True)
    with pytest.raises(AuthorityYielded):
        asyncio.run(link._act("land", call))
    assert calls == [1]  # never sent
    # setpoints: dropped and counted before they reach MAVSDK (there is none here to reach)
    link.send_rates((0.0, 0.0, 0.0), 0.5)
    link.send_actuator((0.0, 0.0, 0.0, 0.5))
    assert link.setpoints_blocked == 2


def test_exit_codes_are_documented_ones():
    assert {e.value: e.exit_code for e in End} == {
        "complete": 0, "failsafe": 1, "link_lost": 3, "takeover": 4, "interrupted": 130,
        "error": 1}


def test_a_failsafe_message_just_after_the_mode_change_still_names_px4():
    """PX4 (and the bundled vehicle) may send the failsafe STATUSTEXT after the HEARTBEAT that
    shows its mode: the takeover is named again when the message comes, authority stays gone."""
    texts = []
    seen = []
    a = Authority(texts=lambda: texts)
    a.listeners.append(seen.append)
    _auto_start(a)
    a.on_heartbeat("AUTO.LOITER", True)
    assert a.takeover.kind is TakeoverKind.GROUND_STATION
    texts.append((time.perf_counter(), "Geofence violated"))
    a.on_heartbeat("AUTO.LOITER", True)
    assert a.takeover.kind is TakeoverKind.FAILSAFE and a.takeover.reason == "Geofence violated"
    assert [tk.kind for tk in seen] == [TakeoverKind.GROUND_STATION, TakeoverKind.FAILSAFE]
    assert not a.may_command()
    a.on_heartbeat("AUTO.RTL", True)  # nothing new to say: no third notice
    assert len(seen) == 2


def test_once_the_apps_landing_is_down_no_mode_is_a_takeover():
    """PX4 SITL after a GPS-loss landing went back to OFFBOARD by itself just before it
    disarmed (its failsafe ended; the user's last mode returns): the app's landing was done,
    no one took anything."""
    a = Authority()
    _auto_start(a)
    a.request("AUTO.LAND", disarm=True)
    a.on_heartbeat("AUTO.LAND", True)
    a.on_ground()
    a.on_heartbeat("OFFBOARD", True)
    a.on_heartbeat("OFFBOARD", False)
    assert a.takeover is None and a.may_command()
    b = Authority()
    _auto_start(b)
    b.request("AUTO.LAND", disarm=True)
    b.on_heartbeat("AUTO.LAND", True)
    b.on_heartbeat("OFFBOARD", True)  # before the landing is down it still is one
    assert b.takeover is not None


def test_current_modes_intended_mode_names_px4_and_a_heartbeat_alone_does_not():
    """CURRENT_MODE (PX4 >= 1.15) keeps the mode a user chose last: a geofence failsafe shows
    AUTO.LOITER with OFFBOARD still intended (PX4's onboard link sends no STATUSTEXT for it);
    a ground station's Hold shows AUTO.LOITER intended."""
    a = Authority()
    _auto_start(a)
    a.on_heartbeat("AUTO.LOITER", True, intended="OFFBOARD")
    assert a.takeover.kind is TakeoverKind.FAILSAFE and "OFFBOARD" in a.takeover.reason
    b = Authority()
    _auto_start(b)
    b.on_heartbeat("OFFBOARD", True, intended="OFFBOARD")
    b.on_heartbeat("AUTO.LOITER", True, intended="AUTO.LOITER")
    assert b.takeover.kind is TakeoverKind.GROUND_STATION
    c = Authority()  # the HEARTBEAT comes first, its CURRENT_MODE just after: named again
    _auto_start(c)
    c.on_heartbeat("OFFBOARD", True, intended="OFFBOARD")
    c.on_heartbeat("AUTO.LOITER", True)
    assert c.takeover.kind is TakeoverKind.GROUND_STATION
    c.on_heartbeat("AUTO.LOITER", True, intended="OFFBOARD")
    assert c.takeover.kind is TakeoverKind.FAILSAFE
    d = Authority()  # a pilot's switch seen by HEARTBEAT after an older CURRENT_MODE
    _auto_start(d)
    d.on_heartbeat("OFFBOARD", True, intended="OFFBOARD")
    d.on_heartbeat("POSCTL", True)
    assert d.takeover.kind is TakeoverKind.PILOT
