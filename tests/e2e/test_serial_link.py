"""Flights over a serial line: the app connects with MAVSDK `serial:///dev/pts/N:BAUD` to the
serial bridge (tools/serial_bridge.py: baud/10 bytes/s each way), which carries the line to the
bundled vehicle (UDP) or to PX4 SITL's mavlink module started on a pseudo-terminal. Real time
(lockstep cannot run through a rate-limited line), so the missions are short."""

from __future__ import annotations

import asyncio
import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from offboard.app.flight import FlyOptions, fly
from offboard.px4_sitl import find_px4_sitl
from sim.vehicle import free_udp_port, spawn_vehicle
from tools.serial_bridge import px4_mavlink_on, serial_bridge

pytestmark = pytest.mark.slow

# 2 s hold, 2 m north at 1 m/s, 2 s hold: every axis of the loop is exercised in ~8 s
LINE = """name: serial_line
frame: relative
start_altitude: 2.5
segments:
  - {type: hold, duration: 2.0}
  - {type: line, by: [2.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 2.0}
"""
VEHICLE = ["--seed", "3", "--config", "windy"]


def _mission(tmp_path):
    p = tmp_path / "serial_line.yaml"
    p.write_text(LINE)
    return str(p)


def _fly(url, tmp_path, name, mission, **kw):
    kw.setdefault("start", "auto")
    kw.setdefault("fc_log", False)
    opts = FlyOptions(url=url, mission=mission, output="rates",
                      log_dir=str(tmp_path / name), echo_events=False, **kw)
    return asyncio.run(fly(opts))


def _events(res) -> str:
    return "\n".join(m for _, m in res.events)


def test_bundled_vehicle_flies_through_921600_and_115200_baud_as_over_udp(tmp_path):
    """Measured (2 cores, load 7-9): total RMSe 0.078 over UDP, 0.076 at 921600, 0.091 at
    115200 (ATTITUDE 125 Hz, LOCAL_POSITION_NED 50 Hz asked, 131 / 55 Hz measured). Bound:
    the serial flight within 1.5x + 0.03 m of the same mission over UDP in the same run (the
    bound test_app uses against offline runs): a line that delays or starves telemetry
    enough to matter (the unbudgeted 250 Hz at 57600 failed safe in the air) exceeds it."""
    mission = _mission(tmp_path)
    with spawn_vehicle(VEHICLE) as ep:
        udp = _fly(ep.offboard_url, tmp_path, "udp", mission)
    assert udp.end == "complete", udp.failsafe
    results = {}
    for baud in (921600, 115200):
        with spawn_vehicle(VEHICLE) as ep, serial_bridge(baud, udp_port=ep.offboard_port) as br:
            res = _fly(br.app_url(), tmp_path, f"serial{baud}", mission)
        ev = _events(res)
        assert res.end == "complete", (baud, res.failsafe, br.describe())
        assert f"link budget: {baud} baud" in ev, ev
        assert "mission complete" in ev
        results[baud] = res.rmse["total"]
        # the line's rate held: the bridge never carried more than the baud allows
        up, down = br.stats["up"], br.stats["down"]
        assert up["carried"] > 0 and down["carried"] > 0
        span = down["t_last"] - down["t_first"]
        assert down["carried"] / span <= 1.02 * baud / 10, br.describe()
    assert "ATTITUDE 125 Hz, LOCAL_POSITION_NED 50 Hz" in ev  # the 115200 plan
    bound = 1.5 * udp.rmse["total"] + 0.03
    print(f"total RMSe: udp {udp.rmse['total']}, serial {results}, bound {bound:.3f}")
    assert all(v < bound for v in results.values()), (udp.rmse["total"], results)


def test_57600_baud_refuses_before_arming_in_one_line(tmp_path):
    mission = _mission(tmp_path)
    with spawn_vehicle(VEHICLE) as ep, serial_bridge(57600, udp_port=ep.offboard_port) as br:
        run = subprocess.run(
            [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect",
             br.app_url(), "--mission", mission, "--no-dashboard", "--log",
             str(tmp_path / "run")],
            capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stderr[-1500:]
    last = run.stderr.strip().splitlines()[-1]
    assert "57600 baud" in last and "not arming" in last and "ATTITUDE" in last, last
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "run").exists()  # refused with the preflight: nothing armed or logged


def _gcs(port: int, stop: threading.Event, seen: set) -> None:
    """A ground station as QGC would be on the shared link: system 255, component 190,
    HEARTBEAT at 1 Hz, recording who it hears."""
    from pymavlink.dialects.v20 import common as mav

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.settimeout(0.1)
    m = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    m.robust_parsing = True
    peer, t_hb = None, 0.0
    while not stop.is_set():
        try:
            data, peer = sock.recvfrom(65535)
            for msg in m.parse_buffer(data) or []:
                seen.add((msg.get_srcSystem(), msg.get_srcComponent(), msg.get_type()))
        except TimeoutError:
            pass
        if peer is not None and time.monotonic() - t_hb > 1.0:
            hb = m.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            sock.sendto(hb.pack(m), peer)
            t_hb = time.monotonic()
    sock.close()


