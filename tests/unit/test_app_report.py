"""`offboard report` on a flight log, the Table 2 layout, and the dashboard's rendering."""

import io
import json
import subprocess
import sys

import pytest

from offboard.app.results import PAPER_TABLE2, log_rmse, print_rmse_table
from offboard.log import FlightLog

pytestmark = pytest.mark.timeout(60)

EXTRA = ["t_vehicle", "sp_roll", "sp_pitch", "sp_yaw", "sp_thrust", "period_ms", "compute_ms",
         "latency_ms", "phase", "failsafe"]


def _write_log(path, n=500, err=0.1):
    with FlightLog(path, extra_columns=EXTRA, meta={"controller": "ehgo-rls-di"}) as log:
        for i in range(n):
            t = i * 0.004 - 0.4
            phase = "prestream" if t < 0 else "tracking"
            log.write_row({"t": t, "x": err, "y": -err, "z": -5.0, "xr": 0.0, "yr": 0.0,
                           "zr": -5.0 + err, "vxr": 0, "vyr": 0, "vzr": 0, "phi": 0, "theta": 0,
                           "psi": 0.0, "psir": 0.0, "thrust": 11.4, "tau_x": 0, "tau_y": 0,
                           "tau_z": 0, "phi_v": 0, "theta_v": 0, "p_sp": 0, "q_sp": 0,
                           "r_sp": 0, "segment": "hold" if t >= 0 else "prestream",
                           "t_vehicle": t, "sp_roll": 0, "sp_pitch": 0, "sp_yaw": 0,
                           "sp_thrust": 0.3, "period_ms": 4.0 + 0.1 * (i % 3 - 1),
                           "compute_ms": 0.1, "latency_ms": 0.5, "phase": phase,
                           "failsafe": ""})


def test_rmse_uses_the_tracking_window_only(tmp_path):
    from offboard.log import read_log

    p = tmp_path / "flight.csv"
    _write_log(p, err=0.1)
    r = log_rmse(read_log(p))
    assert r["x"] == pytest.approx(0.1) and r["y"] == pytest.approx(0.1)
    assert r["z"] == pytest.approx(0.1) and r["psi"] == 0.0
    assert r["total"] == pytest.approx(0.3)


@pytest.mark.slow
def test_report_cli_json_and_plot(tmp_path):
    p = tmp_path / "flight.csv"
    _write_log(p)
    png = tmp_path / "fig6.png"
    out = subprocess.run([sys.executable, "-m", "offboard", "report", str(tmp_path), "--plot",
                          str(png), "--json"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["rmse"]["total"] == pytest.approx(0.3)
    assert d["timing"]["period_err_p99_ms"] == pytest.approx(0.1, abs=1e-3)
    assert d["timing"]["overruns"] == 0
    assert png.stat().st_size > 20000
    txt = subprocess.run([sys.executable, "-m", "offboard", "report", str(p)],
                         capture_output=True, text=True, timeout=60)
    assert txt.returncode == 0 and "0.4776" in txt.stdout and "0.7714" in txt.stdout


def test_rmse_table_has_paper_values():
    from rich.console import Console

    buf = io.StringIO()
    print_rmse_table({"x": 0.1, "y": 0.2, "z": 0.3, "psi": 0.01, "total": 0.61}, "T",
                     console=Console(file=buf, width=120))
    s = buf.getvalue()
    for ax in ("x", "y", "z", "psi", "total"):
        assert f"{PAPER_TABLE2['ehgo-rls-di'][ax]:.4f}" in s
        assert f"{PAPER_TABLE2['ehgo-fl'][ax]:.4f}" in s
    assert "0.6100" in s


def test_dashboard_renders_state_and_failsafe():
    from rich.console import Console

    from offboard.app.dashboard import _render

    st = {"phase": "tracking", "segment": "circle", "t": 20.0, "duration": 70.0,
          "pos": [1.0, 2.0, -5.0], "ref": [1.1, 2.0, -5.0], "psi": 0.0, "psir": 0.0,
          "rmse": [0.1, 0.2, 0.05, 0.01], "thrust": 11.4, "torque": [0.0, 0.01, 0.0],
          "period_ms": 4.0, "latency_ms": 0.5, "failsafe": "geofence: 16 m from home > 15 m",
          "mode": "OFFBOARD", "link_age_ms": 1.0, "rate_hz": 250.0, "jitter_ms": 0.2}
    buf = io.StringIO()
    Console(file=buf, width=120).print(_render("demo", st, [(1.0, "armed")]))
    s = buf.getvalue()
    assert "circle" in s and "OFFBOARD" in s and "FAILSAFE: geofence" in s and "armed" in s
    assert "-0.100" in s and "0.3600" in s and "x (m)" in s  # x error, running RMSe
    # before tracking there is no RMSe yet: the panel says so instead of printing nan
    buf = io.StringIO()
    Console(file=buf, width=120).print(_render("demo", {**st, "rmse": None, "phase": "prestream",
                                                        "failsafe": None}, []))
    s = buf.getvalue()
    assert "prestream" in s and "nan" not in s.lower() and "FAILSAFE" not in s
