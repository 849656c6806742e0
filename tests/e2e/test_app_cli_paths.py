"""`offboard fly` paths no other test flies, through the real command (a subprocess) against the
bundled vehicle in lockstep, on short missions: EHGO-FL over MAVLink with the gains file's rate
lookahead and no .tlog, and a signal while the app lands."""

import json
import signal
import subprocess
import sys

import pytest
from app_support import short_line_mission, vehicle, vehicle_safe, wait_until

from offboard.log import read_meta

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

HOLD1 = "name: hold1\nframe: relative\nstart_altitude: 2.0\nsegments:\n" \
        "  - {type: hold, duration: 1.0}\n"


def _fly(ep, mission, log_dir, *flags) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect", ep.offboard_url,
         "--mission", str(mission), "--safety", "lockstep", "--no-dashboard", "--json",
         "--no-fc-log", "--log", str(log_dir), *flags],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_ehgo_fl_flies_with_the_gains_files_lookahead_and_no_tlog(tmp_path):
    run = tmp_path / "run"
    with vehicle() as ep:
        proc = _fly(ep, short_line_mission(tmp_path), run, "--controller", "ehgo-fl",
                    "--rate-lookahead", "gains", "--no-tlog")
        out, err = proc.communicate(timeout=100)
        stats = ep.vehicle.autopilot.stats
    assert proc.returncode == 0, err[-2000:]
    res = json.loads(out.strip().splitlines()[-1])
    meta = read_meta(res["log"])
    assert meta["controller"].lower().startswith("ehgo-fl") and meta["output"] == "rates", meta
    # rates on the wire: the vehicle flew body-rate setpoints (one per cycle, ~10 s mission)
    assert stats["setpoints"] > 2000, stats
    # the short line in calm air: measured 0.0295 m total (x 0.028), bound 2x
    assert res["failsafe"] is None and res["rmse"]["total"] < 0.06, res["rmse"]
    events = (run / "events.txt").read_text()
    # the gains file's t_r (paper_hw_ekf: 0.05 s per axis), the autopilot's gains not read
    assert "rate lookahead from the gains file: (0.05, 0.05, 0.05) s" in events, events
    assert "MC_" not in events
    assert not (run / "flight.tlog").exists()
    assert json.loads((run / "result.json").read_text()).get("tlog") is None


def test_sigterm_while_landing_lands_disarms_and_exits_130(tmp_path):
    mission = tmp_path / "hold1.yaml"
    mission.write_text(HOLD1)
    with vehicle() as ep:
        ap = ep.vehicle.autopilot
        proc = _fly(ep, mission, tmp_path / "run")
        try:
            assert wait_until(lambda: ap.mode == "AUTO.LAND", 60)
            alt = -float(ep.vehicle.plant.position[2])
            proc.send_signal(signal.SIGTERM)
            out, err = proc.communicate(timeout=90)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert vehicle_safe(ep) and not ap.armed  # it landed and disarmed, not left hovering
    assert alt > 1.0, alt  # the signal came in the air
    assert proc.returncode == 130, (proc.returncode, err[-2000:])
    res = json.loads(out.strip().splitlines()[-1])
    assert res["failsafe"] == "interrupted (SIGTERM)", res
    events = (tmp_path / "run" / "events.txt").read_text()
    assert events.index("landing") < events.index("landed") < events.index(
        "interrupted (SIGTERM) after the mission: the landing went on"), events
    assert "Traceback" not in err
