"""`offboard sweep` end to end on Dask: a LocalCluster, resume, a bad spec, and a separately
started `dask scheduler` + `dask worker`.

Each sweep is 2 controllers x 2 winds x 2 delays of 1 s flights; DOB-CSMC with a 10-period
(40 ms) control delay diverges (tilt beyond 90 deg within 1 s), EHGO-FL does not."""

from __future__ import annotations

import csv
import json
import math
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image
import pytest

from offboard.cli import main
from offboard.sweep.runner import COLUMNS

REPO = Path(__file__).resolve().parents[2]
SPEC = """\
name: test
mission: hold_circle_hold_smooth
t_end: 1.0
sim: windy
controllers: [ehgo-fl, dob-csmc]
gains: {{ehgo-fl: paper_hw_ekf}}
seeds: [0]
grid:
  wind: {winds}
  delay_periods: [0, 10]
fixed:
  position_error_m: 0.5
heatmap: {{x: wind, y: delay_periods}}
"""


def write_spec(path: Path, winds=(0.0, 3.0)) -> Path:
    path.write_text(SPEC.format(winds=list(winds)))
    return path


def sweep(capsys, *args) -> dict:
    rc = main(["sweep", *args, "--json"])
    assert rc == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def rows(out: Path) -> list[dict]:
    with open(out / "flights.csv", newline="") as f:
        r = csv.DictReader(f)
        assert tuple(r.fieldnames) == COLUMNS
        return list(r)


@pytest.mark.slow  # starts Dask workers or an `offboard` subprocess
def test_local_cluster_end_to_end_then_resume(tmp_path, capsys):
    spec = write_spec(tmp_path / "s.yaml")
    out = tmp_path / "out"
    s = sweep(capsys, "--spec", str(spec), "--out", str(out), "--workers", "2")
    table = rows(out)
    assert len(table) == 8 and len({r["key"] for r in table}) == 8
    assert s["this_run"]["flights"] == 8 and s["this_run"]["workers"] == 2
    by = {(r["controller"], float(r["wind"]), int(r["delay_periods"])): r for r in table}
    # the known-diverging point is flagged, with its reason and no RMSe
    for w in (0.0, 3.0):
        d = by["dob-csmc", w, 10]
        assert d["diverged"] == "True" and "tilt" in d["reason"] and d["rmse_total"] == "nan"
        ok = by["ehgo-fl", w, 0]
        assert ok["diverged"] == "False" and 0.0 < float(ok["rmse_total"]) < 1.0
        # the paper's RMSe: the total is the sum of the four terms, each its own axis's
        terms = [float(ok[f"rmse_{a}"]) for a in ("x", "y", "z", "psi")]
        assert math.isclose(sum(terms), float(ok["rmse_total"]), rel_tol=1e-9), ok
        assert min(terms[:3]) > 0.0 and len(set(terms)) == 4, ok
    assert {r["worker"] for r in table}.__len__() == 2  # both workers flew
    c = s["controllers"]
    assert c["dob-csmc"]["diverged"] == 2 and c["ehgo-fl"]["diverged"] == 0
    assert c["dob-csmc"]["first_divergence"]["delay_periods"] == 10
    assert c["dob-csmc"]["first_divergence"]["wind"] == 0.0  # closest to nominal first
    assert json.loads((out / "summary.json").read_text())["done"] == 8
    assert "dob-csmc" in (out / "divergence.md").read_text()
    for name in ("ehgo-fl", "dob-csmc"):
        img = matplotlib.image.imread(out / f"heatmap_{name}.png")
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
        assert img[..., :3].std() > 0.05  # not a blank canvas

    # resume: the same spec flies nothing; one more wind value flies only its 4 flights
    s2 = sweep(capsys, "--spec", str(spec), "--out", str(out), "--workers", "1")
    assert s2["this_run"] == {"flights": 0, "skipped": 8}
    assert len(rows(out)) == 8
    write_spec(spec, winds=(0.0, 3.0, 6.0))
    s3 = sweep(capsys, "--spec", str(spec), "--out", str(out), "--workers", "1")
    assert s3["this_run"]["flights"] == 4 and s3["this_run"]["skipped"] == 8
    table = rows(out)
    assert len(table) == 12 and {float(r["wind"]) for r in table} == {0.0, 3.0, 6.0}
    assert s3["done"] == 12


