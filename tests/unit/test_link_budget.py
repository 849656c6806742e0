"""The link budget (offboard/app/link/budget.py), the setpoint filter, the app's MAVLink identity
(offboard/app/link/identity.py) and the bridge's frame splitter: pure functions, no vehicle."""

from __future__ import annotations

import pytest

from offboard.app.link.budget import (
    MIN_ATTITUDE_HZ,
    MIN_POSITION_HZ,
    LinkKind,
    SetpointFilter,
    frame,
    plan,
    serial_baud,
)
from offboard.app.link.identity import MAV_COMP_ID_ONBOARD_COMPUTER, load_identity
from offboard.config import ConfigError
from tools.serial_bridge import split_frames


def test_network_link_keeps_250_hz():
    p = plan("udpin://0.0.0.0:14540")
    assert p.kind is LinkKind.NETWORK and p.attitude_hz == 250 and p.fits


@pytest.mark.parametrize("baud, att, pos", [(921600, 250, 250), (115200, 125, 50)])
def test_serial_plan_fits_both_directions_with_margin(baud, att, pos):
    p = plan(f"serial:///dev/ttyAMA0:{baud}")
    assert (p.attitude_hz, p.position_hz) == (att, pos), p.describe()
    line = baud / 10
    assert p.fits
    assert p.down_load <= 0.75 * line and p.up_load <= 0.75 * line, p.describe()
    # one setpoint per attitude sample: the uplink is the attitude rate of SET_ATTITUDE_TARGET
    assert p.setpoint_hz == att and p.up_load >= att * frame("SET_ATTITUDE_TARGET")


def test_a_router_url_is_budgeted_as_the_uart_behind_it():
    p = plan("udpin://0.0.0.0:14540", line_baud=115200)
    assert p.kind is LinkKind.SERIAL and (p.attitude_hz, p.position_hz) == (125, 50)


def test_57600_is_refused_in_one_line_naming_baud_and_rates():
    p = plan("serial:///dev/ttyUSB0:57600")
    assert not p.fits
    assert p.attitude_hz < MIN_ATTITUDE_HZ
    msg = p.refusal()
    assert "\n" not in msg and "57600 baud" in msg and "not arming" in msg
    assert f"ATTITUDE {p.attitude_hz:.0f} Hz" in msg and "83.3 Hz" in msg


def test_refusal_after_measuring_names_the_vehicle_limit():
    p = plan("serial:///dev/ttyAMA0:115200")
    msg = p.refusal((40.0, 20.0))
    assert "measured ATTITUDE 40 Hz" in msg and "MAV_x_RATE" in msg and "5760 B/s" in msg


def test_minimum_rates_are_the_controller_timing_limits():
    from offboard.app.runtime import PERIOD
    from offboard.control.timing import MAX_STEP_PERIODS

    # the slowest ATTITUDE whose every interval the controller integrates whole
    assert MIN_ATTITUDE_HZ == pytest.approx(1.0 / (MAX_STEP_PERIODS * PERIOD))
    assert MIN_POSITION_HZ == 25.0


def test_serial_url_without_baud_is_a_config_error():
    assert serial_baud("udpin://0.0.0.0:14540") is None
    assert serial_baud("serial:///dev/ttyAMA0:921600") == 921600
    with pytest.raises(ConfigError, match="serial URL ends in :BAUD"):
        serial_baud("serial:///dev/ttyAMA0")


def test_setpoint_filter_drops_only_unchanged_resends_within_keepalive(monkeypatch):
    import offboard.app.link.budget as b

    now = [100.0]
    monkeypatch.setattr(b.time, "perf_counter", lambda: now[0])
    f = SetpointFilter(keepalive=0.05)
    assert f((1.0, 0.0, 0.0, 0.5))
    now[0] += 0.006
    assert not f((1.0, 0.0, 0.0, 0.5))  # the loop's stale-hold re-send
    assert f((1.1, 0.0, 0.0, 0.5))  # a new setpoint always goes
    now[0] += 0.051
    assert f((1.1, 0.0, 0.0, 0.5))  # the keep-alive
    assert (f.sent, f.dropped) == (3, 1)


def test_identity_defaults_to_an_onboard_computer(tmp_path):
    ident = load_identity(environ={})
    assert ident.component_id == MAV_COMP_ID_ONBOARD_COMPUTER == 191
    assert load_identity(environ={"OFFBOARD_MAV_SYSID": "6"}).system_id == 6
    with pytest.raises(ConfigError, match="OFFBOARD_MAV_COMPID: expected an integer 1..255"):
        load_identity(environ={"OFFBOARD_MAV_COMPID": "300"})
    bad = tmp_path / "link.yaml"
    bad.write_text("system_id: 1\ncomponent_id: 0\n")
    with pytest.raises(ConfigError, match="component_id"):
        load_identity(bad, environ={})


def test_split_frames_cuts_v1_v2_and_signed_frames_and_skips_garbage():
    v2 = bytes([0xFD, 3, 0, 0, 7, 1, 1, 30, 0, 0]) + b"abc" + b"cc"
    v2s = bytes([0xFD, 2, 1, 0, 8, 1, 1, 30, 0, 0]) + b"ab" + b"cc" + bytes(13)
    v1 = bytes([0xFE, 2, 9, 1, 1, 0]) + b"xy" + b"cc"
    buf = bytearray(b"\x00\x11" + v2 + v1 + v2s + v2[:5])
    assert split_frames(buf) == [v2, v1, v2s]
    assert bytes(buf) == v2[:5]  # the partial frame waits for the rest


def test_rates_are_counted_in_the_vehicles_clock():
    """PX4 SITL behind real time (0.7 x: 2.1 s of its clock in 3 s of wall) sending its asked
    100 Hz: 210 samples are 100 Hz of its clock, not the 70 Hz the wall clock reads; an
    autopilot with no clock (time_boot 0) is counted in wall time."""
    from offboard.app.link.budget import StreamCount

    a, b = StreamCount(10, 5, 100.0, 7.0), StreamCount(220, 110, 103.0, 9.1)
    att, pos = b.rates_since(a)
    assert att == pytest.approx(100.0) and pos == pytest.approx(50.0)
    assert StreamCount(220, 110, 103.0, 0.0).rates_since(StreamCount(10, 5, 100.0, 0.0)) == \
        pytest.approx((70.0, 35.0))
