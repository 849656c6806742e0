"""PX4 SITL as a vehicle (offboard.px4_sitl) and its ULog (offboard.ulog), no mocks.

Discovery and the start/stop error paths use tiny shell scripts in place of PX4 (fast, always
run). The rest starts the real PX4 SITL (skipped when none is installed): heartbeat identity,
clean shutdown with a complete ULog holding ground truth, and the clock / frame check of
offboard.ulog on a few seconds recorded standing on the ground through the app's MAVSDK link.
"""

from __future__ import annotations

import asyncio
import os
import time
from pathlib import Path

import numpy as np
import pytest

from offboard.config import ConfigError
from offboard.px4_sitl import (
    DEFAULT_LAUNCHER,
    ENV_VAR,
    Px4Launcher,
    Px4SitlError,
    find_px4_sitl,
    group_members,
    instance_free,
    px4_sitl,
)

pytestmark = pytest.mark.timeout(120)


def _script(tmp_path: Path, body: str, name: str = "fake-px4") -> Px4Launcher:
    p = tmp_path / name
    p.write_text("#!/bin/sh\n" + body + "\n")
    p.chmod(0o755)
    return Px4Launcher("script", p)


# ------------------------------------------------------------------------------ discovery
def test_env_var_pointing_at_nothing_is_a_one_line_config_error(tmp_path):
    missing = tmp_path / "no-such-px4"
    with pytest.raises(ConfigError) as e:
        find_px4_sitl({ENV_VAR: str(missing)})
    msg = str(e.value)
    assert "\n" not in msg
    assert ENV_VAR in msg and str(missing) in msg and "expected" in msg
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ConfigError, match="PX4_SITL=.*empty: directory has no"):
        find_px4_sitl({ENV_VAR: str(empty)})


def test_env_var_accepts_a_px4_checkout_a_binary_and_a_script(tmp_path):
    build = tmp_path / "PX4-Autopilot" / "build" / "px4_sitl_default"
    (build / "bin").mkdir(parents=True)
    (build / "etc" / "init.d-posix").mkdir(parents=True)
    px4 = build / "bin" / "px4"
    px4.write_text("#!/bin/sh\n")
    px4.chmod(0o755)
    (build / "bin" / "px4-commander").symlink_to(px4)  # a build dir has the module links

    checkout = find_px4_sitl({ENV_VAR: str(tmp_path / "PX4-Autopilot")})
    assert checkout.kind == "binary" and checkout.path == px4 and checkout.etc == build / "etc"
    argv, env = checkout.command(6, tmp_path / "w", 2.0)
    assert argv == [str(px4), "-d", "-i", "6", "-w", str(tmp_path / "w"), str(build / "etc")]
    # what PX4's own `make px4_sitl sihsim_quadx` target sets
    assert env == {"PX4_SIMULATOR": "sihsim", "PX4_SIM_MODEL": "sihsim_quadx",
                   "PX4_SIM_SPEED_FACTOR": "2"}
    assert find_px4_sitl({ENV_VAR: str(px4)}).etc == build / "etc"

    script = _script(tmp_path, "exit 0", "my-run").path
    s = find_px4_sitl({ENV_VAR: str(script)})
    assert s.kind == "script" and s.source == ENV_VAR
    assert s.command(5, tmp_path, 1.0)[0] == [str(script), "-i", "5", "-w", str(tmp_path),
                                              "-s", "1"]
    script.chmod(0o644)
    with pytest.raises(ConfigError, match="not executable"):
        find_px4_sitl({ENV_VAR: str(script)})


def test_default_is_the_shared_launcher_beside_the_repository():
    if not DEFAULT_LAUNCHER.exists():
        assert find_px4_sitl({}) is None
        pytest.skip(f"{DEFAULT_LAUNCHER} not present on this machine")
    found = find_px4_sitl({})
    assert found is not None and found.kind == "script" and found.source == "default"
    assert found.path == DEFAULT_LAUNCHER


def test_an_instance_whose_port_is_taken_is_not_free(px4_instances):
    import socket

    for n in px4_instances:
        if not instance_free(n):
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 14580 + n))  # what PX4 instance n would bind
            assert not instance_free(n)
        assert instance_free(n)
        return
    pytest.skip("instances 5-7 all busy")