@pytest.mark.slow  # starts Dask workers or an `offboard` subprocess
@pytest.mark.parametrize("body, key", [
    ("grid:\n  wind: [0, fast]\n", "grid.wind[1]"),
    ("grid:\n  wnd: [0]\n", "grid.wnd"),
    ("grid:\n  jacobian_placement: [plant, observer]\n", "grid.jacobian_placement"),
    ("controllers: [ehgo-rls-di, px4-native]\ngrid:\n  wind: [0]\n", "controllers"),
])
def test_bad_spec_is_one_line_exit_2(tmp_path, body, key):
    spec = tmp_path / "bad.yaml"
    spec.write_text("name: bad\n" + body)
    p = subprocess.run([sys.executable, "-m", "offboard", "sweep", "--spec", str(spec),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True,
                       cwd=REPO, timeout=60)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr
    assert str(spec) in lines[0] and key in lines[0] and "expected" in lines[0]
    assert not (tmp_path / "o" / "flights.csv").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen([str(exe), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, cwd=REPO)


@pytest.fixture
def dask_cluster():
    """`dask scheduler` and one `dask worker` (no nanny: the flights run in its own process),
    on free ports; stopped after the test."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port),
                   "--dashboard-address", ":0", "--no-show")]
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                assert procs[0].poll() is None, procs[0].stderr.read()
                time.sleep(0.2)
        procs.append(_dask("worker", addr, "--nthreads", "1", "--no-nanny",
                           "--host", "127.0.0.1", "--dashboard-address", ":0"))
        from distributed import Client

        with Client(addr, timeout="20s") as c:
            c.wait_for_workers(1, timeout=30)
        yield addr, procs[1].pid
    finally:
        for p in reversed(procs):  # worker first, then the scheduler
            p.terminate()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.mark.slow  # starts Dask workers or an `offboard` subprocess
def test_against_a_separately_started_scheduler_and_worker(tmp_path, capsys, dask_cluster):
    """Ctrl-C keeps the finished flights (exit 130), and a rerun on the external cluster flies
    exactly the rest, every flight in the external worker's process."""
    addr, worker_pid = dask_cluster
    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC.format(winds=[0.0, 3.0, 6.0]).replace("t_end: 1.0", "t_end: 2.0"))
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "offboard", "sweep", "--spec", str(spec),
                          "--out", str(out), "--scheduler", addr], cwd=REPO,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and p.poll() is None:
            if (out / "flights.csv").exists() and len(rows(out)) >= 2:
                break
            time.sleep(0.1)
        p.send_signal(signal.SIGINT)
        rc = p.wait(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 130, p.stderr.read()
    kept = rows(out)
    assert 2 <= len(kept) < 12
    assert json.loads((out / "summary.json").read_text())["done"] == len(kept)

    s = sweep(capsys, "--spec", str(spec), "--out", str(out), "--scheduler", addr)
    assert s["this_run"]["flights"] == 12 - len(kept) and s["this_run"]["scheduler"] == addr
    table = rows(out)
    assert len(table) == 12 and len({r["key"] for r in table}) == 12
    # every flight ran in the external worker's process (so not here, nor in a LocalCluster
    # the sweep made itself), and the run reports that cluster's one worker, not the CPU count
    assert {r["worker"].rsplit(":", 1)[1] for r in table} == {str(worker_pid)}
    assert s["this_run"]["workers"] == 1, s["this_run"]
    assert s["controllers"]["dob-csmc"]["diverged"] == 3
