"""The user commands that start a real PX4 SITL themselves: `offboard px4-sitl` (PX4 in the
foreground until Ctrl-C) and `offboard campaign --vehicle px4` (its per-case flight, fly_case,
on the tests' instances 5-7). Skipped when no PX4 SITL is installed."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from offboard.px4_sitl import find_px4_sitl, free_instance, group_members

pytestmark = [pytest.mark.slow, pytest.mark.timeout(150)]

#: the tests' PX4 instances (tests/conftest.py's px4 fixture uses the same)
INSTANCES = range(5, 8)


@pytest.fixture
def launcher():
    found = find_px4_sitl()
    if found is None:
        pytest.skip("no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")
    return found


def test_px4_sitl_command_serves_mavlink_until_sigint_and_names_its_ulog(tmp_path, launcher):
    from pymavlink import mavutil

    from offboard.ulog import ulog_complete

    n = free_instance(INSTANCES)
    proc = subprocess.Popen([sys.executable, "-m", "offboard", "px4-sitl", "--instance", str(n),
                             "--workdir", str(tmp_path / "w")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    hb = None
    try:
        lines = []
        t_end = time.monotonic() + 90.0
        while time.monotonic() < t_end:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if line.startswith("connect to:"):
                break
        assert lines and lines[-1].strip() == f"connect to: udpin://0.0.0.0:{14540 + n}", lines
        m = mavutil.mavlink_connection(f"udpin:0.0.0.0:{14540 + n}", source_system=255)
        try:
            t_end = time.monotonic() + 15.0
            while time.monotonic() < t_end and hb is None:
                msg = m.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
                if msg is not None and msg.get_srcComponent() == 1:
                    hb = msg
        finally:
            m.close()
        pid = int((tmp_path / "w" / "px4.pid").read_text())
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert hb is not None and hb.get_srcSystem() == n + 1, hb
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
    assert proc.returncode == 0, err[-2000:]
    assert "stopping PX4 SITL" in out
    assert group_members(pid) == []  # PX4 and every helper it started are gone
    tail = err.strip().splitlines()[-1]
    assert tail.startswith("PX4 stopped (status 0); ULog: "), err[-2000:]
    ulog = Path(tail.split("ULog: ", 1)[1])
    assert ulog.is_relative_to(tmp_path / "w") and ulog_complete(ulog), ulog


def test_campaign_on_px4_nan_position_on_the_wire_lands(tmp_path, launcher, capsys):
    """`offboard campaign --vehicle px4` (in-process CLI, its PX4 on a free test instance):
    NaN position on the wire FAULT_AT s into the mission, seen through the fault proxy."""
    from offboard.cli import main
    from tests.app_support import short_line_mission

    # the fault comes FAULT_AT (5 s) into the mission: a 9 s short line
    mission = short_line_mission(tmp_path, final_hold=4.0)
    out = tmp_path / "c"
    assert main(["campaign", "--vehicle", "px4", "--px4-instance", str(free_instance(INSTANCES)),
                 "--faults", "nanpos", "--mission", str(mission), "--out", str(out),
                 "--timeout", "120"]) == 0
    assert "hostile wire" in capsys.readouterr().out  # the printed table: its fault column
    rows = json.loads((out / "campaign.json").read_text())["rows"]
    assert [r["name"] for r in rows] == ["nanpos"]
    row = rows[0]
    assert row["end"].startswith("failsafe: nan: non-finite position (LOCAL_POSITION_NED)"), row
    assert row["rc"] == 1, row
    assert "disarmed" in row["vehicle"], row["vehicle"]  # PX4's own downlink: it landed
    assert row["logs_ok"], row["logs"]
    # from the first corrupt sample: measured 0.017 s (PX4 sends LOCAL_POSITION_NED at ~120 Hz,
    # the campaign polls events.txt every 5 ms; a loaded host adds its share)
    assert row["react_s"] is not None and row["react_s"] < 0.1, row["react_s"]
    events = (Path(row["run_dir"]) / "events.txt").read_text()
    assert "(-> Land: Hold needs a position)" in events, events[-2000:]
    assert (out / "campaign.md").read_text().count("\n| ") >= 2  # header + the row


def test_compare_on_px4_flies_each_controller_and_scores_it_on_ground_truth(
        tmp_path, launcher, monkeypatch, capsys):
    """`offboard compare --vehicle px4` (in-process, its PX4 limited to the tests' instances):
    a fresh PX4 per controller, each flight scored on the app's log and on the ULog's ground
    truth, and the improvement of the first over the second."""
    import functools
    import json

    import offboard.px4_sitl
    from offboard.cli import main
    from tests.app_support import short_line_mission

    monkeypatch.setattr(offboard.px4_sitl, "px4_sitl",
                        functools.partial(offboard.px4_sitl.px4_sitl, instances=INSTANCES))
    mission = short_line_mission(tmp_path)
    rc = main(["compare", "--vehicle", "px4", "--controllers", "ehgo-rls-di,px4-native",
               "--mission", str(mission), "--log", str(tmp_path / "cmp"), "--json"])
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0, s
    assert s["vehicle"] == "px4" and s["clock"] == "real time" and s["sim"] is None
    # total RMSe on the app's log, about 2x measured: EHGO-RLS-DI 0.106-0.119, PX4's own
    # position controller (it lags the 1 m/s line) 0.494. On the ULog's ground truth the sum
    # also holds EKF2's drift from the truth (0.2-0.3 m, ../shared/px4-sitl/README.md):
    # measured 0.174-0.398 and 0.491
    bounds = {"ehgo-rls-di": (0.25, 1.0), "px4-native": (1.0, 1.5)}
    for name, (own, gt) in bounds.items():
        c = s["controllers"][name]
        assert c["end"] == "complete" and c["failsafe"] is None, (name, c)
        assert c["rmse"]["total"] < own and c["rmse_ground_truth"]["total"] < gt, (name, c)
    imp = s["improvement_pct"]["ehgo-rls-di vs px4-native"]
    assert set(imp) == {"x", "y", "z", "psi", "total"}
    assert imp["total"] > 30.0, imp  # measured 78.5 %
    # a fresh PX4 each: two ULogs, one per controller's directory
    assert all(list((tmp_path / "cmp" / n).glob("*.ulg")) for n in ("ehgo-rls-di", "px4-native"))
