"""The preflight rules (offboard/app/preflight.py) on given values: each PX4 parameter's dangerous
values fail, PX4's defaults pass, and the report's one-line summary names every failure."""

from __future__ import annotations

import pytest

from offboard.airframe import load_airframe
from offboard.app.preflight import (
    PreflightConfig,
    Start,
    Status,
    evaluate,
    load_preflight,
    lowest_rates,
    mission_extent,
    row_arming,
    row_battery,
    row_datalink_loss,
    row_estimator,
    row_geofence,
    row_hover_thrust,
    row_manual_control,
    row_offboard_loss_action,
    row_offboard_loss_timeout,
    row_rc_loss_action,
    row_rc_loss_exceptions,
    row_round_trip,
    row_stream,
    row_version,
)
from offboard.config import ConfigError

CFG = PreflightConfig()
#: PX4 main 2026-03 SITL as measured over MAVLink (sihsim_quadx)
PX4_SITL = {"COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 0.0, "NAV_RCL_ACT": 2.0,
            "COM_RCL_EXCEPT": 0.0, "NAV_DLL_ACT": 0.0, "GF_ACTION": 2.0, "GF_MAX_HOR_DIST": 0.0,
            "GF_MAX_VER_DIST": 0.0, "COM_LOW_BAT_ACT": 3.0, "BAT_LOW_THR": 0.15,
            "BAT_CRIT_THR": 0.07, "BAT1_N_CELLS": 4.0, "MPC_THR_HOVER": 0.5}


def _report(params, start=Start.AUTO, **kw):
    vals = dict(version=(1, 17, 0), battery=(1.0, 16.2), estimator_flags=0x3FF,
                local_position_ok=True, armable=True, manual_control=False,
                rates=(200.0, 120.0), probes=(40, [1.0] * 40))
    vals.update(kw)
    return evaluate(params, start=start, output="rates", airframe=load_airframe("px4_sih"),
                    stale_hold=0.5, max_loss=0.4, cfg=CFG, **vals)


def test_px4_sitl_defaults_pass_with_a_start_auto():
    r = _report(PX4_SITL)
    assert not r.failed, r.summary()
    assert r.summary().startswith("preflight passed")


@pytest.mark.parametrize("value, status", [(1.0, Status.PASS), (0.8, Status.PASS),
                                           (5.0, Status.FAIL), (1.6, Status.FAIL),
                                           (0.5, Status.WARN), (0.0, Status.FAIL)])
def test_offboard_loss_timeout(value, status):
    """Longer than the app's 0.5 s stale hold (else PX4's failsafe comes first: a warning), at
    most 1.5 s."""
    assert row_offboard_loss_timeout({"COM_OF_LOSS_T": value}, CFG, 0.5).status is status


def test_offboard_loss_timeout_not_reported_fails():
    assert row_offboard_loss_timeout({}, CFG, 0.5).status is Status.FAIL


@pytest.mark.parametrize("value, pilot, auto", [
    (0, Status.PASS, Status.WARN),   # Position mode: the pilot's sticks; without: NAV_RCL_ACT
    (1, Status.PASS, Status.WARN),
    (2, Status.WARN, Status.WARN),   # Stabilized holds nothing
    (3, Status.PASS, Status.PASS),
    (4, Status.PASS, Status.PASS),
    (5, Status.PASS, Status.PASS),
    (6, Status.FAIL, Status.FAIL),   # Terminate
    (7, Status.FAIL, Status.FAIL),   # Disarm in the air
])
def test_offboard_loss_action(value, pilot, auto):
    p = {"COM_OBL_RC_ACT": float(value), "NAV_RCL_ACT": 2.0}
    assert row_offboard_loss_action(p, Start.PILOT).status is pilot
    assert row_offboard_loss_action(p, Start.AUTO).status is auto


def test_rc_loss_ignored_in_offboard_fails_a_pilot_start_only():
    p = {"COM_RCL_EXCEPT": 4.0 + 1.0}  # bits 0 (Mission) and 2 (Offboard)
    row = row_rc_loss_exceptions(p, Start.PILOT)
    assert row.status is Status.FAIL and "value 1" in row.fix
    assert row_rc_loss_exceptions(p, Start.AUTO).status is Status.PASS
    assert row_rc_loss_exceptions({"COM_RCL_EXCEPT": 3.0}, Start.PILOT).status is Status.PASS


