"""PX4 SITL failing under the app mid-mission: GPS loss takes the EKF's local position away.

One real flight (~60 s): PX4 SITL (SIH) behind the link fault injector with no link faults,
`offboard fly` in a subprocess (the campaign's own fly_case, so the test and the campaign's
row measure the same thing), SIM_GPS_USED set to 0 five seconds into the mission (SIH has no
GPS failure injection; see offboard/campaign.py). EKF2 dead-reckons for
EKF2_NOAID_TOUT, then declares local position invalid; from that moment the app must leave
offboard within 1 s with a reason a pilot understands, land, and leave readable logs."""

from __future__ import annotations

import warnings

import pytest

from offboard.app.safety import position_lost
from offboard.campaign import CASES, fly_case, px4_estimate_timeline, read_events
from tests.conftest import TEST_INSTANCES

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


#: ms: |period - 4 ms| p99 of a loop that could not keep its rate (no-work floor on these hosts
#: ~3.5 ms, python -m tools.jitter; the starved GPS-loss flights had 61-123 ms)
STARVED_P99_MS = 20.0


def _loop_p99_ms(run_dir) -> float | None:
    """The flight's |period - 4 ms| p99 (ms) from its result.json, None if there is none."""
    import json

    path = run_dir / "result.json"
    if not path.exists():
        return None
    return json.loads(path.read_text()).get("timing_full", {}).get("period_err_p99_ms")


def test_gps_loss_on_px4_leaves_offboard_within_a_second(tmp_path):
    from offboard.px4_sitl import find_px4_sitl

    if find_px4_sitl() is None:
        pytest.skip("no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")
    case = next(c for c in CASES if c.name == "gps")
    # the precondition is a flight still tracking when the estimate goes invalid: on the shared
    # 2-core CI host the app's loop can be starved and fail safe before it (seen at load 8-13:
    # the loop at 50-120 Hz with 60-220 ms gaps, then "tilt", "not following", "stale
    # telemetry"). Such a flight is flown once more, with a warning that says why. It fails the
    # test instead when its loop was not starved (a controller or safety check that fails on a
    # healthy host), when its reason is the lost estimate (the behaviour under test, before
    # the estimate was lost), or when the second flight ends early too
    retried = []
    for attempt in range(2):
        out = tmp_path / f"try{attempt}"
        row = fly_case(case, "px4", "linkfault", out, seed=1, timeout=150.0,
                       echo=lambda s: None, px4_instances=TEST_INSTANCES)
        items, ok = read_events(out / "gps" / "events.txt")
        t_fs = next((t for t, m in items if m.startswith("FAILSAFE")), None)
        ulogs = sorted((out / "gps").glob("*.ulg"))
        tl = px4_estimate_timeline(ulogs[-1]) if ulogs else {}
        # in PX4's clock (its ULog): it left OFFBOARD before its estimate went invalid
        early = tl.get("t_invalid") is None or (tl.get("left_after_s") or 0.0) < 0.0
        if row.fault_start_event_s is not None and not early:
            break
        p99 = _loop_p99_ms(out / "gps")
        why = (f"flight {attempt + 1} ended before PX4's estimate went invalid (host load "
               f"{row.load}, loop period error p99 {p99} ms): {row.end}; {row.note}")
        assert not position_lost(row.failsafe or ""), why
        assert p99 is not None and p99 > STARVED_P99_MS, why
        retried.append(why)
        warnings.warn(f"GPS-loss case flown again: {why}", stacklevel=1)
    else:
        pytest.fail("; ".join(retried))
    why = {"end": row.end, "note": row.note, "retried": retried}
    tmp_path = out
    assert ok, why
    # the app: FAILSAFE within 1 s of the first ESTIMATOR_STATUS that said "invalid", as the
    # proxy saw it on PX4's raw downlink (one clock: the proxy's wall time vs events.txt),
    # with the estimator's reason; no other failsafe first (a flight that went on after the
    # fault started is judged on what the fault must cause)
    assert t_fs is not None and row.react_s is not None, why
    assert 0.0 <= row.react_s < 1.0, (row.react_s, why)
    assert row.end.startswith("failsafe: position estimate lost"), why
    assert "GPS" in row.end and "horizontal position" in row.end, why
    msgs = [m for _, m in items]
    assert not any(m.startswith("mission complete") for m in msgs), msgs
    i_fs = next(i for i, m in enumerate(msgs) if m.startswith("FAILSAFE"))
    t_fs = items[i_fs][0]
    t_stop = next(t for t, m in items[i_fs:] if m.startswith("offboard stopped"))
    assert t_stop - t_fs < 1.0, (t_fs, t_stop)
    assert "landed" in msgs and "disarmed" in msgs
    # the vehicle itself (PX4's ULog, its clock): out of OFFBOARD no later than 1 s after
    # xy_valid fell (the app's Land)
    assert ulogs
    assert tl["t_invalid"] is not None, tl
    assert tl["left_after_s"] is not None and tl["left_after_s"] < 1.0, tl
    assert row.logs_ok, row.logs
    assert "disarmed" in row.vehicle, row.vehicle


def test_motor_failure_on_px4_fails_safe_and_disarms_the_crashed_vehicle(tmp_path):
    """Motor 1 stops 5 s into the mission (INJECT_FAILURE unit 101 with CA_FAILURE_MODE 1):
    the vehicle flips, the tilt failsafe fires, and the vehicle tumbles on the ground where
    PX4's land detector never fires. The app force-disarms it (before: land timed out after
    60 s and the app exited with the crashed vehicle armed)."""
    from offboard.px4_sitl import find_px4_sitl

    if find_px4_sitl() is None:
        pytest.skip("no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")
    case = next(c for c in CASES if c.name == "motor")
    row = fly_case(case, "px4", "linkfault", tmp_path, seed=1, timeout=150.0,
                   echo=lambda s: None, px4_instances=TEST_INSTANCES)
    items, ok = read_events(tmp_path / "motor" / "events.txt")
    assert ok
    msgs = [m for _, m in items]
    assert not any(m.startswith("mission complete") for m in msgs), msgs
    assert row.end.startswith("failsafe: "), row.end
    t_fs = next(t for t, m in items if m.startswith("FAILSAFE"))
    assert row.fault_start_event_s is not None and t_fs >= row.fault_start_event_s, row.end
    t_crash = next((t for t, m in items if m.startswith("crashed")), None)
    assert t_crash is not None, msgs[-6:]
    # down and disarmed within seconds, not after the 60 s land timeout
    assert t_crash - t_fs < 15.0, (t_fs, t_crash)
    assert msgs[-1] == "disarmed" or "disarmed" in msgs[msgs.index(
        next(m for m in msgs if m.startswith("crashed"))):], msgs[-6:]
    assert "disarmed" in row.vehicle, row.vehicle  # PX4's own heartbeat says so
