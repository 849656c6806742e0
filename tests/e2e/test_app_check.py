"""`offboard check` against the real vehicles: a default PX4 SITL passes (start auto; start pilot
once a joystick streams MANUAL_CONTROL on the ground-station port), a PX4 SITL booted with a
dangerous offboard-loss parameter fails naming it, the bundled vehicle runs and reports, and
bad input or no vehicle is one line and exit 2."""

from __future__ import annotations

import contextlib
import json
import socket
import subprocess
import sys
import time

import pytest

from offboard.px4_sitl import find_px4_sitl, load_sitl_params
from offboard.vehicles import VehicleKind, open_vehicle
from tools.pilot import Pilot

TEST_INSTANCES = range(5, 8)  # tests/conftest.py: the instances tests may start


def check(url: str, *args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "offboard", "check", "--connect", url, *args],
                          capture_output=True, text=True, timeout=timeout)


def rows(res: subprocess.CompletedProcess) -> dict[str, dict]:
    return {r["check"]: r for r in json.loads(res.stdout)["rows"]}


@pytest.mark.slow
def test_check_passes_on_default_px4_and_needs_a_joystick_for_a_pilot_start(px4):
    auto = check(px4.offboard_url, "--start", "auto", "--airframe", "px4_sih", "--json")
    assert auto.returncode == 0, auto.stderr
    r = rows(auto)
    for name in ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_RCL_EXCEPT", "NAV_DLL_ACT",
                 "GF_ACTION", "battery", "estimator", "PX4 version", "hover thrust",
                 "ATTITUDE rate", "LOCAL_POSITION_NED rate", "link round trip"):
        assert r[name]["status"] != "FAIL", r[name]
    assert r["estimator"]["status"] == "PASS" and r["PX4 version"]["seen"].startswith("1.")
    assert r["RC / joystick"]["seen"] == "absent"

    # paper_hw (fly's default airframe) predicts 0.317 hover thrust; PX4's SIH quad needs ~0.5,
    # but on the ground PX4 only has MPC_THR_HOVER at its default 0.5: a warning (the hover
    # test below fails it in the air)
    wrong = check(px4.offboard_url, "--start", "auto", "--json")
    assert wrong.returncode == 0
    assert rows(wrong)["hover thrust"]["status"] == "WARN"

    pilot = check(px4.offboard_url, "--start", "pilot", "--airframe", "px4_sih", "--json")
    assert pilot.returncode == 2
    assert rows(pilot)["RC / joystick"]["status"] == "FAIL"
    assert "RC / joystick absent" in pilot.stderr.strip().splitlines()[-1]

    with Pilot.for_px4(px4.instance) as p:  # a ground station with a joystick (tools/pilot.py)
        p.joystick(True)
        time.sleep(2.0)  # PX4 reports manual control present within ~1 s (SYS_STATUS)
        joy = check(px4.offboard_url, "--start", "pilot", "--airframe", "px4_sih", "--json")
    assert joy.returncode == 0, joy.stderr
    assert rows(joy)["RC / joystick"]["seen"] == "present"

    # PX4 fact (measured): once manual control was present and stopped, PX4 refuses to arm
    time.sleep(1.5)
    after = check(px4.offboard_url, "--start", "auto", "--airframe", "px4_sih", "--json")
    assert after.returncode == 2
    arming = rows(after)["arming checks"]
    # after waiting arm_wait for the checks to pass, the row names PX4's own reason (its
    # health-and-arming-checks report, measured), not only that it refuses
    assert arming["status"] == "FAIL", arming
    assert arming["seen"] == "PX4 refuses to arm: No manual control input", arming


@pytest.mark.slow
@pytest.mark.parametrize("name, value, shown", [("COM_OF_LOSS_T", 5.0, "COM_OF_LOSS_T 5 s"),
                                                ("COM_OBL_RC_ACT", 7, "COM_OBL_RC_ACT 7 (Disarm)")])
def test_check_fails_naming_a_dangerous_px4_parameter(tmp_path, name, value, shown):
    if find_px4_sitl() is None:
        pytest.skip("no PX4 SITL")
    with open_vehicle(VehicleKind.PX4, tmp_path, px4_instances=TEST_INSTANCES,
                      px4_params={**load_sitl_params(), name: value}) as sitl:
        res = check(sitl.url, "--start", "auto", "--airframe", "px4_sih")
        # and `fly` runs the same check before it arms: refused in one line, nothing flown
        fly = subprocess.run([sys.executable, "-m", "offboard", "fly", "--connect",
                              sitl.url, "--mission", "takeoff_hold_land", "--start",
                              "auto", "--airframe", "px4_sih", "--gains", "px4_sih",
                              "--no-dashboard", "--log", str(tmp_path / "run")],
                             capture_output=True, text=True, timeout=90)
    fly_err = fly.stderr.strip().splitlines()
    assert fly.returncode == 2 and len(fly_err) == 1, fly.stderr[-2000:]
    assert fly_err[0].startswith("offboard fly: error: refusing to arm: preflight failed")
    assert shown in fly_err[0]
    assert not (tmp_path / "run").exists()
    assert res.returncode == 2, res.stdout
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in res.stderr
    assert err[0].startswith("offboard check: preflight failed (") and shown in err[0]
    assert name in res.stdout  # the table names it too


