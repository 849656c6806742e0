"""`offboard fly --output actuator` is refused before arming when the autopilot reports
PX4 >= 1.14 (which ignores SET_ACTUATOR_CONTROL_TARGET in offboard): exit 2, one line, no
traceback, nothing armed, no run directory. Against the bundled vehicle with --px4-version,
and against the real PX4 SITL (the `px4` fixture: skipped where none is installed)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from app_support import vehicle

from offboard.app.output import followed_outputs
from sim.vehicle import VehicleOptions

pytestmark = pytest.mark.timeout(120)


def _fly_cli(url: str, tmp_path: Path, output: str = "actuator",
             timeout: float = 60.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run(
        [sys.executable, "-m", "offboard", "fly", "--start", "auto", "--connect", url, "--mission",
         "takeoff_hold_land", "--output", output, "--safety", "lockstep", "--no-dashboard",
         "--log", str(tmp_path / "run")],
        capture_output=True, text=True, env=env, timeout=timeout)


def assert_refused(proc: subprocess.CompletedProcess, tmp_path: Path, version: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert lines[0].startswith("offboard fly: error: --output actuator: the autopilot is "
                               f"PX4 {version}"), lines[0]
    assert "use --output rates" in lines[0]
    assert not (tmp_path / "run").exists()  # refused before anything was logged


def test_rule():
    assert followed_outputs((1, 13, 3)) == ("actuator", "rates", "position")
    assert followed_outputs((1, 12, 0)) == ("actuator", "rates", "position")
    for v in ((1, 14, 0), (1, 17, 0), (2, 0, 0), None):
        assert followed_outputs(v) == ("rates", "position"), v


def test_px4_version_option_validated():
    with pytest.raises(ValueError, match="--px4-version"):
        VehicleOptions(px4_version="1.17").validate()
    assert VehicleOptions(px4_version="1.17.0").px4_version_tuple == (1, 17, 0)
    assert VehicleOptions().px4_version_tuple == (1, 13, 3)  # follows actuator by default


@pytest.mark.slow
def test_actuator_refused_before_arming_on_px4_1_17(tmp_path):
    with vehicle(px4_version="1.17.0") as ep:
        proc = _fly_cli(ep.offboard_url, tmp_path)
        ap = ep.vehicle.autopilot
        assert not ap.armed and ap.mode != "OFFBOARD"
        assert ep.vehicle.counters["setpoints"] == 0  # nothing was streamed either
    assert_refused(proc, tmp_path, "1.17.0")


@pytest.mark.slow
def test_sim_cli_flag_sets_the_reported_version(tmp_path):
    from sim.vehicle import spawn_vehicle

    with spawn_vehicle(["--lockstep", "--px4-version", "1.14.0"]) as ep:
        proc = _fly_cli(ep.offboard_url, tmp_path)
    assert_refused(proc, tmp_path, "1.14.0")


@pytest.mark.slow
def test_actuator_refused_on_real_px4_sitl(px4, tmp_path):
    res = _fly_cli(px4.offboard_url, tmp_path, timeout=60)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr[-2000:]
    assert "the autopilot is PX4 1.1" in lines[0] and "use --output rates" in lines[0]
    assert "armed" not in res.stderr