@pytest.mark.parametrize("value, status", [(1, Status.PASS), (2, Status.PASS), (3, Status.PASS),
                                           (5, Status.FAIL), (6, Status.FAIL)])
def test_rc_loss_action(value, status):
    assert row_rc_loss_action({"NAV_RCL_ACT": float(value)}).status is status


@pytest.mark.parametrize("value, status", [(0, Status.WARN), (1, Status.PASS), (3, Status.PASS),
                                           (5, Status.FAIL), (6, Status.FAIL)])
def test_datalink_loss_without_a_pilot(value, status):
    assert row_datalink_loss({"NAV_DLL_ACT": float(value)}, Start.AUTO).status is status


def test_datalink_loss_disabled_is_fine_with_a_pilot():
    assert row_datalink_loss({"NAV_DLL_ACT": 0.0}, Start.PILOT).status is Status.PASS


def test_geofence_action_and_extent():
    assert row_geofence({"GF_ACTION": 4.0}).status is Status.FAIL
    assert row_geofence({"GF_ACTION": 0.0}).status is Status.WARN
    assert row_geofence({"GF_ACTION": 3.0}).status is Status.PASS
    small = {"GF_ACTION": 3.0, "GF_MAX_HOR_DIST": 1.5}
    assert row_geofence(small, (2.5, 5.0)).status is Status.FAIL
    assert row_geofence(small | {"GF_MAX_HOR_DIST": 30.0}, (2.5, 5.0)).status is Status.PASS
    assert row_geofence(small | {"GF_MAX_VER_DIST": 4.0, "GF_MAX_HOR_DIST": 0.0},
                        (2.5, 5.0)).status is Status.FAIL


def test_mission_extent_of_the_paper_circle():
    from offboard.mission import load_mission

    hor, ver = mission_extent(load_mission("hold_circle_hold"))
    # Section 6.4: x_init + 2.5 cos(pi t / 10), ...: a circle of 2.5 m about where tracking
    # starts; held at 5 m above home
    assert hor == pytest.approx(2.5, abs=0.01) and ver == pytest.approx(5.0, abs=0.01)


def test_battery():
    p = {"BAT_LOW_THR": 0.15, "BAT1_N_CELLS": 4.0}
    assert row_battery(1.0, 16.2, p, CFG).status is Status.PASS
    assert row_battery(0.4, 15.6, p, CFG).status is Status.WARN
    assert row_battery(0.2, 15.0, p, CFG).status is Status.FAIL
    assert row_battery(1.0, 14.0, p, CFG).status is Status.FAIL  # 3.5 V a cell
    assert row_battery(None, None, p, CFG).status is Status.FAIL
    # BAT_LOW_THR above the file's minimum wins
    assert row_battery(0.35, 16.0, {"BAT_LOW_THR": 0.4}, CFG).status is Status.FAIL


def test_estimator():
    assert row_estimator(0x3FF, True).status is Status.PASS
    row = row_estimator(0x3FF & ~8, True)  # no horizontal position
    assert row.status is Status.FAIL and "horizontal position" in row.seen
    assert row_estimator(0x3FF | 1024, True).status is Status.FAIL  # GPS glitch
    assert row_estimator(None, True).status is Status.WARN
    assert row_estimator(None, False).status is Status.FAIL


def test_arming_refusal_names_px4s_reasons():
    assert row_arming(True, False).status is Status.PASS
    assert row_arming(False, True).status is Status.PASS  # already armed (a pilot start)
    row = row_arming(False, False, ["No manual control input", "Battery low"])
    assert row.status is Status.FAIL
    assert row.seen == "PX4 refuses to arm: No manual control input; Battery low"
    assert row_arming(False, False, None).seen == "PX4 refuses to arm"  # no report sent
    assert row_arming(None, False).seen == "unknown"


def test_manual_control_required_for_a_pilot_start():
    assert row_manual_control(False, Start.PILOT).status is Status.FAIL
    assert row_manual_control(None, Start.PILOT).status is Status.FAIL
    assert row_manual_control(True, Start.PILOT).status is Status.PASS
    assert row_manual_control(False, Start.AUTO).status is Status.PASS