@pytest.mark.slow
def test_check_runs_and_reports_on_the_bundled_vehicle(bundled_realtime):
    res = check(bundled_realtime.offboard_url, "--start", "auto", "--output", "actuator",
                "--json")
    assert res.returncode == 0, res.stderr
    r = rows(res)
    assert r["PX4 version"]["status"] == "PASS"  # it says it is PX4 1.13: actuator followed
    assert r["COM_OBL_RC_ACT"]["seen"] == "4 (Land)"  # the bundled vehicle's own default
    assert r["battery"]["status"] == "PASS" and "4S" in r["battery"]["seen"]  # as PX4 SITL
    assert r["hover thrust"]["status"] == "PASS"  # paper_hw is what it flies
    assert r["estimator"]["status"] == "PASS"  # ESTIMATOR_STATUS, as PX4 sends it


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_check_without_a_vehicle_is_one_line():
    res = check(f"udpin://127.0.0.1:{_free_udp_port()}", "--timeout", "1", timeout=30)
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0 and "Traceback" not in res.stderr
    assert "no autopilot heard" in res.stderr


def test_check_bad_thresholds_file_is_one_line(tmp_path):
    bad = tmp_path / "pf.yaml"
    bad.write_text("offboard_loss: {max_timeout: -1}\n")
    res = check("udpin://127.0.0.1:1", "--preflight", str(bad), timeout=30)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "pf.yaml: offboard_loss.max_timeout: expected a number > 0" in res.stderr


@pytest.mark.slow
def test_preflight_in_a_hover_measures_the_thrust_px4_commands(px4):
    """In the air (as after a pilot's takeoff) the hover row reads ATTITUDE_TARGET.thrust, the
    thrust PX4 commands, not the MPC_THR_HOVER parameter: on the SIH quad 0.49-0.50 against
    px4_sih's predicted 0.491 (measured 0.494 mean over 3 s); paper_hw's 0.317 fails."""
    import asyncio

    from offboard.airframe import load_airframe
    from offboard.app.link.mavsdk_link import MavsdkLink
    from offboard.app.preflight import Start, Status, preflight
    from offboard.app.safety import load_safety

    async def fly_up_and_check():
        link = await MavsdkLink.connect(px4.offboard_url, 20.0)
        try:
            link.authority.claim()  # this test flies the vehicle itself (as an auto start)
            await link.arm()
            await link.takeoff(2.5)
            t_end = time.monotonic() + 40.0
            while time.monotonic() < t_end:  # up and in Hold, slow
                pv = link.value("posvel")
                if pv is not None and -pv.position[2] > 2.2 and \
                        link.value("flight_mode") == "AUTO.LOITER" and \
                        sum(v * v for v in pv.velocity) < 0.04:
                    break
                await asyncio.sleep(0.1)
            await asyncio.sleep(2.0)
            limits = load_safety("default")
            return [await preflight(link, load_airframe(name), "rates", Start.AUTO, limits)
                    for name in ("px4_sih", "paper_hw")]
        finally:
            with contextlib.suppress(Exception):
                link.authority.request("AUTO.LAND", disarm=True)
                await link.land()
            link.close()

    report, wrong = asyncio.run(fly_up_and_check())
    hover = report.row("hover thrust")
    assert hover.seen.startswith("ATTITUDE_TARGET in hover"), hover
    assert hover.status is Status.PASS, hover
    assert report.row("arming checks").seen == "armed"
    # paper_hw's 0.317 against the ~0.49 PX4 commands: the wrong airframe, measured
    assert wrong.row("hover thrust").status is Status.FAIL, wrong.row("hover thrust")
    assert "hover thrust" in wrong.summary()


@pytest.mark.slow
def test_check_before_arming_refuses_in_one_line_and_logs_every_row(bundled_realtime):
    """fly's call: on the bundled vehicle, passes and logs each row; after a ground station
    sets COM_OBL_RC_ACT to 6 (Terminate) it refuses with the one-line summary."""
    import asyncio

    from mavsdk.asyncio.plugins.param import ParamAsync

    from offboard.airframe import load_airframe
    from offboard.app.link.mavsdk_link import LinkError, MavsdkLink
    from offboard.app.preflight import Start, check_before_arming
    from offboard.app.safety import load_safety
    from offboard.mission import load_mission

    args = (load_airframe("paper_hw"), "actuator", Start.AUTO, load_safety("default"))
    lines: list[str] = []

    async def run():
        url = bundled_realtime.offboard_url
        link = await MavsdkLink.connect(url, 10.0)
        report = await check_before_arming(link, url, *args, mission=load_mission("square"),
                                           log=lines.append)
        await ParamAsync(link.system).set_param_int("COM_OBL_RC_ACT", 6)
        try:
            await check_before_arming(link, url, *args)
        except LinkError as e:
            return report, str(e)
        finally:
            link.close()
        return report, None

    report, refusal = asyncio.run(run())
    rows = [ln for ln in lines if ln.startswith("preflight ")]
    assert not report.failed and len(rows) == len(report.rows)
    assert report.rows[0].check == "link budget"  # the budget comes first, as its own row
    assert all(ln.startswith(("preflight ", "link budget")) for ln in lines), lines
    assert refusal is not None and "\n" not in refusal
    assert refusal.startswith("refusing to arm: preflight failed (1): COM_OBL_RC_ACT 6 "
                              "(Terminate)"), refusal
