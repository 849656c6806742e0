"""Hostile telemetry from the wire, end to end: the bundled vehicle in its own process (real
time), the real MAVSDK app (offboard.app.flight.fly), and between them the link fault injector
with no link faults but a rewriting downlink (tools/wire_hostile.py) or a second autopilot
talking with the vehicle's system id. Each case ends in a clear failsafe, or is ignored with a
logged reason, and the log is intact. The corruption starts 2 s after "OFFBOARD active"."""

from __future__ import annotations

import asyncio
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from offboard.app.authority import Start
from offboard.app.flight import Events, FlyOptions, fly
from offboard.app.safety import SafetyLimits, SafetyMonitor
from offboard.types import Measurement
from sim.vehicle import free_udp_port, spawn_vehicle
from tests.app_support import assert_log_intact, short_line_mission, wait_until
from tools.linkfault import LinkFaultProxy
from tools.wire_hostile import SecondAutopilot, WireRewriter

START_AFTER = 2.0  # s after "OFFBOARD active"


def _fly_hostile(tmp_path: Path, mode: str):
    """One flight; mode: a WireRewriter mode or "second" (a second autopilot for 3 s).
    Returns (FlightResult, events [(t, msg)], marks {start, failsafe_at}, rewriter)."""
    mission = short_line_mission(tmp_path, final_hold=2.0)
    app_port = free_udp_port()
    rw = WireRewriter()
    with LinkFaultProxy(0, app_port, seed=4, down_transform=rw) as proxy, \
            spawn_vehicle(["--config", "default", "--seed", "3", "--port-offboard",
                           str(proxy.vehicle_port)]):
        ev = Events(tmp_path / "events.txt", echo=False)
        marks: dict[str, float] = {}
        second = SecondAutopilot(proxy.send_to_app, position=(5.0, 5.0, -8.0))

        def begin() -> None:
            # when it really began, on the events clock (a Timer runs late on a busy host)
            marks["start"] = time.perf_counter() - ev.t0
            if mode == "second":
                second.start()
                threading.Timer(3.0, second.stop).start()
            else:
                rw.start(mode)

        def on_event(t: float, msg: str) -> None:
            if msg.startswith("OFFBOARD active"):
                threading.Timer(START_AFTER, begin).start()
            if msg.startswith("FAILSAFE") and "failsafe_at" not in marks:
                marks["failsafe_at"] = t

        ev.listeners.append(on_event)
        opts = FlyOptions(start=Start.AUTO, fc_log=False, url=f"udpin://0.0.0.0:{app_port}",
                          mission=str(mission),
                          output="rates", log_dir=str(tmp_path / "run"), echo_events=False)
        try:
            res = asyncio.run(fly(opts, events=ev))
        finally:
            second.stop()
            ev.close()
        # the vehicle's own view (its raw downlink): it came down and disarmed
        assert wait_until(lambda: proxy.watch.snapshot()["armed"] is False, 40.0), \
            proxy.watch.snapshot()
    return res, list(ev.items), marks, rw, second


@pytest.mark.slow
@pytest.mark.timeout(150)
@pytest.mark.parametrize("mode, expect, react_max", [
    ("no_position", "stale position", 1.0),  # the 0.5 s stale hold first
    ("reboot", "vehicle clock went back", 0.45),
    ("second", "second autopilot", 0.45),
])
def test_hostile_telemetry_fails_safe_with_a_clear_reason(tmp_path, mode, expect, react_max):
    res, items, marks, rw, second = _fly_hostile(tmp_path, mode)
    # two autopilots with one system id: after the real vehicle's Hold (the app's failsafe),
    # the impostor's HEARTBEAT (armed, OFFBOARD) is a mode the app did not ask for; the
    # authority cannot tell which HEARTBEAT is real, and yields (sends nothing more) instead
    # of landing: either way the vehicle is left to PX4
    ends = ("failsafe", "takeover") if mode == "second" else ("failsafe",)
    assert res.end in ends, (res.end, res.failsafe)
    assert expect in res.failsafe, res.failsafe
    assert rw.stats.rewritten > 0 or second.sent > 0
    # at once (within the next few telemetry samples, or the stale hold for a missing
    # stream), not after a geofence limit or the link-lost time
    react = marks["failsafe_at"] - marks["start"]
    assert -0.05 < react < react_max, react
    msgs = [m for _, m in items]
    assert not any(m.startswith("mission complete") for m in msgs), msgs
    if res.end == "failsafe":
        assert "landed" in msgs and "disarmed" in msgs, msgs
    else:
        assert any(m.startswith("offboard stopped: the autopilot accepted") for m in msgs), msgs
    d = assert_log_intact(res.log)
    assert str(d["failsafe"][-1]).startswith(res.failsafe[:20])


