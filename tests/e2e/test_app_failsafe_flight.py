"""Failsafes in real flights (the bundled vehicle through MAVSDK), the ones SafetyMonitor's unit
tests cannot show: tilt and the altitude band firing in flight, `land_on_failsafe: false`
leaving the vehicle in Hold in the air, the stale phase that re-sends the last setpoint and
bridges a short gap without a failsafe, one failsafe flight with the default (real-time)
limits, and `offboard fly`'s exit codes 1 (failsafe) and 3 (link lost) through the CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import yaml
from app_support import assert_log_intact, fly_against, vehicle, vehicle_safe, wait_until

from offboard.config import CONFIG_DIR

pytestmark = [pytest.mark.slow, pytest.mark.timeout(150)]


def _safety(tmp_path: Path, base: str = "lockstep", **changes) -> str:
    """A safety file: config/app/<base>.yaml with `changes` (dotted keys for nested ones)."""
    d = yaml.safe_load((CONFIG_DIR / "app" / f"{base}.yaml").read_text())
    for key, value in changes.items():
        node = d
        *parents, leaf = key.split(".")
        for k in parents:
            node = node[k]
        assert leaf in node, key  # a typo here would test the default instead
        node[leaf] = value
    p = tmp_path / f"safety_{base}.yaml"
    p.write_text(yaml.safe_dump(d))
    return str(p)


def _mission(tmp_path: Path, text: str) -> str:
    p = tmp_path / "m.yaml"
    p.write_text(text)
    return str(p)


def _offboard(ep) -> bool:
    return ep.vehicle.autopilot.mode == "OFFBOARD"


# a 4 m line at 3 m/s^2: the acceleration tilts the vehicle about atan(3 / 9.81) = 17 deg
DASH = ("name: dash\nframe: relative\nstart_altitude: 2.5\nsegments:\n"
        "  - {type: hold, duration: 1.0}\n"
        "  - {type: line, by: [4.0, 0.0, 0.0], speed: 3.0, accel: 3.0}\n"
        "  - {type: hold, duration: 2.0}\n")
# a 3 m climb from 2.5 m: crosses 4.5 m above home about 2.5 s after the hold
CLIMB = ("name: climb\nframe: relative\nstart_altitude: 2.5\nsegments:\n"
         "  - {type: hold, duration: 1.0}\n"
         "  - {type: line, by: [0.0, 0.0, -3.0], speed: 1.0, accel: 1.0}\n"
         "  - {type: hold, duration: 2.0}\n")
HOLD = ("name: hold6\nframe: relative\nstart_altitude: 2.5\nsegments:\n"
        "  - {type: hold, duration: 6.0}\n")


def test_tilt_failsafe_in_flight_exits_1_through_the_cli(tmp_path, bundled):
    """The dash needs ~17 deg of tilt; a 10 deg limit stops it during the acceleration."""
    safety = _safety(tmp_path, tilt_limit=10.0)
    ep = bundled
    p = subprocess.run(
        [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect", ep.offboard_url,
         "--mission", _mission(tmp_path, DASH), "--safety", safety, "--no-dashboard",
         "--json", "--log", str(tmp_path / "run")],
        capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert vehicle_safe(ep)
    assert wait_until(lambda: not ep.vehicle.autopilot.armed, 40.0)  # landed, disarmed
    assert p.returncode == 1, (p.returncode, p.stderr[-2000:])
    res = json.loads(p.stdout.strip().splitlines()[-1])
    assert res["failsafe"].startswith("tilt"), res["failsafe"]
    d = assert_log_intact(res["log"])
    fired = d["failsafe"] != ""
    # it fired during the line's acceleration (1-2 s into the mission), not in the hold
    t_fire = float(d["t"][fired][0])
    assert 1.0 < t_fire < 2.5, t_fire
    assert "Traceback" not in p.stderr


def test_altitude_band_with_land_on_failsafe_false_stays_in_hold_in_the_air(tmp_path, bundled):
    safety = _safety(tmp_path, **{"geofence.altitude_max": 4.5, "land_on_failsafe": False})
    ep = bundled
    res = fly_against(ep, tmp_path, mission=_mission(tmp_path, CLIMB), safety=safety)
    ap = ep.vehicle.autopilot
    # Hold, still armed and flying: the pilot decides what happens next
    assert ap.mode == "AUTO.LOITER" and ap.armed, (ap.mode, ap.armed)
    alt = -float(ep.vehicle.plant.position[2])
    assert 3.5 < alt < 5.5, alt
    assert res.end == "failsafe" and "altitude" in res.failsafe, res.failsafe
    d = assert_log_intact(res.log)
    assert not any("landed" in m for _, m in res.events)
    # the app says the mode the autopilot reports after leaving offboard, not the lagging one
    assert any(m.startswith("autopilot reports AUTO.LOITER") for _, m in res.events), res.events
    # the failsafe fired on the cycle the band was crossed (that row is already "stopping")
    above = -d["z"] > 4.5
    fired = d["failsafe"] != ""
    assert above.any() and fired.any()
    assert float(d["t"][fired][0]) - float(d["t"][above][0]) == pytest.approx(0.0, abs=0.01)


def test_short_gap_is_bridged_by_resending_the_last_setpoint(tmp_path):
    """Default (real-time) limits: a 0.25 s telemetry gap is shorter than the stale hold
    (0.5 s). The app keeps streaming its last setpoint through it and completes the mission."""
    gap: dict[str, int] = {}
    with vehicle(lockstep=False) as ep:
        v = ep.vehicle

        def fault():
            if wait_until(lambda: _offboard(ep), 60):
                threading.Event().wait(2.0)
                n0 = v.counters["setpoints"]
                v.pause_telemetry(0.25)
                threading.Event().wait(0.25)
                gap["setpoints"] = v.counters["setpoints"] - n0

        th = threading.Thread(target=fault, daemon=True)
        th.start()
        res = fly_against(ep, tmp_path, mission=_mission(tmp_path, HOLD), safety="default")
        th.join()
        assert vehicle_safe(ep)
    assert res.end == "complete" and res.failsafe is None, res.failsafe
    assert res.timing["stale_cycles"] > 10, res.timing  # the loop saw the gap
    # re-sent through the gap (one per 6 ms wake-up, ~40 in 0.25 s); none would reach the
    # vehicle if the loop waited for telemetry to send
    assert gap["setpoints"] > 15, gap
    assert_log_intact(res.log)


def test_default_limits_stale_failsafe_in_real_time(tmp_path):
    """Default limits, real time: a 1.5 s gap exceeds the 0.5 s stale hold: leave offboard."""
    with vehicle(lockstep=False) as ep:
        def fault():
            if wait_until(lambda: _offboard(ep), 60):
                threading.Event().wait(2.0)
                ep.vehicle.pause_telemetry(1.5)

        th = threading.Thread(target=fault, daemon=True)
        th.start()
        res = fly_against(ep, tmp_path, mission=_mission(tmp_path, HOLD), safety="default")
        th.join()
        assert vehicle_safe(ep)
    assert res.end == "failsafe" and res.failsafe.startswith("stale telemetry"), res.failsafe
    assert "limit 0.5 s" in res.failsafe
    assert_log_intact(res.log)


def test_link_lost_exits_3_through_the_cli(tmp_path):
    """A real cut of both directions (tools/linkfault.py) longer than link_lost_time: the stop
    command cannot get through either, so the app ends "link lost" and exits 3. (The vehicle's
    pause_telemetry hook is not enough: its command ACKs still arrive, so that ends in Hold.)"""
    from sim.vehicle import free_udp_port, spawn_vehicle
    from tools.linkfault import DirectionFaults, LinkFaultProxy

    safety = _safety(tmp_path, base="default", link_lost_time=2.0)
    app_port = free_udp_port()
    with LinkFaultProxy(0, app_port, up=DirectionFaults(), down=DirectionFaults(),
                        seed=1) as proxy, \
            spawn_vehicle(["--config", "default", "--seed", "2", "--port-offboard",
                           str(proxy.vehicle_port)]):
        proc = subprocess.Popen(
            [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect",
             f"udpin://0.0.0.0:{app_port}", "--mission", _mission(tmp_path, HOLD),
             "--safety", safety, "--no-dashboard", "--json", "--log", str(tmp_path / "run")],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert wait_until(lambda: proxy.watch.snapshot()["mode"] == "OFFBOARD", 90)
            proxy.add_outage(proxy.now() + 2.0, 6.0)
            try:
                out, err = proc.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, err = proc.communicate()
                raise AssertionError("offboard fly hung after the cut: " + err[-3000:]) from None
        finally:
            if proc.poll() is None:
                proc.kill()
        # the vehicle's own offboard-loss failsafe took it (the app stopped streaming)
        assert wait_until(lambda: proxy.watch.snapshot()["mode"] != "OFFBOARD", 10.0), \
            proxy.watch.snapshot()
    assert proc.returncode == 3, (proc.returncode, err[-2000:])
    res = json.loads(out.strip().splitlines()[-1])
    assert "stale telemetry" in res["failsafe"], res  # first reason kept; link lost follows
    assert "LINK LOST" in err and "Traceback" not in err, err[-3000:]
    assert_log_intact(res["log"])
