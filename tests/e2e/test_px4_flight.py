"""Flights through a real PX4 SITL (PX4's own flight stack, SIH quad): the user's path
`offboard demo --vehicle px4` (the refusal of `--output actuator` on PX4 is in
test_app_output_refusal.py). Skipped with a one-line reason
where no PX4 SITL is installed (offboard.px4_sitl.find_px4_sitl)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from offboard.px4_sitl import find_px4_sitl

pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    find_px4_sitl() is None, reason="no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")]

# 3 s hold, 2 m north in ~3.3 s (1 m/s, 0.8 m/s^2), 4 s hold: short, but every axis moves
MISSION = """name: px4_short
frame: relative
start_altitude: 3.0
segments:
  - {type: hold, duration: 3.0}
  - {name: north, type: line, by: [2.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 4.0}
"""


def test_demo_flies_px4_sitl_with_rates_and_reports_ground_truth(tmp_path):
    mission = tmp_path / "px4_short.yaml"
    mission.write_text(MISSION)
    run = subprocess.run(
        [sys.executable, "-m", "offboard.cli", "demo", "--vehicle", "px4", "--mission",
         str(mission), "--log", str(tmp_path / "run"), "--json", "--no-plot"],
        capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-2000:]
    res = json.loads(run.stdout.strip().splitlines()[-1])
    assert res["vehicle"] == "px4" and res["failsafe"] is None
    events = (tmp_path / "run" / "events.txt").read_text()
    # rates output (the one PX4 >= 1.14 follows), t_r from PX4's own MC_*RATE_* gains
    assert "rates output" in events and "s from MC_*RATE_P/D/K" in events
    # PX4 SIH's gains keep their margin through its lags: the full t_r, nothing shortened
    assert "all >= 6 dB, kept: t_r (0.0789, 0.0789, 0.375) s" in events, events
    assert "mission complete" in events
    # Bound: on this SITL the same controller holds and tracks to 0.02-0.04 m per axis (full
    # hold/circle/hold_smooth: total 0.11), PX4's own position controller to 0.1-0.25 m (0.59);
    # 0.35 m total is 3x our level and below what PX4's controller scores, so a lookahead or
    # observer regression (the first SITL flights: 0.82, or a yaw limit cycle) fails it.
    rm = res["rmse"]
    assert rm["total"] < 0.35, rm
    gt = res["rmse_ground_truth"]
    # ground truth (ULog) is off the estimate by the EKF's drift: up to 0.45 m per axis measured
    # (altitude most), 0.06-0.16 rad in heading; a frame or clock error (SIH's raw frame sits
    # ~1 m away in z) would exceed these
    assert gt is not None, res
    assert all(gt[a] < 0.6 for a in "xyz") and gt["psi"] < 0.25, (rm, gt)
    assert list((tmp_path / "run").glob("*.ulg")), "the PX4 ULog is kept beside the flight log"
    # our thrust normalisation (px4_sih: m g / (4 SIH_T_MAX) = 0.4905) against what PX4's own
    # hover-thrust estimator finds in the same flight (measured 0.492)
    ht = res["hover_thrust"]
    assert ht["px4_estimate"] is not None and abs(ht["difference_pct"]) < 5.0, ht

