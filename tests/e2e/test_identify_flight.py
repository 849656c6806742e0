"""Identification end to end: fly missions/identify.yaml with the app, then `offboard identify`
on what the flight logged, and compare every identified quantity with the simulator's truth
(within 10 %, the issue's bar).

Bundled vehicle: px4_sih's airframe (not the bundled default paper_hw) at rotor level with motor
lag (config/sim/rotors.yaml), actuator output, lockstep; the app flies with paper_hw's files (it
does not know the vehicle). PX4 SITL: SIH changed at boot to a light, agile quad, logged with
SDLOG_PROFILE 9 (system identification), rates output."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from app_support import fly_against, vehicle

from offboard.airframe import load_airframe
from offboard.px4_sitl import find_px4_sitl

pytestmark = pytest.mark.slow

LIGHT = {"SIH_MASS": 0.6, "SIH_IXX": 0.008, "SIH_IYY": 0.008, "SIH_IZZ": 0.014, "SIH_T_MAX": 4.0,
         "SIH_Q_MAX": 0.06, "SIH_L_ROLL": 0.12, "SIH_L_PITCH": 0.12, "SIH_T_TAU": 0.03}


def _identify(log, out, mass, arm, izz) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "offboard", "identify", str(log), "--mass",
                           str(mass), "--arm", str(arm), "--izz", str(izz), "--name", "t",
                           "--out", str(out)], capture_output=True, text=True, timeout=120)


def _off(got, want: dict[str, float]) -> dict:
    """The identified quantities more than 10 % (the issue's bar) from the truth:
    {name: (identified, true)}."""
    return {k: (round(got[k], 5), v) for k, v in want.items() if abs(got[k] / v - 1) > 0.10}


# 46 s of tracking since the chirps; 194 s at load average 9 (2026-12-21), hence 300
@pytest.mark.timeout(300)
def test_identify_bundled_vehicle_from_flight_csv(tmp_path):
    with vehicle(airframe="px4_sih", sim_config="rotors") as ep:
        # the app flies with the vehicle's own airframe file: with paper_hw's the preflight
        # refuses (PX4's MPC_THR_HOVER 0.491 against the file's 0.317)
        res = fly_against(ep, tmp_path, mission="identify", controller="ehgo-rls-di",
                          output="actuator", airframe="px4_sih")
    assert res.end == "complete", res.events[-3:]
    r = _identify(res.log, tmp_path / "t.yaml", 1.0, 0.2, 0.03)
    assert r.returncode == 0, r.stderr
    af = load_airframe(tmp_path / "t.yaml")
    true = load_airframe("px4_sih")
    bad = _off({"ixx": af.inertia[0], "iyy": af.inertia[1], "c": af.yaw_coefficient,
                "f": af.rotor_max_thrust, "tau": af.motor_time_constant, "hover": af.hover_thrust},
               {"ixx": 0.025, "iyy": 0.025, "c": 0.02, "f": 5.0, "tau": 0.05,
                "hover": true.hover_thrust})
    assert not bad, bad
    # the same log cut before the first doublet has no excitation: one line naming it, exit 2
    text = open(res.log).read()
    cut = tmp_path / "hover.csv"
    cut.write_text(text[:text.index(",roll,")].rsplit("\n", 1)[0] + "\n")
    r = _identify(cut, tmp_path / "none.yaml", 1.0, 0.2, 0.03)
    assert r.returncode == 2 and not (tmp_path / "none.yaml").exists()
    assert "roll: no rate excitation above 0.5 rad/s" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.fixture(scope="module")
def px4_light_quad(tmp_path_factory):
    """(identified airframe, ULog) of one identification flight of PX4 SITL's SIH changed at
    boot to the light quad (LIGHT), logged with SDLOG_PROFILE 9; flown once for the tests
    below."""
    from offboard.px4_sitl import load_sitl_params, px4_sitl

    if find_px4_sitl() is None:
        pytest.skip("no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")
    tmp_path = tmp_path_factory.mktemp("ident_px4")
    params = {**load_sitl_params(), **LIGHT, "SDLOG_PROFILE": 9}
    with px4_sitl(instances=range(5, 8), params=params, ulog_dest=tmp_path,
                  keep_workdir=False) as px4:
        r = subprocess.run([sys.executable, "-m", "offboard", "fly", "--start", "auto",
                            "--no-fc-log", "--connect",
                            px4.offboard_url, "--mission", "identify", "--airframe", "px4_sih",
                            "--gains", "px4_sih", "--output", "rates", "--log",
                            str(tmp_path / "run"), "--no-dashboard", "--no-tlog",
                            # SCHED_FIFO as on a companion computer (README): a loop stall
                            # holds a doublet's rate setpoint on PX4 (issue 17)
                            "--rt-priority", "20"],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-1500:]
    assert px4.ulog_ok and px4.saved_ulogs
    ulog = [p for p in px4.saved_ulogs if p.suffix == ".ulg"][-1]
    r = _identify(ulog, tmp_path / "t.yaml", 0.6, 0.12, 0.014)
    assert r.returncode == 0, r.stderr
    return load_airframe(tmp_path / "t.yaml"), ulog


def _sih_motor_lag(ulog, t_tau: float) -> float:
    """s: the continuous first-order lag SIH really flies for SIH_T_TAU t_tau. sih.cpp
    read_motors steps u += dt / T_TAU (u_sp - u) once per simulation step dt (lockstep_loop:
    1 / min(IMU_GYRO_RATEMAX, IMU_INTEG_RATE), 4 ms here), the explicit Euler form of the lag,
    whose pole 1 - dt / T_TAU is the continuous lag -dt / ln(1 - dt / T_TAU): 27.95 ms for 30.
    A fit on the same ULog's ground-truth body rate gives 28.1-28.5 ms on all three axes."""
    from offboard.ulog import ulog_params

    p = ulog_params(ulog, ("IMU_GYRO_RATEMAX", "IMU_INTEG_RATE"))
    dt = 1.0 / min(p["IMU_GYRO_RATEMAX"], p["IMU_INTEG_RATE"])
    return -dt / math.log(1.0 - dt / t_tau)


# The flight flies with --rt-priority (above): without it, at load average 7-11 the app's loop
# stalled up to 276 ms, PX4 held a doublet's rate setpoint and 5 of 6 flights ended in the
# follow-check failsafe. The fit models PX4's gyro low-pass (offboard/identify/ulog.py): on three
# flights on 2026-12-21 the lag came out 27.5, 27.4, 27.9 ms against SIH's 27.95, where the
# filter lumped into the delay gave 22.8, 26.1, 26.3.
@pytest.mark.timeout(420)
def test_identify_px4_sitl_light_quad_motor_lag_and_delay(px4_light_quad):
    af, ulog = px4_light_quad
    bad = _off({"tau": af.motor_time_constant},
               {"tau": _sih_motor_lag(ulog, LIGHT["SIH_T_TAU"])})
    assert not bad, bad
    assert not math.isnan(af.delay) and af.delay < 0.02


# The same flight. Every quantity within 5 % on those three flights (Ixx -4.6..-1.3 %,
# F -2.9..+0.2 %, c +0.1..+3.2 %).
@pytest.mark.timeout(420)
def test_identify_px4_sitl_light_quad_within_10_percent(px4_light_quad):
    af, _ = px4_light_quad
    m, g = LIGHT["SIH_MASS"], 9.81
    bad = _off({"ixx": af.inertia[0], "iyy": af.inertia[1], "c": af.yaw_coefficient,
                "f": af.rotor_max_thrust, "hover": af.hover_thrust},
               {"ixx": LIGHT["SIH_IXX"], "iyy": LIGHT["SIH_IYY"],
                "c": LIGHT["SIH_Q_MAX"] / LIGHT["SIH_T_MAX"], "f": LIGHT["SIH_T_MAX"],
                "hover": m * g / (4 * LIGHT["SIH_T_MAX"])})
    assert not bad, bad
