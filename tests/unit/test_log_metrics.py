import math
import time

import numpy as np
import pytest

from offboard.log import FIXED_COLUMNS, FlightLog, read_log, read_meta
from offboard.metrics import improvement, rmse, step_response
from offboard.rotation import wrap_angles
from offboard.types import Command, Measurement, Reference


def _row(t):
    meas = Measurement(t, [1.0 + t, 2.0, -5.0], [0.01, -0.02, 3.1])
    ref = Reference([1.0, 2.0, -5.5], velocity=[0.1, 0.2, 0.3], yaw=-3.1)
    cmd = Command(11.4, [0.01, 0.02, 0.03], [0.1, 0.2, -3.1], [0.5, 0.6, 0.7])
    return meas, ref, cmd


def test_log_round_trip_with_extra_columns_and_meta(tmp_path):
    p = tmp_path / "sub" / "flight.csv"
    with FlightLog(p, extra_columns=["period_ms", "x_true"], meta={"controller": "ehgo"}) as log:
        for k in range(5):
            meas, ref, cmd = _row(0.004 * k)
            log.write(meas, ref, cmd, segment="hold, first", period_ms=4.0 + k)
        log.write(None, None, None, t=1.0, segment="gap")
    d = read_log(p)
    assert list(d)[: len(FIXED_COLUMNS)] == list(FIXED_COLUMNS)
    assert list(d)[-2:] == ["period_ms", "x_true"]
    assert np.allclose(d["t"], [0, 0.004, 0.008, 0.012, 0.016, 1.0])
    assert d["x"][3] == pytest.approx(1.012)
    assert d["zr"][0] == -5.5 and d["vzr"][0] == pytest.approx(0.3)
    assert d["psi"][0] == pytest.approx(3.1) and d["psir"][0] == pytest.approx(-3.1)
    assert d["thrust"][0] == pytest.approx(11.4) and d["tau_z"][0] == pytest.approx(0.03)
    assert d["theta_v"][0] == pytest.approx(0.2) and d["r_sp"][0] == pytest.approx(0.7)
    assert d["segment"][0] == "hold, first" and d["segment"][-1] == "gap"
    assert d["period_ms"][4] == 8.0
    assert np.isnan(d["x_true"]).all() and np.isnan(d["x"][-1])
    assert read_meta(p) == {"controller": "ehgo"}


def test_undeclared_extra_column_is_an_error(tmp_path):
    with FlightLog(tmp_path / "a.csv") as log, pytest.raises(KeyError, match="nope"):
        log.write(*_row(0.0), nope=1.0)


def test_log_is_flushed_within_the_interval_and_readable_while_open(tmp_path):
    p = tmp_path / "live.csv"
    log = FlightLog(p, flush_interval=0.05)
    log.write(*_row(0.0))
    time.sleep(0.08)
    log.write(*_row(0.004))  # this write triggers the flush of both rows
    d = read_log(p)
    assert len(d["t"]) == 2
    # a torn last line (writer mid-row) is ignored by the reader
    with open(p, "a") as fh:
        fh.write("0.5,1.0,2")
    assert len(read_log(p)["t"]) == 2
    log.close()


def test_close_flushes_everything(tmp_path):
    p = tmp_path / "c.csv"
    log = FlightLog(p, flush_interval=1e9)
    for k in range(1000):
        log.write(*_row(k * 0.004))
    assert log.rows == 1000
    log.close()
    assert len(read_log(p)["t"]) == 1000


def test_rmse_on_hand_made_arrays():
    t = np.arange(0.0, 10.0, 0.5)
    n = len(t)
    d = {
        "t": t, "x": np.full(n, 1.0), "xr": np.zeros(n),           # rms 1
        "y": np.where(np.arange(n) % 2 == 0, 2.0, -2.0), "yr": np.zeros(n),  # rms 2
        "z": np.zeros(n), "zr": np.zeros(n),
        # yaw +179 deg vs reference -179 deg: the error is 2 deg, not 358 deg
        "psi": np.full(n, math.radians(179)), "psir": np.full(n, math.radians(-179)),
    }
    r = rmse(d)
    assert set(r) == {"x", "y", "z", "psi", "total"}
    assert r["x"] == pytest.approx(1.0) and r["y"] == pytest.approx(2.0) and r["z"] == 0.0
    assert r["psi"] == pytest.approx(math.radians(2))
    assert r["total"] == pytest.approx(3.0 + math.radians(2))


def test_rmse_window_is_explicit_and_inclusive():
    t = np.arange(0, 11, 1.0)
    x = np.where(t < 5, 10.0, 1.0)
    z = np.zeros_like(t)
    d = {"t": t, "x": x, "xr": z, "y": z, "yr": z, "z": z, "zr": z, "psi": z, "psir": z}
    assert rmse(d, t0=5.0)["x"] == pytest.approx(1.0)
    assert rmse(d, t0=4.0, t1=5.0)["x"] == pytest.approx(math.sqrt((100 + 1) / 2))
    assert rmse(d)["x"] == pytest.approx(math.sqrt((5 * 100 + 6) / 11))
    assert math.isnan(rmse(d, t0=20.0)["total"])


def test_rmse_reads_a_log_path(tmp_path):
    p = tmp_path / "r.csv"
    with FlightLog(p) as log:
        for k in range(4):
            log.write(*_row(float(k)))
    r = rmse(p)
    # x - xr = t, y: 0, z: 0.5, psi: wrap(-3.1 - 3.1) = 2 pi - 6.2
    assert r["x"] == pytest.approx(math.sqrt((0 + 1 + 4 + 9) / 4))
    assert r["z"] == pytest.approx(0.5) and r["psi"] == pytest.approx(2 * math.pi - 6.2)


def test_wrap_and_improvement():
    assert wrap_angles(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    # the paper's Table 1: 3.1233 vs 3.7084 is 15.78 %
    assert improvement(3.1233, 3.7084) == pytest.approx(15.78, abs=0.01)


def test_step_response_of_a_second_order_system():
    # y = 1 - e^{-z wn t} (cos wd t + z/sqrt(1-z^2) sin wd t): known closed forms
    zeta, wn = 0.5, 4.0
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.arange(0.0, 10.0, 1e-4)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2)
                                      * np.sin(wd * t))
    s = step_response(t + 2.0, 3.0 + 2.0 * y, y0=3.0, y_final=5.0, t_step=2.0)
    assert s.peak_time == pytest.approx(math.pi / wd, abs=1e-3)
    assert s.overshoot == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)),
                                        abs=0.01)
    # settling: last exit from the 2 % band, checked against a brute-force search
    outside = np.nonzero(np.abs(y - 1) > 0.02)[0]
    assert s.settling_time == pytest.approx(t[outside[-1] + 1], abs=1e-3)
    t10 = t[np.argmax(y >= 0.1)]
    t90 = t[np.argmax(y >= 0.9)]
    assert s.rise_time == pytest.approx(t90 - t10, abs=1e-3)


def test_step_response_never_settling_is_nan():
    t = np.linspace(0, 1, 101)
    s = step_response(t, np.sin(40 * t), y0=0.0, y_final=0.5)
    assert math.isnan(s.settling_time)