def test_app_is_an_onboard_computer_and_shares_the_line_with_a_ground_station(tmp_path):
    port = free_udp_port()
    seen: set = set()
    stop = threading.Event()
    th = threading.Thread(target=_gcs, args=(port, stop, seen), daemon=True)
    th.start()
    try:
        with spawn_vehicle(VEHICLE) as ep, \
                serial_bridge(921600, udp_port=ep.offboard_port, share_port=port) as br:
            res = _fly(br.app_url(), tmp_path, "shared", _mission(tmp_path))
    finally:
        stop.set()
        th.join(2.0)
    assert res.end == "complete", (res.failsafe, br.describe())
    heard = {(s, c) for s, c, t in seen if t == "HEARTBEAT"}
    assert (1, 1) in heard, seen  # the autopilot, through the line
    assert (1, 191) in heard, heard  # the app: MAV_COMP_ID_ONBOARD_COMPUTER, not a GCS
    assert any(t == "SET_ATTITUDE_TARGET" and c == 191 for _, c, t in seen)


async def _download_over(url: str, run_dir) -> str:
    from offboard.app.link.fc_log import download_flight_log
    from offboard.app.link.mavsdk_link import MavsdkLink

    link = await MavsdkLink.connect(url, 10.0)
    try:
        res = await download_flight_log(link, run_dir)
    finally:
        link.close()
    return res.describe()


@pytest.mark.skipif(find_px4_sitl() is None, reason="no PX4 SITL: set PX4_SITL or provide "
                    "../shared/px4-sitl/run")
@pytest.mark.parametrize("baud", [921600, 115200])
def test_px4_sitl_over_a_serial_line_and_its_ulog_downloaded(tmp_path, px4, baud):
    """PX4's mavlink module on the bridge's pseudo-terminal (`-r` = the line: MAV_x_RATE on
    hardware), onboard mode, the app as component 191 of PX4's system, --rt-priority 20.
    Measured total RMSe: 0.109 at 921600 (ATTITUDE 168 / LOCAL_POSITION_NED 123 Hz arriving),
    0.120 at 115200 (141 / 56 Hz), against 0.119 for the same mission over UDP; bound 0.35
    as test_px4_flight's over UDP. The flight's ULog (7-10 MB) would take minutes over the
    line: fly says so in one line and does not start it (log_download_max_time 60 s); the
    same call over PX4's UDP link then downloads it (6.7 MB in 14 s measured) beside
    flight.csv, and `offboard report` reads it."""
    from tests.e2e.test_px4_flight import MISSION

    mission = tmp_path / "px4_short.yaml"
    mission.write_text(MISSION)
    os.environ["OFFBOARD_MAV_SYSID"] = str(px4.system_id)
    try:
        with serial_bridge(baud) as br:
            px4_mavlink_on(px4.workdir, px4.instance, br.vehicle_path, baud, rate=baud // 10)
            # as a user on a busy companion flies (README): SCHED_FIFO for the loop; without
            # it, at a host load of 8 on 2 cores, the loop used 80 of the 157 samples/s
            # arriving (compute p99 28 ms) and failed safe "not following"
            run = subprocess.run(
                [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect",
                 br.app_url(),
                 "--mission", str(mission), "--airframe", "px4_sih", "--gains", "px4_sih",
                 "--rt-priority", "20", "--no-dashboard", "--json",
                 "--log", str(tmp_path / "px4")],
                capture_output=True, text=True, timeout=240)
        assert run.returncode == 0, (run.stderr[-1500:], br.describe())
        ev = (tmp_path / "px4" / "events.txt").read_text()
        res = json.loads(run.stdout.strip().splitlines()[-1])
        assert "link budget: measured ATTITUDE" in ev
        print(f"PX4 over {baud} baud: {res['rmse']}")
        assert res["rmse"]["total"] < 0.35, res["rmse"]
        assert "flight controller log: not downloaded (too_slow" in ev, ev
        line = asyncio.run(_download_over(px4.offboard_url, tmp_path / "px4"))
    finally:
        del os.environ["OFFBOARD_MAV_SYSID"]
    assert "flight controller log: flight.ulg" in line and "parses to its end" in line, line
    assert (tmp_path / "px4" / "flight.ulg").stat().st_size > 100_000
    # offboard report reads it beside flight.csv (ground truth from the SITL log)
    rep = subprocess.run([sys.executable, "-m", "offboard", "report", str(tmp_path / "px4"),
                          "--json"], capture_output=True, text=True, timeout=120)
    assert rep.returncode == 0, rep.stderr[-1000:]
    fc = json.loads(rep.stdout.strip().splitlines()[-1])["ulog"]
    assert fc["complete"] and fc["ground_truth"]["total"] < 1.0, fc
