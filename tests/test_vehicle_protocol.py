"""The vehicle's MAVLink protocol through a raw pymavlink client (no MAVSDK): heartbeat and
PX4 mode encoding, COMMAND_ACK results, REQUEST_MESSAGE, SET_MESSAGE_INTERVAL, parameters,
TIMESYNC, and the CLI's one-line errors."""

from __future__ import annotations

import subprocess
import sys

import pytest
from pymavlink.dialects.v20 import common as M

from sim.mavlink_io import RawClient
from sim.params import load_params
from sim.streams import mode_from_px4, px4_custom_mode
from sim.vehicle import VehicleOptions, pack_int_param, start_vehicle, unpack_int_param


@pytest.fixture
def vehicle_client():
    opts = VehicleOptions.ephemeral()
    with start_vehicle(opts) as ep, RawClient(ep.offboard_port) as c:
        assert c.wait_for("HEARTBEAT", 5.0) is not None
        yield ep, c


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


def test_cli_port_in_use_names_the_port():
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        r = _cli("--local-port-offboard", str(port), "--no-gcs")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"127.0.0.1:{port}" in r.stderr and "in use" in r.stderr