# ------------------------------------------------------------------ start/stop error paths
def test_exit_before_ready_is_one_line_with_output_and_leaves_no_process(tmp_path,
                                                                         px4_instances):
    # the launcher dies but leaves a helper in its group: the group sweep must kill it
    fake = _script(tmp_path, "sleep 60 &\necho 'INFO  [init] starting'\n"
                             "echo 'ERROR [simulator] boom'\nexit 3")
    with pytest.raises(Px4SitlError) as e, \
            px4_sitl(launcher=fake, instances=px4_instances, workdir=tmp_path / "w"):
        pass
    msg = str(e.value)
    assert "\n" not in msg and "status 3" in msg and "boom" in msg
    pid = int((tmp_path / "w" / "px4.pid").read_text())
    assert group_members(pid) == []


def test_no_ready_within_timeout_escalates_to_sigterm(tmp_path, px4_instances):
    # ignores SIGINT (as a wedged PX4 might): stop must go on to SIGTERM
    fake = _script(tmp_path, "trap '' INT\necho 'INFO  [px4] waiting'\nsleep 60")
    t0 = time.monotonic()
    with pytest.raises(Px4SitlError, match=r"not 'Ready for takeoff!' within 1 s.*waiting"), \
            px4_sitl(launcher=fake, instances=px4_instances, workdir=tmp_path / "w",
                     ready_timeout=1.0, sigint_timeout=0.5):
        pass
    assert time.monotonic() - t0 < 5.0
    pid = int((tmp_path / "w" / "px4.pid").read_text())
    assert group_members(pid) == []


# ---------------------------------------------------------------------- real PX4 SITL
@pytest.mark.slow
def test_px4_heartbeat_identity(px4):
    from pymavlink import mavutil

    assert px4.offboard_url == f"udpin://0.0.0.0:{14540 + px4.instance}"
    m = mavutil.mavlink_connection(f"udpin:0.0.0.0:{px4.offboard_port}", source_system=255)
    try:
        t_end = time.monotonic() + 15
        hb = None
        while time.monotonic() < t_end:
            msg = m.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if msg is not None and msg.get_srcComponent() == 1:
                hb = msg
                break
    finally:
        m.close()
    assert hb is not None, "no autopilot HEARTBEAT from PX4 SITL"
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
    assert hb.get_srcSystem() == px4.system_id == px4.instance + 1


