"""Two failsafes flown, not only unit-tested: NaN in LOCAL_POSITION_NED on the wire (the
rewriting proxy of tools/wire_hostile.py between the app and the bundled vehicle) and the
geofence floor (altitude_min). Both in lockstep, on short missions. The wire flight's vehicle is
`python -m sim` (the `offboard sim` command) with --wind and --bind, whose effects it checks
too: the vehicle leans into the wind, and its datagrams come from the bound address."""

from __future__ import annotations

import asyncio
import math
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from app_support import (
    assert_log_intact,
    fly_against,
    short_line_mission,
    vehicle,
    vehicle_safe,
    wait_until,
)

from offboard.app.authority import Start
from offboard.app.flight import Events, FlyOptions, fly
from offboard.config import CONFIG_DIR
from sim.vehicle import free_udp_port, spawn_vehicle
from tools.linkfault import LinkFaultProxy
from tools.wire_hostile import WireRewriter

pytestmark = [pytest.mark.slow, pytest.mark.timeout(150)]


def _mean_tilt_deg(d: dict, phase: str = "tracking") -> float:
    sel = d["phase"] == phase
    return float(np.degrees(np.mean(np.hypot(d["phi"][sel], d["theta"][sel]))))


def test_nan_position_on_the_wire_lands_and_sim_wind_and_bind_act(tmp_path: Path):
    app_port = free_udp_port()
    rw = WireRewriter()
    with LinkFaultProxy(0, app_port, seed=4, down_transform=rw) as proxy, \
            spawn_vehicle(["--config", "default", "--lockstep", "--lockstep-timeout", "0.003",
                           "--wind", "6", "--seed", "2", "--bind", "127.0.0.2",
                           "--port-offboard", str(proxy.vehicle_port)]):
        ev = Events(tmp_path / "events.txt", echo=False)

        def on_event(t: float, msg: str) -> None:
            if msg.startswith("OFFBOARD active"):
                threading.Timer(3.0, rw.start, args=("nan_position",)).start()

        ev.listeners.append(on_event)
        opts = FlyOptions(url=f"udpin://0.0.0.0:{app_port}", safety="lockstep",
                          mission=str(short_line_mission(tmp_path, final_hold=8.0)),
                          start=Start.AUTO, fc_log=False, log_dir=str(tmp_path / "run"),
                          echo_events=False)
        try:
            res = asyncio.run(fly(opts, events=ev))
        finally:
            ev.close()
        # the vehicle's own view (its raw downlink): it came down and disarmed
        assert wait_until(lambda: proxy.watch.snapshot()["armed"] is False, 40.0), \
            proxy.watch.snapshot()
        vehicle_addr = proxy.stats()["vehicle_addr"]
    assert vehicle_addr[0] == "127.0.0.2", vehicle_addr  # --bind
    assert rw.stats.rewritten > 0, rw.stats
    assert res.end == "failsafe", (res.end, res.failsafe)
    assert res.failsafe.startswith("nan: non-finite position (LOCAL_POSITION_NED)"), res.failsafe
    msgs = [m for _, m in res.events]
    assert any("(-> Land: Hold needs a position)" in m for m in msgs), msgs
    assert any(m.startswith("landed") for m in msgs) or any("disarmed" in m for m in msgs), msgs
    d = assert_log_intact(res.log)
    # --wind 6: holding against 6 m/s the vehicle leans into it (measured 4.9 deg; calm air 0)
    assert _mean_tilt_deg(d) > 2.0, _mean_tilt_deg(d)


def test_altitude_below_the_floor_fails_safe_in_flight(tmp_path: Path):
    d = yaml.safe_load((CONFIG_DIR / "app" / "lockstep.yaml").read_text())
    d["geofence"]["altitude_min"] = 1.5
    safety = tmp_path / "floor.yaml"
    safety.write_text(yaml.safe_dump(d))
    mission = tmp_path / "descend.yaml"  # from 2.5 m down 2 m: crosses 1.5 m after ~1.5 s
    mission.write_text("name: descend\nframe: relative\nstart_altitude: 2.5\nsegments:\n"
                       "  - {type: hold, duration: 1.0}\n"
                       "  - {type: line, by: [0.0, 0.0, 2.0], speed: 1.0, accel: 1.0}\n"
                       "  - {type: hold, duration: 2.0}\n")
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission=str(mission), safety=str(safety))
        assert vehicle_safe(ep)
        assert wait_until(lambda: not ep.vehicle.autopilot.armed, 30.0)  # land_on_failsafe
    assert res.end == "failsafe", (res.end, res.failsafe)
    assert res.failsafe.startswith("geofence: altitude") and "< 1.5 m" in res.failsafe, \
        res.failsafe
    log = assert_log_intact(res.log)
    # it fired on the cycle the floor was crossed
    below = (-log["z"] < 1.5) & (log["phase"] != "")
    fired = log["failsafe"] != ""
    assert below.any() and fired.any()
    t_below = float(log["t"][below & (log["t"] >= 0)][0])
    assert float(log["t"][fired][0]) - t_below == pytest.approx(0.0, abs=0.01)
    assert 1.0 < float(log["t"][fired][0]) < 3.5
    assert math.isfinite(res.rmse["total"])
