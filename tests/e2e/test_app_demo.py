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