def _read_params(port: int, system_id: int, names: list[str], timeout: float = 15.0) -> dict:
    """{name: value} read back from PX4 over its offboard link (PARAM_REQUEST_READ)."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(f"udpin:0.0.0.0:{port}", source_system=255)
    got: dict[str, float] = {}
    try:
        t_end = time.monotonic() + timeout
        m.recv_match(type="HEARTBEAT", blocking=True, timeout=timeout)  # PX4's address known
        while time.monotonic() < t_end and len(got) < len(names):
            for n in names:
                if n not in got:
                    m.mav.param_request_read_send(system_id, 1, n.encode(), -1)
            msg = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
            if msg is not None and msg.param_id in names:
                got[msg.param_id] = msg.param_value
    finally:
        m.close()
    return got


@pytest.mark.slow
def test_px4_param_flag_reaches_px4_merged_over_the_sitl_defaults(tmp_path, px4_instances):
    # --px4-param as `offboard compare` parses it, to a real PX4 through open_vehicle; read
    # back from PX4 itself: the changed SIH airframe, SIH's sensor noise for EKF2 kept, and a
    # parameter nobody named at PX4's default
    import argparse

    from offboard.commands import compare
    from offboard.px4_sitl import load_sitl_params
    from offboard.vehicles import open_vehicle, px4_params_from_args

    ap = argparse.ArgumentParser()
    compare.add_arguments(ap)
    args = ap.parse_args(["--vehicle", "px4", "--px4-param", "SIH_MASS=2.4",
                          "--px4-param", "SIH_T_TAU=0.08", "--px4-param", "SIH_T_TAU=0.07"])
    params = px4_params_from_args(args)
    with open_vehicle("px4", tmp_path, px4_params=params, px4_instances=px4_instances) as v:
        names = ["SIH_MASS", "SIH_T_TAU", "EKF2_GYR_NOISE", "SIH_IXX"]
        got = _read_params(v.px4.offboard_port, v.system_id, names)
    assert set(got) == set(names), got
    assert got["SIH_MASS"] == pytest.approx(2.4, rel=1e-6)
    assert got["SIH_T_TAU"] == pytest.approx(0.07, rel=1e-6)  # the later value wins
    assert got["EKF2_GYR_NOISE"] == pytest.approx(load_sitl_params()["EKF2_GYR_NOISE"], rel=1e-6)
    assert got["SIH_IXX"] == pytest.approx(0.025, rel=1e-6)  # sihsim_quadx's own


async def _record_on_ground(url: str, seconds: float) -> dict[str, np.ndarray]:
    """A flight.csv-like dict through the app's own link: one row per new attitude sample,
    t_vehicle its time, x y z the newest LOCAL_POSITION_NED (as the runtime logs them)."""
    from offboard.app.link.mavsdk_link import MavsdkLink

    link = await MavsdkLink.connect(url, 30.0)
    rows = []
    try:
        await link.set_rates(250.0)
        seq, t_end = 0, time.monotonic() + seconds
        while time.monotonic() < t_end:
            await asyncio.sleep(0.002)
            meas = link.measurement(with_rates=False)
            if meas is None or link.attitude.seq == seq:
                continue
            seq = link.attitude.seq
            rows.append((meas.t, *meas.position, meas.euler[2]))
    finally:
        link.close()
    a = np.array(rows, dtype=float)
    n = len(a)
    return {"t": a[:, 0] - a[0, 0], "t_vehicle": a[:, 0], "x": a[:, 1], "y": a[:, 2],
            "z": a[:, 3], "psi": a[:, 4], "xr": np.zeros(n), "yr": np.zeros(n),
            "zr": np.zeros(n), "psir": np.zeros(n), "phase": np.full(n, "tracking")}


@pytest.mark.slow
def test_px4_stops_cleanly_and_its_ulog_aligns_with_the_app_log(px4):
    from offboard import ulog

    log = asyncio.run(_record_on_ground(px4.offboard_url, 5.0))
    assert len(log["t"]) > 300  # ~200 Hz asked 250

    t0 = time.monotonic()
    assert px4.stop() == 0
    stop_s = time.monotonic() - t0
    assert group_members(px4.process.pid) == []
    assert not any(str(px4.workdir) in _cmdline(p) for p in _all_pids())
    path = px4.newest_ulog()
    assert path is not None and path.stat().st_size > 100_000
    assert ulog.ulog_complete(path)

    u = ulog.load(path, [ulog.LPOS, ulog.LPOS_GT, ulog.ATT_GT])
    assert len(ulog.topic(u, ulog.LPOS_GT)["x"]) > 100

    r = ulog.ground_truth_rmse(log, path)
    a = r["alignment"]
    # same clock: every logged row is (float32-exactly) a ULog sample, within a sample period
    assert a["max_err_best_m"] < 0.005 and a["matched_fraction"] > 0.9
    assert abs(a["match_dt_median_s"]) < 0.010
    assert r["rows"] > 300
    # ground truth frame: SIH starts the vehicle at its own origin; the EKF's origin (first
    # GNSS fix) sits some decimetres away, known from the two reference points
    e = ulog.estimate_error(path, log["t_vehicle"][0], log["t_vehicle"][-1])
    assert np.all(np.abs(np.array(e["mean_raw"]) + e["origin_offset"]
                         - np.array(e["mean"])) < 1e-6)
    assert np.all(np.abs(e["origin_offset"]) < 5.0)
    assert max(abs(v) for v in e["mean"][:2]) < 0.5  # horizontal EKF error standing still
    params = ulog.ulog_params(path)
    assert params["MAV_SYS_ID"] == px4.system_id and params["SYS_AUTOSTART"] == 10040
    # SIH's sensor noise told to EKF2 at boot (config/sim/px4_sitl.yaml, PX4_PARAM_*)
    from offboard.px4_sitl import load_sitl_params
    for name, value in load_sitl_params().items():
        assert params[name] == pytest.approx(value, rel=1e-6), (name, params[name])
    print(f"\nPX4 ready after {px4.ready_after:.1f} s, stopped in {stop_s:.2f} s; "
          f"alignment {a}; origin offset {np.round(e['origin_offset'], 3)} m; "
          f"est-gt on ground mean raw {np.round(e['mean_raw'], 3)} / EKF frame "
          f"{np.round(e['mean'], 3)} rms {np.round(e['rms'], 3)} m")


def _all_pids() -> list[int]:
    return [int(d) for d in os.listdir("/proc") if d.isdigit()]


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""