@pytest.mark.slow
@pytest.mark.timeout(150)
def test_replayed_old_attitude_is_ignored_and_logged(tmp_path):
    res, items, _, rw, _ = _fly_hostile(tmp_path, "replay")
    assert rw.stats.inserted > 20, rw.stats
    assert res.end == "complete", res.failsafe
    assert res.timing["attitude_out_of_order"] >= rw.stats.inserted * 0.8, \
        (res.timing["attitude_out_of_order"], rw.stats)
    assert any(m.startswith("telemetry: ignored") for _, m in items)
    # tracking unharmed: total RMSe measured 0.025, 0.030, 0.043 (2026-12-20, load 6-10),
    # about 0.056 before (the bound: about 2x the highest)
    assert res.rmse is not None and math.isfinite(res.rmse["total"]) and res.rmse["total"] < 0.1
    assert_log_intact(res.log)


def test_nan_position_names_the_message():
    # the wire case flies in `offboard campaign` (nanpos); here the reason's wording and the
    # Land choice (a NaN position leaves no position for Hold)
    from offboard.app.safety import position_lost

    mon = SafetyMonitor(SafetyLimits(), np.zeros(3))
    r = mon.check_measurement(Measurement(0.0, np.array([math.nan, 0.0, -3.0]), np.zeros(3)))
    assert r is not None and r.startswith("nan: non-finite position (LOCAL_POSITION_NED)"), r
    assert position_lost(r)
    r = mon.check_measurement(Measurement(0.0, np.array([0.0, 0.0, -3.0]),
                                          np.array([math.nan, 0.0, 0.0])))
    assert r is not None and "attitude (ATTITUDE)" in r and not position_lost(r), r


def test_out_of_range_attitude_is_invalid_telemetry_not_tilt():
    mon = SafetyMonitor(SafetyLimits(), np.zeros(3))
    r = mon.check_measurement(Measurement(0.0, np.array([0.0, 0.0, -3.0]),
                                          np.array([7.0, 0.0, 0.0])))
    assert r is not None and r.startswith("invalid telemetry"), r
    # a real 70 deg roll is a tilt, and a level attitude passes
    r = mon.check_measurement(Measurement(0.0, np.array([0.0, 0.0, -3.0]),
                                          np.array([math.radians(70), 0.0, 0.0])))
    assert r is not None and r.startswith("tilt"), r
    assert mon.check_measurement(Measurement(0.0, np.array([0.0, 0.0, -3.0]),
                                             np.array([0.0, 0.1, math.pi]))) is None


def test_clock_check_flags_restart_and_jump_but_not_a_stall():
    from offboard.app.safety import ClockCheck

    c = ClockCheck()
    assert c.update(30.0, 100.0) is None
    assert c.update(30.004, 100.004) is None
    assert c.update(31.5, 101.5) is None  # a 1.5 s stall, both clocks moved together
    r = c.update(0.1, 101.504)
    assert r is not None and "went back" in r
    c = ClockCheck()
    c.update(30.0, 100.0)
    r = c.update(900.0, 100.004)
    assert r is not None and "jumped" in r
