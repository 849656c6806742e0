"""The vehicle's MAVLink protocol through a raw pymavlink client (no MAVSDK): heartbeat and
PX4 mode encoding, COMMAND_ACK results, REQUEST_MESSAGE, SET_MESSAGE_INTERVAL, parameters,
TIMESYNC, the answers to parameter-by-index, home and capability requests, the setpoint type
masks as decoded, and the CLI's one-line errors."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import common as M

from sim.params import load_params
from sim.streams import mode_from_px4, px4_custom_mode
from sim.vehicle import pack_int_param, unpack_int_param


def test_px4_custom_mode_encoding_matches_px4_custom_mode_h():
    assert px4_custom_mode("OFFBOARD") == 6 << 16
    assert px4_custom_mode("AUTO.LOITER") == (4 << 16) | (3 << 24)
    assert px4_custom_mode("AUTO.TAKEOFF") == (4 << 16) | (2 << 24)
    assert px4_custom_mode("AUTO.LAND") == (4 << 16) | (6 << 24)
    assert mode_from_px4(3, 0) == "POSCTL"
    assert mode_from_px4(4, 6) == "AUTO.LAND"
    assert mode_from_px4(99, 0) is None


def test_heartbeat_identifies_a_px4_quadrotor(vehicle_client):
    ep, c = vehicle_client
    hb = c.wait_for("HEARTBEAT", 3.0)
    assert hb.get_srcSystem() == ep.system_id == 1 and hb.get_srcComponent() == 1
    assert hb.type == M.MAV_TYPE_QUADROTOR and hb.autopilot == M.MAV_AUTOPILOT_PX4
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == px4_custom_mode("AUTO.LOITER")  # PX4 sits in Hold after boot
    assert hb.system_status == M.MAV_STATE_STANDBY
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 framing (v1 frames start 0xFE)
    assert c.wait_for("EXTENDED_SYS_STATE", 3.0).landed_state == M.MAV_LANDED_STATE_ON_GROUND


def test_command_acks_accepted_denied_unsupported(vehicle_client):
    ep, c = vehicle_client
    # unknown command -> UNSUPPORTED
    ack = c.command(M.MAV_CMD_DO_SET_SERVO, 1, 1500)
    assert ack is not None and ack.result == M.MAV_RESULT_UNSUPPORTED
    # offboard without a setpoint, disarmed -> ACCEPTED (PX4 allows any mode while disarmed),
    # then arming is refused until a setpoint arrives; back to Hold
    ack = c.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == (
        M.MAV_RESULT_TEMPORARILY_REJECTED)
    assert c.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 3).result == M.MAV_RESULT_ACCEPTED
    # a PX4 main mode that does not exist -> DENIED; one this vehicle does not fly (MANUAL)
    ack = c.command(M.MAV_CMD_DO_SET_MODE, 1, 42, 0)
    assert ack.result == M.MAV_RESULT_DENIED
    ack = c.command(M.MAV_CMD_DO_SET_MODE, 1, 1, 0)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    # arm on the ground -> ACCEPTED, heartbeat shows it
    ack = c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    hb = c.wait_for("HEARTBEAT", 3.0, lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb is not None and hb.system_status == M.MAV_STATE_ACTIVE
    # take off, then disarm in flight -> DENIED; forced -> ACCEPTED
    assert c.command(M.MAV_CMD_NAV_TAKEOFF, *[float("nan")] * 7).result == M.MAV_RESULT_ACCEPTED
    air = c.wait_for("EXTENDED_SYS_STATE", 8.0,
                     lambda m: m.landed_state in (M.MAV_LANDED_STATE_TAKEOFF,
                                                  M.MAV_LANDED_STATE_IN_AIR))
    assert air is not None
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == M.MAV_RESULT_DENIED
    ack = c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert ack.target_system == 255 and ack.target_component == 190


def test_request_message_and_message_interval(vehicle_client):
    ep, c = vehicle_client
    ack = c.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    av = c.wait_for("AUTOPILOT_VERSION", 2.0)
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert (av.flight_sw_version >> 24) == 1  # PX4 v1.x encoding
    assert c.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION).result == 0
    assert c.wait_for("HOME_POSITION", 2.0) is not None
    assert c.command(M.MAV_CMD_REQUEST_MESSAGE, 12345).result == M.MAV_RESULT_DENIED
    # 100 Hz ALTITUDE (default 10 Hz), read back through MESSAGE_INTERVAL
    ack = c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ALTITUDE, 10000)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    c.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_MESSAGE_INTERVAL,
              M.MAVLINK_MSG_ID_ALTITUDE)
    mi = c.wait_for("MESSAGE_INTERVAL", 2.0)
    assert mi.message_id == M.MAVLINK_MSG_ID_ALTITUDE and mi.interval_us == 10000
    c.recv(0.2)
    before = c.received.get("ALTITUDE", 0)
    c.recv(1.0)
    while True:  # drain for ~1 s
        got = c.received.get("ALTITUDE", 0) - before
        if got > 60:
            break
        if not c.recv(0.5):
            break
    assert got > 60
    # disable it
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ALTITUDE, -1).result == 0
    c.recv(0.3)
    n0 = c.received.get("ALTITUDE", 0)
    c.recv(0.5)
    assert c.received.get("ALTITUDE", 0) == n0
    # a message the vehicle cannot stream
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD,
                     1e5).result == M.MAV_RESULT_DENIED


def test_a_command_can_keep_the_telemetry_that_came_before_its_ack(vehicle_client):
    # a client that reads every sample itself (the lockstep test's) must not lose the ones
    # that arrive while it waits for an ACK; a plain wait drops them (only newer ones count)
    ep, c = vehicle_client
    for keep in (True, False):
        c.pending.clear()
        time.sleep(0.1)  # unread: ~25 ATTITUDE samples queue up before the ACK is sent
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 4000,
                         keep_older=keep).result == M.MAV_RESULT_ACCEPTED
        kept = sum(m.get_type() == "ATTITUDE" for m in c.pending)
        assert kept >= 10 if keep else kept < 5, (keep, kept)


def test_command_int_is_handled_like_command_long(vehicle_client):
    ep, c = vehicle_client
    c.send(M.MAVLink_command_int_message(1, 1, 0, M.MAV_CMD_REQUEST_MESSAGE, 0, 0,
                                         M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
    ack = c.wait_for("COMMAND_ACK", 2.0, lambda m: m.command == M.MAV_CMD_REQUEST_MESSAGE)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    c.send(M.MAVLink_command_int_message(1, 1, 0, 31337, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    ack = c.wait_for("COMMAND_ACK", 2.0, lambda m: m.command == 31337)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED


def test_commands_for_other_systems_are_ignored(vehicle_client):
    ep, c = vehicle_client
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=7, timeout=0.5) is None
    assert ep.vehicle.links[0].stats.rx_other_system >= 1
    assert not ep.vehicle.autopilot.armed


def test_parameters_list_read_set(vehicle_client):
    ep, c = vehicle_client
    c.send(M.MAVLink_param_request_list_message(1, 1))
    seen = {}
    while True:
        m = c.wait_for("PARAM_VALUE", 1.0)
        if m is None:
            break
        seen[m.param_id] = m
        if len(seen) == m.param_count:
            break
    store = load_params()
    assert set(seen) == set(store.names)
    for name in ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "MIS_TAKEOFF_ALT", "MPC_THR_HOVER"):
        assert name in seen
    hover = seen["MPC_THR_HOVER"].param_value
    assert hover == pytest.approx(ep.vehicle.airframe.hover_thrust, rel=1e-6)
    assert seen["COM_OBL_RC_ACT"].param_type == M.MAV_PARAM_TYPE_INT32
    action = unpack_int_param(seen["COM_OBL_RC_ACT"].param_value)  # bytewise, as PX4
    assert action == int(store.get("COM_OBL_RC_ACT"))
    # read by name
    c.send(M.MAVLink_param_request_read_message(1, 1, b"COM_OF_LOSS_T", -1))
    m = c.wait_for("PARAM_VALUE", 2.0, lambda m: m.param_id == "COM_OF_LOSS_T")
    assert m.param_value == pytest.approx(store.get("COM_OF_LOSS_T"))
    # set a float: takes effect in the live dict the autopilot reads
    c.send(M.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 2.5, M.MAV_PARAM_TYPE_REAL32))
    m = c.wait_for("PARAM_VALUE", 2.0, lambda m: m.param_id == "COM_OF_LOSS_T")
    assert m.param_value == pytest.approx(2.5)
    assert ep.vehicle.autopilot.param("COM_OF_LOSS_T") == pytest.approx(2.5)
    # set an int bytewise
    c.send(M.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", pack_int_param(5),
                                       M.MAV_PARAM_TYPE_INT32))
    m = c.wait_for("PARAM_VALUE", 2.0, lambda m: m.param_id == "COM_OBL_RC_ACT")
    assert unpack_int_param(m.param_value) == 5
    # out of range -> refused, the answer carries the value still in effect
    c.send(M.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 1e6, M.MAV_PARAM_TYPE_REAL32))
    m = c.wait_for("PARAM_VALUE", 2.0, lambda m: m.param_id == "COM_OF_LOSS_T")
    assert m.param_value == pytest.approx(2.5)
    # unknown name -> silence (PX4 behaviour)
    c.send(M.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1))
    assert c.wait_for("PARAM_VALUE", 0.5, lambda m: m.param_id == "NO_SUCH_PARAM") is None


def test_timesync_is_answered_in_sim_time(vehicle_client):
    ep, c = vehicle_client
    c.send(M.MAVLink_timesync_message(0, 123456789))
    m = c.wait_for("TIMESYNC", 2.0, lambda m: m.ts1 == 123456789)
    assert m is not None and 0 < m.tc1 < 60e9  # ns since the vehicle started


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sim", *args], capture_output=True, text=True,
                          timeout=60)


@pytest.mark.slow
def test_cli_bad_flags_and_config_are_one_line_errors(tmp_path):
    r = _cli("--speed", "-2")
    assert r.returncode != 0 and "Traceback" not in r.stderr and "--speed" in r.stderr
    r = _cli("--config", "no_such_env")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "no_such_env" in r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nwind: {mean_speed: -3}\n")
    r = _cli("--config", str(bad))
    assert r.returncode == 2 and "wind.mean_speed" in r.stderr and "Traceback" not in r.stderr
    badp = tmp_path / "params.yaml"
    badp.write_text("COM_OF_LOSS_T: {default: 1, mni: 0}\n")
    r = _cli("--params", str(badp))
    assert r.returncode == 2 and "COM_OF_LOSS_T.mni" in r.stderr and "Traceback" not in r.stderr
    r = _cli("--port-offboard", "70000")
    assert r.returncode == 2 and "--port-offboard" in r.stderr


@pytest.mark.slow
def test_cli_port_in_use_names_the_port():
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        r = _cli("--local-port-offboard", str(port), "--no-gcs")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"127.0.0.1:{port}" in r.stderr and "in use" in r.stderr


def test_param_read_by_index_answers_that_parameter(vehicle_client):
    ep, c = vehicle_client
    store = load_params()
    for i in (0, len(store.names) // 2, len(store.names) - 1):
        c.send(M.MAVLink_param_request_read_message(1, 1, b"", i))
        m = c.wait_for("PARAM_VALUE", 2.0, lambda m, i=i: m.param_index == i)
        assert m is not None, i
        assert m.param_id == store.names[i] and m.param_count == len(store.names)
        # the same value the by-name read gives
        c.send(M.MAVLink_param_request_read_message(1, 1, m.param_id.encode(), -1))
        by_name = c.wait_for("PARAM_VALUE", 2.0, lambda n, pid=m.param_id: n.param_id == pid)
        assert by_name.param_value == m.param_value and by_name.param_index == i
    c.send(M.MAVLink_param_request_read_message(1, 1, b"", len(store.names)))  # one past
    assert c.wait_for("PARAM_VALUE", 0.5, lambda m: m.param_index == len(store.names)) is None


def test_home_position_and_capabilities_on_request(vehicle_client):
    ep, c = vehicle_client
    gpi = c.wait_for("GLOBAL_POSITION_INT", 3.0)
    ack = c.command(M.MAV_CMD_GET_HOME_POSITION)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    home = c.wait_for("HOME_POSITION", 2.0)
    # on the ground at boot: home is where the vehicle stands, in both frames
    assert (home.x, home.y, home.z) == pytest.approx((0.0, 0.0, 0.0), abs=0.05)
    assert abs(home.latitude - gpi.lat) <= 2 and abs(home.longitude - gpi.lon) <= 2  # 1e-7 deg
    ack = c.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    v = c.wait_for("AUTOPILOT_VERSION", 2.0)
    for cap in (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2, M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
                M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET,
                M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED):
        assert v.capabilities & cap, cap
    # PX4's flight_sw_version: major << 24 | minor << 16 | patch << 8 | type (255 = release)
    fw = v.flight_sw_version
    assert ((fw >> 24) & 0xFF, (fw >> 16) & 0xFF, (fw >> 8) & 0xFF) == ep.vehicle.px4_version
    assert fw & 0xFF == 255


def test_setpoint_type_masks_over_the_wire(vehicle_client):
    """What the vehicle decodes from each SET_ATTITUDE_TARGET / SET_POSITION_TARGET_LOCAL_NED
    type mask (PX4's mavlink_receiver rules): ignored rates are zero, an ignored thrust keeps
    the previous one, and a position target carries only the fields the mask keeps."""
    from sim import autopilot as ap

    ep, c = vehicle_client
    v = ep.vehicle

    def sent(msg, kind):
        n = v.counters["setpoints"]
        c.send(msg)
        assert wait_for_count(v, n + 1), "no setpoint decoded"
        sp = v._last_sp
        assert isinstance(sp, kind), sp
        return sp

    q = [1.0, 0.0, 0.0, 0.0]
    sp = sent(M.MAVLink_set_attitude_target_message(0, 1, 1, 128, q, 0.1, 0.2, 0.3, 0.6),
              ap.RatesSetpoint)
    assert list(sp.rates) == pytest.approx([0.1, 0.2, 0.3]) and sp.thrust == pytest.approx(0.6)
    sp = sent(M.MAVLink_set_attitude_target_message(0, 1, 1, 128 | 1 | 64, q, 0.1, 0.2, 0.3,
                                                    0.9), ap.RatesSetpoint)
    assert list(sp.rates) == pytest.approx([0.0, 0.2, 0.3])  # roll rate ignored
    assert sp.thrust == pytest.approx(0.6)  # thrust ignored: the previous one stays
    sp = sent(M.MAVLink_set_attitude_target_message(0, 1, 1, 1 | 2 | 4, [0.0, 1.0, 0.0, 0.0],
                                                    0.0, 0.0, 0.0, 0.5), ap.AttitudeSetpoint)
    assert list(sp.q) == pytest.approx([0.0, 1.0, 0.0, 0.0]) and sp.body_rates is None
    no_accel_no_yaw_rate = 0b111 << 6 | 1 << 11  # POSITION_TARGET_TYPEMASK bits 6-8, 11
    # position + velocity, yaw ignored (bit 10)
    mask = no_accel_no_yaw_rate | 1 << 10
    sp = sent(M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask, 1.0, 2.0, -3.0, 0.5, 0.0, 0.0, 0, 0, 0, 1.2, 0),
        ap.PositionSetpoint)
    assert list(sp.position) == pytest.approx([1.0, 2.0, -3.0])
    assert list(sp.velocity) == pytest.approx([0.5, 0.0, 0.0]) and sp.yaw is None
    # velocity only (position bits set), with yaw
    mask = 0b111 | no_accel_no_yaw_rate
    sp = sent(M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask, 9.0, 9.0, 9.0, 0.0, 1.0, 0.0, 0, 0, 0, 0.7, 0),
        ap.PositionSetpoint)
    assert sp.position is None and list(sp.velocity) == pytest.approx([0.0, 1.0, 0.0])
    assert sp.yaw == pytest.approx(0.7)
    # a frame PX4 does not fly this way is refused, not misread
    n = v.counters["setpoints_rejected"]
    c.send(M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_BODY_NED, 0, 1.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert wait_for_count(v, n + 1, "setpoints_rejected")


def wait_for_count(v, n: int, key: str = "setpoints", timeout: float = 2.0) -> bool:
    import time

    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if v.counters[key] >= n:
            return True
        time.sleep(0.01)
    return False
