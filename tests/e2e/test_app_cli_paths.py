"""`offboard fly` paths no other test flies, through the real command (a subprocess) against the
bundled vehicle in lockstep, on a short mission, in one flight (the flags are independent): EHGO-FL
over MAVLink with the gains file's rate lookahead and no .tlog, and a SIGTERM while the app lands
after the mission."""

import json
import signal
import subprocess
import sys

import pytest
from app_support import short_line_mission, vehicle, vehicle_safe, wait_until

from offboard.log import read_meta

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


def test_ehgo_fl_gains_lookahead_no_tlog_and_sigterm_while_landing(tmp_path):
    run = tmp_path / "run"
    with vehicle() as ep:
        ap = ep.vehicle.autopilot
        proc = subprocess.Popen(
            [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect",
             ep.offboard_url, "--mission", str(short_line_mission(tmp_path)), "--safety",
             "lockstep", "--no-dashboard", "--json", "--no-fc-log", "--log", str(run),
             "--controller", "ehgo-fl", "--rate-lookahead", "gains", "--no-tlog"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert wait_until(lambda: ap.mode == "AUTO.LAND", 90)
            alt = -float(ep.vehicle.plant.position[2])
            proc.send_signal(signal.SIGTERM)
            out, err = proc.communicate(timeout=90)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert vehicle_safe(ep) and not ap.armed  # it landed and disarmed, not left hovering
        stats = ap.stats
    res = json.loads(out.strip().splitlines()[-1])
    meta = read_meta(res["log"])
    assert meta["controller"].lower().startswith("ehgo-fl") and meta["output"] == "rates", meta
    # rates on the wire: the vehicle flew body-rate setpoints (one per cycle, ~10 s mission)
    assert stats["setpoints"] > 2000, stats
    # the short line in calm air: measured 0.0295 m total (x 0.028), bound 2x
    assert res["rmse"]["total"] < 0.06, res["rmse"]
    events = (run / "events.txt").read_text()
    # --rate-lookahead gains: the gains file's t_r (paper_hw_ekf: 0.05 s per axis), the
    # autopilot's MC_* rate gains not read
    assert "rate lookahead from the gains file: (0.05, 0.05, 0.05) s" in events, events
    assert "MC_" not in events
    # --no-tlog
    assert not (run / "flight.tlog").exists() and list(run.iterdir()), list(run.iterdir())
    # SIGTERM while landing (in the air): the landing went on, then exit 130 with the reason
    assert alt > 1.0, alt
    assert proc.returncode == 130, (proc.returncode, err[-2000:])
    assert res["failsafe"] == "interrupted (SIGTERM)", res
    assert events.index("landing") < events.index("landed") < events.index(
        "interrupted (SIGTERM) after the mission: the landing went on"), events
    assert "Traceback" not in err
