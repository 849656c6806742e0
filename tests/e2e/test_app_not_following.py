"""The in-flight not-following check (offboard.app.safety.FollowCheck), end to end against the
bundled vehicle (lockstep) through MAVSDK:

- a vehicle that enters OFFBOARD but holds position instead of flying our setpoints
  (--ignore-setpoints) -> failsafe "vehicle not following setpoints: commanded ...",
- a vehicle that reports PX4 1.17 and so ignores actuator setpoints (refusal bypassed): it
  ACKs offboard start, stays in Hold -> failsafe "... autopilot in AUTO.LOITER, not OFFBOARD",
- a normal windy flight of the paper's mission must not trip (and keeps a margin),
plus unit checks of the statistic and of the config validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from app_support import assert_log_intact, fly_against, vehicle, vehicle_safe

from offboard.app.safety import FollowCheck, SafetyLimits, load_safety
from offboard.config import CONFIG_DIR, ConfigError
from offboard.log import read_log

pytestmark = pytest.mark.timeout(150)

NOT_FOLLOWING = "vehicle not following setpoints: "


def sustained_error(log_path: str, limits: SafetyLimits) -> tuple[float, float]:
    """The largest filtered roll/pitch error and heading error (rad) that FollowCheck saw held
    for limits.follow_time s in the log's tracking window (replayed from the logged commanded
    and measured attitude): the levels a threshold must exceed not to trip on this flight."""
    d = read_log(log_path)
    fc = FollowCheck(limits)
    sel = np.flatnonzero(d["phase"] == "tracking")
    v, h = [], []
    for i in sel:
        fc.update(d["t_vehicle"][i], (d["phi_v"][i], d["theta_v"][i], d["psir"][i]),
                  (d["phi"][i], d["theta"][i], d["psi"][i]), "OFFBOARD")
        v.append(max(abs(fc.stat[0]), abs(fc.stat[1])))
        h.append(abs(fc.stat[2]))
    t = d["t_vehicle"][sel]
    end = np.searchsorted(t, t + limits.follow_time)

    def held(x):
        x = np.asarray(x)
        return max(float(x[i:end[i]].min()) for i in range(len(t)) if end[i] < len(t))
    return held(v), held(h)


# ------------------------------------------------------------------ unit
def test_attitude_error_trips_after_hold_time():
    lim = SafetyLimits(follow_error=math.radians(12.0), follow_filter=0.3, follow_time=1.0)
    fc = FollowCheck(lim)
    reason, t = None, 0.0
    while reason is None and t < 5.0:  # commanded 20 deg roll, the vehicle stays level
        reason = fc.update(t, (math.radians(20.0), 0.0), (0.0, 0.0, 0.0), "OFFBOARD")
        t += 0.004
    assert reason is not None and reason.startswith(NOT_FOLLOWING + "commanded roll 20.0 deg, "
                                                    "measured 0.0 deg"), reason
    # filter reaches 12 deg after 0.3 ln(20/8) = 0.27 s, then 1.0 s of hold
    assert 1.2 < t < 1.4, t


def test_short_transients_and_other_phases_do_not_trip():
    lim = SafetyLimits()
    fc = FollowCheck(lim)
    for k in range(2000):  # 0.3 s bursts of 30 deg error every 2 s: never 1 s above
        t = k * 0.004
        err = math.radians(30.0) if (t % 2.0) < 0.3 else 0.0
        assert fc.update(t, (err, 0.0), (0.0, 0.0, 0.0), "OFFBOARD") is None
    assert fc.update(10.0, (1.0, 1.0), (0.0, 0.0, 0.0), "AUTO.LOITER", tracking=False) is None


def test_heading_error_trips_after_hold_time_and_roll_pitch_alone_skip_it():
    lim = SafetyLimits(follow_yaw_error=math.radians(30.0), follow_filter=0.3, follow_time=1.0)
    fc = FollowCheck(lim)
    reason, t = None, 0.0
    while reason is None and t < 5.0:  # commanded heading 60 deg, the vehicle stays at 0
        reason = fc.update(t, (0.0, 0.0, math.radians(60.0)), (0.0, 0.0, 0.0), "OFFBOARD")
        t += 0.004
    assert reason is not None and reason.startswith(
        NOT_FOLLOWING + "commanded heading 60.0 deg, measured 0.0 deg"), reason
    # filter reaches 30 deg after 0.3 ln 2 = 0.21 s, then 1.0 s of hold
    assert 1.15 < t < 1.3, t
    # +179 deg against -179 deg is 2 deg of heading error, not 358
    fc = FollowCheck(lim)
    for k in range(1000):
        assert fc.update(k * 0.004, (0.0, 0.0, math.radians(179.0)),
                         (0.0, 0.0, math.radians(-179.0)), "OFFBOARD") is None
    fc = FollowCheck(lim)  # no heading given: nothing to check
    assert all(fc.update(k * 0.004, (0.0, 0.0), (0.0, 0.0), "OFFBOARD") is None
               for k in range(1000))


def test_mode_other_than_offboard_trips_after_mode_time():
    fc = FollowCheck(SafetyLimits(follow_mode_time=2.0))
    assert fc.update(0.0, (0.0, 0.0), (0.0, 0.0, 0.0), None) is None  # mode not known yet
    assert fc.update(0.5, (0.0, 0.0), (0.0, 0.0, 0.0), "AUTO.LOITER") is None
    assert fc.update(2.4, (0.0, 0.0), (0.0, 0.0, 0.0), "AUTO.LOITER") is None
    r = fc.update(2.6, (0.0, 0.0), (0.0, 0.0, 0.0), "AUTO.LOITER")
    assert r == NOT_FOLLOWING + "autopilot in AUTO.LOITER, not OFFBOARD, for 2.1 s while tracking"


@pytest.mark.parametrize("text, msg", [
    ("following: {attitude_error: -3}", "following.attitude_error: expected a number > 0"),
    ("following: {hold_time: 0}", "following.hold_time: expected a number > 0"),
    ("following: {mode_time: 0.5}", "following.mode_time: expected a number >= 1.05"),
    ("following: {attitude_eror: 10}", "following.attitude_eror: unknown key"),
    ("following: {yaw_error: 0}", "following.yaw_error: expected a number > 0"),
])
def test_following_config_errors_are_one_line(tmp_path, text, msg):
    p = tmp_path / "bad.yaml"
    p.write_text((CONFIG_DIR / "app" / "default.yaml").read_text().split("following:")[0]
                 + text + "\n")
    with pytest.raises(ConfigError) as e:
        load_safety(p)
    assert msg in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_shipped_configs_load():
    for name in ("default", "lockstep"):
        lim = load_safety(name)
        assert math.degrees(lim.follow_error) == pytest.approx(12.0)
        assert lim.follow_time == 1.0 and lim.follow_mode_time == 2.0


# ------------------------------------------------------------------ end to end
@pytest.mark.slow
def test_vehicle_holding_instead_of_following_fails_safe(tmp_path):
    with vehicle(ignore_setpoints=True) as ep:
        res = fly_against(ep, tmp_path, mission="square", output="rates")
        assert vehicle_safe(ep)
    assert res.end == "failsafe", res.failsafe
    assert res.failsafe.startswith(NOT_FOLLOWING + "commanded "), res.failsafe
    # the north leg starts at 3 s; the hovering vehicle falls behind and the command tilts
    assert 3.0 < res.track_time < 12.0, res.track_time
    assert any("landed" in m for _, m in res.events)
    assert_log_intact(res.log)


@pytest.mark.slow
def test_vehicle_whose_heading_runs_away_fails_safe(tmp_path):
    """A reversed yaw (the vehicle flies our yaw rate with the sign flipped): roll and pitch
    follow, the heading diverges; the heading check must end it."""
    with vehicle(invert_yaw=True) as ep:
        res = fly_against(ep, tmp_path, mission="square", output="rates")
        assert vehicle_safe(ep)
    assert res.end == "failsafe", res.failsafe
    assert res.failsafe.startswith(NOT_FOLLOWING + "commanded heading "), res.failsafe
    # calm air leaves the unstable heading at rest until the square's first corner disturbs
    # it; then it diverges in ~3 s. The check fires 1-2 s after the error passed 30 deg (the
    # filter, then the 1 s hold), before the spinning vehicle tips over (tilt failsafe: 1 s
    # later without the heading check)
    d = assert_log_intact(res.log)
    trk = d["phase"] == "tracking"
    err = np.abs((d["psir"][trk] - d["psi"][trk] + np.pi) % (2 * np.pi) - np.pi)
    t30 = float(d["t"][trk][np.argmax(err > math.radians(30.0))])
    assert 0.9 < res.track_time - t30 < 2.0, (t30, res.track_time)
    assert any("landed" in m for _, m in res.events)


@pytest.mark.slow
def test_px4_1_17_ignoring_actuator_fails_safe(tmp_path, monkeypatch):
    import offboard.app.flight
    import offboard.app.preflight

    async def no_refusal(link, output):  # what the app did before the version check
        return None

    async def no_preflight(*args, **kw):  # (its PX4 version row refuses the same way)
        return None

    monkeypatch.setattr(offboard.app.flight, "_refuse_ignored_output", no_refusal)
    monkeypatch.setattr(offboard.app.preflight, "check_before_arming", no_preflight)
    with vehicle(px4_version="1.17.0") as ep:
        res = fly_against(ep, tmp_path, mission="square", output="actuator")
        assert vehicle_safe(ep)
        assert ep.vehicle.counters["setpoints_ignored"] > 100
        assert ep.vehicle.counters["setpoints"] == 0
    assert res.end == "failsafe", res.failsafe
    assert res.failsafe.startswith(NOT_FOLLOWING + "autopilot in AUTO.LOITER, not OFFBOARD"), \
        res.failsafe
    assert res.track_time < 4.0
    assert any("landed" in m for _, m in res.events)


@pytest.mark.slow
def test_normal_windy_flight_does_not_trip(tmp_path):
    with vehicle(sim_config="windy") as ep:
        res = fly_against(ep, tmp_path, mission="hold_circle_hold")
    assert res.end == "complete", res.failsafe
    lim = load_safety("lockstep")
    level, heading = sustained_error(res.log, lim)  # measured 1.5 deg (threshold 12)
    assert level < 0.5 * lim.follow_error, math.degrees(level)  # margin >= 2x
    assert heading < 0.5 * lim.follow_yaw_error, math.degrees(heading)
