"""Shadow flights (offboard fly --shadow): PX4's own controller flies the mission (px4-native,
position setpoints) while EHGO-RLS-DI computes beside it, its observer fed what PX4 applied
(SERVO_OUTPUT_RAW through the airframe's mixer); both command streams in flight.csv, and
`offboard report --plot` draws them. On the bundled vehicle (lockstep) and on PX4 SITL."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from app_support import assert_log_intact, fly_against, vehicle

from offboard.app.flight import FlyOptions, prepare
from offboard.app.shadow import AppliedSource, compare_log
from offboard.config import ConfigError

pytestmark = pytest.mark.timeout(240)

# 4 s hold, 2 m north (1 m/s, 0.8 m/s^2), 6 s hold
MISSION = """name: shadow_short
frame: relative
start_altitude: 2.5
segments:
  - {type: hold, duration: 4.0}
  - {name: north, type: line, by: [2.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 6.0}
"""


def _both_streams(log: str) -> tuple[dict, dict]:
    """The log has both command streams over the tracking window, the shadow's observer fed by
    PX4's motors; returns the log and compare_log()."""
    d = assert_log_intact(log)
    tr = d["phase"] == "tracking"
    for c in ("sh_thrust", "sh_q_sp", "sh_tau_x", "px4_thrust", "px4_thrust_sp", "px4_q_sp"):
        assert np.mean(np.isfinite(d[c][tr])) > 0.95, c
    assert np.all(np.isnan(d["sh_thrust"][~tr]))  # the shadow runs while tracking only
    assert np.mean(d["px4_src"][tr] == AppliedSource.MOTORS) > 0.95
    return d, compare_log(d)


def _report_plots(run_dir, tmp_path) -> dict:
    out = subprocess.run([sys.executable, "-m", "offboard.cli", "report", str(run_dir),
                          "--plot", str(tmp_path / "f.png"), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    rep = json.loads(out.stdout)
    assert rep["shadow_plot"] == str(tmp_path / "f_shadow.png")
    assert (tmp_path / "f_shadow.png").stat().st_size > 20_000
    return rep


@pytest.mark.slow
def test_shadow_flight_on_the_bundled_vehicle(tmp_path):
    mission = tmp_path / "shadow_short.yaml"
    mission.write_text(MISSION)
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission=str(mission), controller="px4-native",
                          output="position", shadow="ehgo-rls-di")
    assert res.end == "complete" and res.failsafe is None, res.failsafe
    d, cmp = _both_streams(res.log)
    holds = [s for s in cmp["segments"] if s["segment"] == "hold"]
    assert len(holds) == 2
    # paper_hw hovers at m g = 11.42 N; in the holds the shadow (fed PX4's motors) asks for
    # PX4's own thrust (measured -0.2 % and +0.1 %: the bundled PX4 holds its point to 1 mm);
    # a shadow fed its own command drifts away from it (its observer winds up)
    for s in holds:
        assert abs(s["thrust_diff_pct"]) < 2.0, cmp
        assert abs(s["thrust_px4"] - 1.164 * 9.81) < 0.02 * 11.42, cmp
    # the shadow's disturbance estimate stays what the bundled vehicle has: drag while moving
    # (measured |sigma_X| <= 0.1 m/s^2); wound up it reaches m/s^2
    tr = d["phase"] == "tracking"
    for a in "xyz":
        assert np.nanmax(np.abs(d[f"sh_sigma_{a}"][tr])) < 0.5, a
    # at the end of the last hold PX4 is at rest on its point and the shadow agrees: no rate
    # wanted (measured |q| < 0.02 rad/s over the last 2 s)
    end = tr & (d["t"] > d["t"][tr].max() - 2.0)
    assert np.nanmax(np.abs(d["sh_q_sp"][end])) < 0.1
    events = (tmp_path / "run" / "events.txt").read_text()
    # fed by the motors on (nearly) every cycle: measured 100.0 %, 99.9 % once with a 236 ms
    # host stall (a cycle with no fresh SERVO_OUTPUT_RAW falls back, as it should)
    fed = re.search(r"shadow observer fed by: motors (\d+\.\d) %", events)
    assert fed is not None and float(fed.group(1)) >= 99.0, events[-2000:]
    _report_plots(tmp_path / "run", tmp_path)


@pytest.mark.slow
def test_shadow_flight_on_px4_sitl(px4, tmp_path):
    mission = tmp_path / "shadow_short.yaml"
    mission.write_text(MISSION)
    opts = FlyOptions(url=px4.offboard_url, mission=str(mission), controller="px4-native",
                      output="position", shadow="ehgo-rls-di", airframe="px4_sih",
                      gains="px4_sih", log_dir=str(tmp_path / "run"), echo_events=False,
                      start="auto", fc_log=False)
    import asyncio

    from offboard.app.flight import fly

    res = asyncio.run(fly(opts))
    assert res.end == "complete" and res.failsafe is None, res.failsafe
    d, cmp = _both_streams(res.log)
    holds = [s for s in cmp["segments"] if s["segment"] == "hold"]
    assert len(holds) == 2
    tr = d["phase"] == "tracking"
    # PX4's applied thrust from its motors through the px4_sih mixer is PX4's own thrust
    # setpoint (measured within 0.1 %) and the airframe's weight in the holds (m g = 9.81 N;
    # measured 9.77-9.99 N in three flights): the airframe file agrees with the vehicle
    ok = tr & np.isfinite(d["px4_thrust"]) & np.isfinite(d["px4_thrust_sp"])
    assert abs(np.mean(d["px4_thrust"][ok] - d["px4_thrust_sp"][ok])) < 0.01 * 9.81
    for s in holds:
        assert abs(s["thrust_px4"] - 9.81) < 0.05 * 9.81, cmp
        # the shadow's thrust is PX4's hover thrust plus its own feedback on the 0.1-0.5 m and
        # 0.1-0.3 m/s PX4 wanders off the held point (its stiffer gains tilt 0.1-0.45 rad rms
        # more than PX4, and 1 / cos(tilt) more thrust; measured in the two holds of three
        # flights, load average 5-9: +19.4 / +7.5, +13.1 / -1.7, +16.7 / +7.1 %): within 30 %;
        # fed its own command it runs to the 2.8 N min-lift floor or the 20 N limit
        # (tests/unit/test_shadow.py)
        assert abs(s["thrust_diff_pct"]) < 30.0, cmp
    # the shadow's disturbance estimate stays noise around zero (measured |mean| <= 0.1,
    # |max| 1.4 m/s^2 in x while moving); wound up it sits at several m/s^2 (offline: -7)
    for a in "xyz":
        assert abs(np.nanmean(d[f"sh_sigma_{a}"][tr])) < 0.5, a
        assert np.nanmax(np.abs(d[f"sh_sigma_{a}"][tr])) < 3.0, a
    _report_plots(tmp_path / "run", tmp_path)


@pytest.mark.slow
def test_motor_outputs_costs_two_missing_names_at_most():
    """Finding the motors in SERVO_OUTPUT_RAW before a shadow flight: the bundled vehicle, like
    PX4 up to v1.16, stays silent for a name it lacks (no PWM_MAIN_FUNCn / MINn here), and
    MAVSDK waits its timeout for each, one at a time. Measured here: one missing name 3.0 s,
    motor_outputs 6.0 s (reading all 16 names, twice typed, took 96 s: 125 s shadow flights)."""
    import asyncio
    import time

    from offboard.app.link.mavsdk_link import MavsdkLink
    from offboard.app.shadow import PX4_PWM_RANGE, motor_outputs

    async def measure(url):
        link = await MavsdkLink.connect(url)
        try:
            t0 = time.perf_counter()
            assert await link.get_params(["PWM_MAIN_NONE"], int_only=True) == {}
            t1 = time.perf_counter()
            found = await motor_outputs(link)
            return t1 - t0, time.perf_counter() - t1, found
        finally:
            link.close()

    with vehicle() as ep:
        one, probe, (channels, ranges, _) = asyncio.run(measure(ep.offboard_url))
    assert channels == (1, 2, 3, 4) and ranges == (PX4_PWM_RANGE,) * 4
    assert one > 1.0  # the vehicle is silent: a timeout, not an answer
    assert probe < 2.5 * one, (probe, one)


def test_shadow_refuses_a_flying_controller_of_ours():
    for ctrl, out in (("ehgo-rls-di", "rates"), ("pid", "rates")):
        with pytest.raises(ConfigError, match=r"--shadow: PX4's own controller flies a shadow "
                           rf"flight .* got --controller {ctrl} --output {out}$"):
            prepare(FlyOptions(url="udpin://0.0.0.0:1", controller=ctrl, output=out,
                               shadow="ehgo-rls-di"))
    with pytest.raises(ConfigError, match="--shadow: expected one of ehgo-rls-di, ehgo-fl"):
        prepare(FlyOptions(url="udpin://0.0.0.0:1", controller="px4-native",
                           output="position", shadow="pid"))


def test_shadow_cli_refusal_is_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "offboard.cli", "fly", "--connect",
                          "udpin://0.0.0.0:1", "--mission", "hold_circle_hold", "--shadow",
                          "--controller", "ehgo-fl"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "--shadow: PX4's own controller flies" in lines[0], out.stderr


@pytest.mark.slow
def test_a_failing_shadow_never_ends_the_flight(tmp_path, monkeypatch):
    """A shadow that raises is switched off with an event; PX4's flight goes on to the end."""
    from app_support import short_line_mission

    from offboard.app.shadow import Shadow

    real, calls = Shadow.step, {"n": 0}

    def step(self, meas, ref):
        calls["n"] += 1
        if calls["n"] > 200:
            raise ZeroDivisionError("injected")
        return real(self, meas, ref)

    monkeypatch.setattr(Shadow, "step", step)
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission=str(short_line_mission(tmp_path)),
                          controller="px4-native", output="position", shadow="ehgo-rls-di")
    assert res.end == "complete" and res.failsafe is None, res.failsafe
    events = (tmp_path / "run" / "events.txt").read_text()
    assert events.count("shadow failed at mission time") == 1, events
    assert "ZeroDivisionError('injected')" in events
    d = assert_log_intact(res.log)
    tr = np.flatnonzero(d["phase"] == "tracking")
    assert np.all(np.isfinite(d["sh_thrust"][tr[:150]]))
    assert np.all(np.isnan(d["sh_thrust"][tr[250:]]))
    assert calls["n"] == 201  # never stepped again