def test_lowest_rates_follow_the_code():
    from offboard.control.timing import MAX_STEP_PERIODS

    att, pos = lowest_rates()
    assert att == pytest.approx(1 / (MAX_STEP_PERIODS * 0.004))  # 83.3 Hz
    assert pos == pytest.approx(25.0)  # the link budget's floor (held between samples)
    assert row_stream("ATTITUDE rate", 80.0, att, 250, 1.2).status is Status.FAIL
    assert row_stream("ATTITUDE rate", 90.0, att, 250, 1.2).status is Status.WARN
    assert row_stream("ATTITUDE rate", 200.0, att, 250, 1.2).status is Status.PASS


def test_round_trip():
    assert row_round_trip(40, [1.0] * 40, 0.4, CFG).status is Status.PASS
    assert row_round_trip(40, [50.0] * 40, 0.4, CFG).status is Status.WARN
    assert row_round_trip(40, [150.0] * 40, 0.4, CFG).status is Status.FAIL
    assert row_round_trip(40, [1.0] * 20, 0.4, CFG).status is Status.FAIL  # half lost
    assert row_round_trip(40, [], 0.4, CFG).status is Status.FAIL


def test_version_against_output():
    assert row_version((1, 17, 0), "actuator").status is Status.FAIL
    assert row_version((1, 13, 3), "actuator").status is Status.PASS
    assert row_version((1, 17, 0), "rates").status is Status.PASS
    assert row_version(None, "actuator").status is Status.FAIL
    assert row_version(None, "rates").status is Status.WARN


def test_hover_thrust_against_the_airframe():
    sih, hw = load_airframe("px4_sih"), load_airframe("paper_hw")
    assert row_hover_thrust(0.5, None, sih, CFG).status is Status.PASS  # 0.491 vs 0.5
    assert row_hover_thrust(0.5, 0.494, sih, CFG).status is Status.PASS  # measured in hover
    # paper_hw predicts 0.317 on PX4's SIH quad: PX4's default 0.5 is no measurement (WARN),
    # a value someone set is (FAIL), and so is the thrust commanded in a hover
    row = row_hover_thrust(0.5, None, hw, CFG)
    assert row.status is Status.WARN and "--airframe" in row.fix and "default" in row.seen
    assert row_hover_thrust(0.49, None, hw, CFG).status is Status.FAIL
    assert row_hover_thrust(0.5, 0.49, hw, CFG).status is Status.FAIL
    # the thrust measured in a hover wins over the parameter
    assert row_hover_thrust(0.5, 0.6, sih, CFG).status is Status.WARN


def test_summary_names_every_failing_check_on_one_line():
    r = _report(PX4_SITL | {"COM_OF_LOSS_T": 5.0, "COM_OBL_RC_ACT": 7.0}, start=Start.PILOT)
    s = r.summary()
    assert "\n" not in s
    assert {x.check for x in r.failed} == {"COM_OF_LOSS_T", "COM_OBL_RC_ACT", "RC / joystick"}
    for name in ("COM_OF_LOSS_T 5 s", "COM_OBL_RC_ACT 7 (Disarm)", "RC / joystick absent"):
        assert name in s
    assert r.to_json()["ok"] is False


def test_preflight_file_loads_and_bad_values_name_file_and_key(tmp_path):
    cfg = load_preflight()
    assert cfg.of_loss_max == 1.5 and cfg.request_hz == 250.0
    bad = tmp_path / "p.yaml"
    from offboard.app.preflight import PREFLIGHT_FILE

    bad.write_text(PREFLIGHT_FILE.read_text().replace("min_remaining: 0.30", "min_remaining: 2"))
    with pytest.raises(ConfigError, match=r"p\.yaml: battery\.min_remaining: expected a number "
                                          r"<= 1\.0"):
        load_preflight(bad)
    bad.write_text(PREFLIGHT_FILE.read_text() + "typo_key: 1\n")
    with pytest.raises(ConfigError, match="typo_key: unknown key"):
        load_preflight(bad)


def test_the_bundled_vehicle_knows_every_parameter_the_check_reads():
    """An unknown name costs MAVSDK a 3 s timeout and queues the reads after it."""
    from offboard.app.preflight import PARAMS
    from sim.params import load_params

    store = load_params()
    assert [n for n in PARAMS if n not in store.specs] == []
