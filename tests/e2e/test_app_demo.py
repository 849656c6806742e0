"""`offboard demo` end to end (the real command: bundled vehicle subprocess in real time, wind
and Dryden gusts, MAVSDK, log + tlog + Fig. 6 plot), on a short mission to stay quick."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.app_support import assert_hold_rmse

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

HOLD = "name: hold4\nframe: relative\nstart_altitude: 2.0\nsegments:\n" \
       "  - {type: hold, duration: 4.0}\n"


def test_demo_json(tmp_path):
    m = tmp_path / "hold4.yaml"
    m.write_text(HOLD)
    p = subprocess.run([sys.executable, "-m", "offboard", "demo", "--json", "--mission", str(m),
                        "--log", str(tmp_path / "demo")], capture_output=True, text=True,
                       timeout=110)
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(p.stdout.strip().splitlines()[-1])
    assert set(d) >= {"rmse", "timing", "failsafe", "log", "plot"}
    assert d["failsafe"] is None
    assert set(d["rmse"]) == {"x", "y", "z", "psi", "total"}
    assert_hold_rmse(("hold4", "ehgo-rls-di", 7), m, d["rmse"]["total"])  # the demo's seed
    assert set(d["timing"]) == {"period_err_p99_ms", "latency_p99_ms", "overruns"}
    assert Path(d["plot"]).stat().st_size > 20000
    run = Path(d["log"]).parent
    assert (run / "flight.tlog").stat().st_size > 10000 and (run / "events.txt").is_file()


@pytest.mark.slow
def test_demo_flies_the_controller_output_and_environment_it_is_given(tmp_path):
    """--controller pid --output rates --sim default --seed 3: the log says PID on rates, the
    vehicle itself says it ran that environment and seed (its vehicle.txt in the run directory:
    the demo's default seed is 7), and the calm default environment (no wind, ideal sensors)
    holds far tighter than windy."""
    from offboard.log import read_meta

    m = tmp_path / "hold4.yaml"
    m.write_text(HOLD)
    p = subprocess.run([sys.executable, "-m", "offboard", "demo", "--json", "--no-plot",
                        "--mission", str(m), "--controller", "pid", "--output", "rates",
                        "--sim", "default", "--seed", "3", "--log", str(tmp_path / "demo")],
                       capture_output=True, text=True, timeout=110)
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(p.stdout.strip().splitlines()[-1])
    meta = read_meta(d["log"])
    assert meta["controller"].lower().startswith("pid") and meta["output"] == "rates", meta
    assert d["failsafe"] is None and d["plot"] is None
    said = (Path(d["log"]).parent / "vehicle.txt").read_text()
    assert "environment default, seed 3." in said and "ran " in said, said  # ... and its summary
    # calm air, ideal sensors: measured 0.0002 m total; the windy demo hold (seed 7) is
    # 0.044-0.058 (tests/app_support.py), so a demo that flew windy fails here
    assert d["rmse"]["total"] < 0.01, d["rmse"]
