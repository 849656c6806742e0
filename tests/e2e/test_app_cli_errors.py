"""Bad input to the app commands: one line on stderr naming the problem, exit code 2, no
traceback, and nothing flown (subprocess, the real CLI)."""

import subprocess
import sys

import pytest

pytestmark = pytest.mark.timeout(60)


def _run(*args, timeout=40):
    p = subprocess.run([sys.executable, "-m", "offboard", *args], capture_output=True,
                       text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def assert_one_line_error(rc, err, *words):
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], lines[0]


def test_bad_mission_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nframe: relative\nstart_altitude: 3\nsegments:\n"
                   "  - {type: hold, duration: -1}\n")
    rc, _, err = _run("fly", "--connect", "udpin://127.0.0.1:9", "--mission", str(bad),
                      "--no-dashboard")
    assert_one_line_error(rc, err, "bad.yaml", "duration")


def test_missing_mission(tmp_path):
    rc, _, err = _run("fly", "--connect", "udpin://127.0.0.1:9", "--mission", "no_such_mission",
                      "--no-dashboard")
    assert_one_line_error(rc, err, "no_such_mission")


def test_bad_gains(tmp_path):
    bad = tmp_path / "gains.yaml"
    bad.write_text("this: [is, not, a, gains, file\n")
    rc, _, err = _run("fly", "--connect", "udpin://127.0.0.1:9", "--mission", "hold_circle_hold",
                      "--gains", str(bad), "--no-dashboard")
    assert_one_line_error(rc, err, "gains.yaml")


def test_campaign_bad_gains_before_any_vehicle(tmp_path):
    bad = tmp_path / "gains.yaml"
    bad.write_text("extends: paper_hw\ntranslational: {k1: [4, 4]}\n")
    rc, _, err = _run("campaign", "--faults", "clean", "--gains", str(bad), "--out",
                      str(tmp_path / "out"))
    assert_one_line_error(rc, err, "gains.yaml", "k1")
    assert not (tmp_path / "out" / "clean").exists()  # nothing flown


def test_bad_safety_file(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text("geofence: {radius: -3, altitude_min: 0, altitude_max: 5}\n")
    rc, _, err = _run("fly", "--connect", "udpin://127.0.0.1:9", "--mission", "square",
                      "--safety", str(bad), "--no-dashboard")
    assert_one_line_error(rc, err, "s.yaml", "radius")


@pytest.mark.parametrize("url", ["bogus://x", "udpin://0.0.0.0:99999", "serial:///dev/nonexistent:57600"])
def test_bad_url(url):
    rc, _, err = _run("fly", "--connect", url, "--mission", "square", "--no-dashboard")
    assert_one_line_error(rc, err, "cannot open", url)


def test_no_vehicle_times_out():
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc, _, err = _run("fly", "--connect", f"udpin://127.0.0.1:{port}", "--mission", "square",
                      "--timeout", "1.5", "--no-dashboard")
    assert_one_line_error(rc, err, "no autopilot", "1.5 s")


def test_report_bad_log(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    rc, _, err = _run("report", str(p))
    assert_one_line_error(rc, err, "x.csv", "not a flight log")
    rc, _, err = _run("report", str(tmp_path / "missing.csv"))
    assert_one_line_error(rc, err, "missing.csv")


def test_bad_airframe_file(tmp_path):
    bad = tmp_path / "af.yaml"
    bad.write_text("name: af\nmass: -1\n")
    rc, _, err = _run("fly", "--connect", "udpin://127.0.0.1:9", "--mission", "square",
                      "--airframe", str(bad), "--no-dashboard")
    assert_one_line_error(rc, err, "af.yaml")


def test_bad_discrete_settings_file(tmp_path):
    bad = tmp_path / "disc.yaml"
    bad.write_text("foo: 1\n")
    rc, _, err = _run("reproduce", "discrete", "--settings", str(bad))
    assert_one_line_error(rc, err, "disc.yaml", "missing required key")


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_cluster_flags_are_checked_alike(command):
    # sweep and tune share add_cluster_arguments / cluster_workers (offboard.sweep.runner)
    rc, _, err = _run(command, "--workers", "0")
    assert_one_line_error(rc, err, "--workers", ">= 1")
    rc, _, err = _run(command, "--workers", "2", "--scheduler", "tcp://127.0.0.1:9")
    assert_one_line_error(rc, err, "--workers", "not with --scheduler")


def test_rt_priority_out_of_range():
    rc, _, err = _run("fly", "--connect", "udpin://127.0.0.1:9", "--mission", "square",
                      "--rt-priority", "0", "--no-dashboard")
    assert_one_line_error(rc, err, "--rt-priority", "1..99")


def test_rt_priority_without_the_capability_flies_on_at_normal_priority():
    """Without CAP_SYS_NICE (dropped by setpriv, as for a normal user) SCHED_FIFO is refused:
    a one-line note, and the command goes on (here to the next problem: no autopilot)."""
    import shutil

    from sim.vehicle import free_udp_port

    setpriv = shutil.which("setpriv")
    assert setpriv, "util-linux setpriv is needed to drop CAP_SYS_NICE"
    p = subprocess.run([setpriv, "--bounding-set=-sys_nice", "--inh-caps=-sys_nice",
                        sys.executable, "-m", "offboard", "fly", "--rt-priority", "10",
                        "--connect", f"udpin://127.0.0.1:{free_udp_port()}", "--mission",
                        "square", "--timeout", "1.5", "--no-dashboard"],
                       capture_output=True, text=True, timeout=40)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert "--rt-priority 10: not applied" in lines[0] and "normal priority" in lines[0]
    assert "no autopilot" in lines[1]


@pytest.mark.parametrize("args, words", [
    (("compare", "--vehicle", "px4", "--px4-param", "SIH_MASS"), ("--px4-param", "NAME=VALUE")),
    (("compare", "--vehicle", "px4", "--px4-param", "sih_mass=2"), ("--px4-param", "'sih_mass=2'")),
    (("demo", "--vehicle", "px4", "--px4-param", "SIH_MASS=heavy"), ("--px4-param", "number")),
    (("compare", "--px4-param", "SIH_MASS=2.4"), ("--px4-param", "--vehicle px4")),
    (("demo", "--vehicle", "bundled", "--px4-param", "SIH_MASS=2.4"), ("--px4-param", "px4")),
])
def test_bad_px4_param_before_any_vehicle(tmp_path, args, words):
    rc, _, err = _run(*args, "--log", str(tmp_path / "runs"))
    assert_one_line_error(rc, err, *words)
    assert not (tmp_path / "runs").exists()  # nothing started
