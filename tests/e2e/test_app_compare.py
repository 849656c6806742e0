"""`offboard compare` end to end: two controllers, each against a fresh bundled vehicle (same
wind seed, lockstep), Table 2 style output with improvement percentages and paper values."""

import json
import subprocess
import sys

import pytest

from tests.app_support import assert_hold_rmse

pytestmark = [pytest.mark.slow, pytest.mark.timeout(150)]

HOLD = "name: hold3\nframe: relative\nstart_altitude: 2.0\nsegments:\n" \
       "  - {type: hold, duration: 3.0}\n"


#: failsafe reasons of an app loop that cannot keep up with the telemetry (offboard/app/runtime.py)
STARVED = ("stale telemetry", "stale position")


def test_compare_two_controllers_json(tmp_path):
    m = tmp_path / "hold3.yaml"
    m.write_text(HOLD)
    p = subprocess.run([sys.executable, "-m", "offboard", "compare", "--mission", str(m),
                        "--controllers", "ehgo-rls-di,pid", "--seed", "3", "--json", "--log",
                        str(tmp_path / "cmp")], capture_output=True, text=True, timeout=140)
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(p.stdout)
    assert set(d["controllers"]) == {"ehgo-rls-di", "pid"}
    for c in d["controllers"].values():
        assert c["end"] == "complete"
    for name, c in d["controllers"].items():
        assert_hold_rmse(("hold3", name, 3), m, c["rmse"]["total"])
    imp = d["improvement_pct"]["ehgo-rls-di vs pid"]
    r0, r1 = (d["controllers"][k]["rmse"]["total"] for k in ("ehgo-rls-di", "pid"))
    assert r0 < r1, (r0, r1)  # the ranking the offline runs give (0.10 against 0.28) holds
    assert imp["total"] == pytest.approx(100 * (r1 - r0) / r1, abs=0.06)
    assert d["paper"]["ehgo-rls-di"]["total"] == 0.4776
    assert (tmp_path / "cmp" / "compare.json").is_file()


def test_compare_airframe_for_all_gains_for_the_ehgo_controllers_only(tmp_path):
    m = tmp_path / "hold3.yaml"
    m.write_text(HOLD)
    p = subprocess.run([sys.executable, "-m", "offboard", "compare", "--mission", str(m),
                        "--controllers", "ehgo-rls-di,pid", "--airframe", "px4_sih", "--gains",
                        "px4_sih", "--json", "--log", str(tmp_path / "cmp")],
                       capture_output=True, text=True, timeout=140)
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(p.stdout)
    assert (d["airframe"], d["gains"], d["px4_params"]) == ("px4_sih", "px4_sih", None)
    head = {}
    for name in ("ehgo-rls-di", "pid"):  # what each flight logged it flew with
        lines = (tmp_path / "cmp" / name / "flight.csv").read_text().splitlines()[:12]
        head[name] = {k.strip("# "): v.strip() for k, _, v in
                      (ln.partition(":") for ln in lines if ln.startswith("# "))}
    assert head["ehgo-rls-di"]["airframe"] == head["pid"]["airframe"] == "px4_sih"
    assert head["ehgo-rls-di"]["gains"] == "px4_sih"
    assert head["pid"]["gains"] == "default"  # EHGO gains would not load as PID gains


def test_compare_rejects_unknown_controller():
    p = subprocess.run([sys.executable, "-m", "offboard", "compare", "--controllers",
                        "ehgo-rls-di,nope"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "nope" in p.stderr and "Traceback" not in p.stderr


def test_compare_speed_runs_the_vehicle_faster_than_wall_time(tmp_path):
    """--speed 1.5: no lockstep, the vehicle's clock runs faster than the wall clock (the flight
    log's vehicle time against the loop's measured wall periods), with the real-time safety
    limits. On a starved CI machine a paced flight may fail safe because the app cannot keep up
    with 375 Hz of telemetry (its loop misses samples: a stale failsafe); the exit code must say
    so, the test warns which controller it did not judge and why, and the flights that completed
    are judged. Any other failsafe fails the test: a vehicle clock that jumps or a controller
    that cannot fly the faster vehicle is the behaviour under test."""
    import warnings

    import numpy as np

    from offboard.log import read_log

    m = tmp_path / "hold3.yaml"
    m.write_text(HOLD)
    p = subprocess.run([sys.executable, "-m", "offboard", "compare", "--mission", str(m),
                        "--controllers", "ehgo-rls-di,pid", "--speed", "1.5", "--json", "--log",
                        str(tmp_path / "cmp")], capture_output=True, text=True, timeout=140)
    assert "Traceback" not in p.stderr, p.stderr[-2000:]
    d = json.loads(p.stdout)
    assert d["clock"] == "1.5x"
    ends = {n: c["end"] for n, c in d["controllers"].items()}
    assert p.returncode == (0 if all(e == "complete" for e in ends.values()) else 1), ends
    for name, c in d["controllers"].items():
        if c["end"] != "complete":
            assert str(c["failsafe"]).startswith(STARVED), (name, c["end"], c["failsafe"])
            warnings.warn(f"compare --speed 1.5: {name} not judged, it failed safe on a "
                          f"starved host: {c['failsafe']}", stacklevel=1)
    done = [c for c in d["controllers"].values() if c["end"] == "complete"]
    assert done, ends
    for c in done:
        log = read_log(c["log"])
        tr = log["phase"] == "tracking"
        vehicle_s = float(log["t_vehicle"][tr][-1] - log["t_vehicle"][tr][0])
        wall_s = float(np.sum(log["period_ms"][tr][1:])) * 1e-3
        # a vehicle ignoring --speed gives 1.0; measured 1.8-2.2 at --speed 2 with the machine
        # busy (the logged periods leave out the stale re-sends, so it can read above F)
        assert vehicle_s / wall_s > 1.2, (vehicle_s, wall_s)
