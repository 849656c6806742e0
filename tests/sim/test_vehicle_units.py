"""Unit tests of the vehicle's pieces: parameter store and its YAML, PX4 INT32 encoding,
stream scheduling (SET_MESSAGE_INTERVAL semantics), message builders, link parsing."""

from __future__ import annotations

import math
import random
import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from offboard.airframe import load_airframe
from offboard.config import ConfigError
from sim import streams
from sim.mavlink_io import Link
from sim.params import ParamError, load_params


def test_default_params_have_the_px4_names_and_the_airframe_hover():
    af = load_airframe("paper_hw")
    p = load_params(hover_thrust=af.hover_thrust)
    for name in ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "MIS_TAKEOFF_ALT", "MPC_THR_HOVER",
                 "MPC_LAND_SPEED", "COM_DISARM_LAND"):
        assert name in p.values
    assert p.get("MPC_THR_HOVER") == pytest.approx(af.hover_thrust)
    assert p.specs["COM_OBL_RC_ACT"].mav_type == M.MAV_PARAM_TYPE_INT32
    assert p.specs["COM_OF_LOSS_T"].mav_type == M.MAV_PARAM_TYPE_REAL32
    assert all(len(n) <= 16 for n in p.names)


def test_param_set_validates_and_int_params_travel_bytewise():
    p = load_params()
    assert p.set("COM_OF_LOSS_T", 3.0) == 3.0
    with pytest.raises(ParamError):
        p.set("COM_OF_LOSS_T", 1e6)
    with pytest.raises(ParamError):
        p.set("COM_OF_LOSS_T", math.nan)
    with pytest.raises(ParamError):
        p.set("NOPE", 1.0)
    assert p.set("COM_OBL_RC_ACT", 4.6) == 5.0  # ints are rounded
    wire = p.encode("COM_OBL_RC_ACT")
    assert wire != 5.0  # bytewise: the float field carries the int's 4 bytes
    assert p.decode("COM_OBL_RC_ACT", wire, M.MAV_PARAM_TYPE_INT32) == 5.0
    assert p.decode("COM_OF_LOSS_T", 2.5, M.MAV_PARAM_TYPE_REAL32) == 2.5


def test_params_yaml_forms_and_errors(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("COM_OF_LOSS_T: 0.5\nMY_PARAM: {default: 3, type: int, min: 0, max: 9}\n")
    p = load_params(f)
    assert p.get("COM_OF_LOSS_T") == 0.5 and p.get("MY_PARAM") == 3.0
    assert p.specs["MY_PARAM"].kind == "int"
    f.write_text("params:\n  MY_PARAM: {default: 3, typo: 1}\n")
    with pytest.raises(ConfigError, match=r"p\.yaml: MY_PARAM\.typo: unknown key"):
        load_params(f)
    f.write_text("bad_name: 1\n")
    with pytest.raises(ConfigError, match="bad_name"):
        load_params(f)
    f.write_text("MY_PARAM: {default: abc}\n")
    with pytest.raises(ConfigError, match=r"MY_PARAM\.default: expected a number"):
        load_params(f)


def test_stream_table_rates_follow_set_message_interval():
    table = streams.StreamTable("offboard", 0.004)
    att = M.MAVLINK_MSG_ID_ATTITUDE
    assert table.set_interval_us(att, 4000, 0.0)

    def count(mid, t0, seconds):
        n = 0
        for k in range(int(round(seconds / 0.004))):
            n += mid in table.due(round(t0 + 0.004 * (k + 1), 9))
        return n

    assert count(att, 0.0, 1.0) == 250
    assert table.set_interval_us(att, 100, 1.0)  # 10 kHz asked: one per step at most
    assert table.interval_us(att) == 4000
    assert table.set_interval_us(att, 20000, 1.0)  # 50 Hz
    assert count(att, 1.0, 1.0) in (50, 51)  # the first one goes out at once
    assert table.set_interval_us(att, -1, 2.0)
    assert count(att, 2.0, 0.5) == 0 and table.interval_us(att) == -1
    assert table.set_interval_us(att, 0, 2.5)  # default again
    assert table.interval_us(att) == int(1e6 / streams.DEFAULT_RATES["offboard"]["ATTITUDE"])
    assert not table.set_interval_us(M.MAVLINK_MSG_ID_VFR_HUD, 1000, 0.0)
    assert not table.set_interval_us(att, math.nan, 0.0)


def test_stream_schedule_does_not_depend_on_the_step_the_interval_was_set_at():
    # a lockstep vehicle paces itself on the wall clock until the client streams setpoints,
    # so the step a SET_MESSAGE_INTERVAL lands on is arrival timing: set at an even or an odd
    # step, the 125 Hz position must go out on the same steps afterwards (the schedule counted
    # from the arrival sent it on odd steps in one run and even ones in the next)
    lpn = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
    sent = []
    for k0 in (250, 251):
        table = streams.StreamTable("offboard", 0.004)
        assert table.set_interval_us(lpn, 4000, round(0.004 * k0, 9))
        sent.append([k for k in range(k0 + 1, 300)
                     if lpn in table.due(round(0.004 * k, 9))])
    assert sent[0][0] == 251 and sent[1][0] == 252  # the first one at once
    assert sent[0][1:] == sent[1] == list(range(252, 300, 2))


def _snapshot(t=1.234):
    return streams.Snapshot(
        t=t, position=np.array([1.0, -2.0, -3.0]), velocity=np.array([0.5, 0.1, -0.2]),
        quaternion=np.array([1.0, 0, 0, 0]), euler=np.array([0.1, -0.05, 1.0]),
        body_rates=np.array([0.01, 0.02, 0.03]), accel=np.array([0.0, 0.0, -9.81]),
        armed=True, mode="OFFBOARD", landed_state=M.MAV_LANDED_STATE_IN_AIR,
        system_status=M.MAV_STATE_ACTIVE)


def test_every_builder_packs_and_carries_sim_time_and_values():
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = M.MAVLink(None)
    s = _snapshot()
    for mid, build in streams.BUILDERS.items():
        buf = build(s).pack(mav)
        (msg,) = parser.parse_buffer(buf)
        assert msg.get_msgId() == mid
        if hasattr(msg, "time_boot_ms"):
            assert msg.time_boot_ms == 1234
        if hasattr(msg, "time_usec") and msg.get_type() != "HOME_POSITION":
            assert msg.time_usec == 1234000
    att = parser.parse_buffer(streams.b_attitude(s).pack(mav))[0]
    assert (att.roll, att.yaw) == pytest.approx((0.1, 1.0))
    lp = parser.parse_buffer(streams.b_local_position_ned(s).pack(mav))[0]
    assert (lp.x, lp.y, lp.z, lp.vz) == pytest.approx((1.0, -2.0, -3.0, -0.2))
    gp = parser.parse_buffer(streams.b_global_position_int(s).pack(mav))[0]
    assert gp.relative_alt == 3000 and gp.lat > streams.HOME_LAT * 1e7
    hb = parser.parse_buffer(streams.b_heartbeat(s).pack(mav))[0]
    assert hb.custom_mode == 6 << 16 and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED


def _malformed(n: int, seed: int = 5) -> list[bytes]:
    """n datagrams no MAVLink parser may accept: random bytes, truncated packets, packets with
    flipped bits, a valid header followed by random bytes (test_vehicle_robustness's kinds)."""
    rng = random.Random(seed)
    mav = M.MAVLink(None, srcSystem=9, srcComponent=1)
    good = M.MAVLink_set_attitude_target_message(0, 1, 1, 128, [1, 0, 0, 0], 0.1, 0, 0,
                                                  0.5).pack(mav)
    out: list[bytes] = []
    while len(out) < n:
        k = len(out) % 4
        if k == 0:
            out.append(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 600))))
        elif k == 1:
            out.append(good[:rng.randrange(1, len(good))])
        elif k == 2:
            b = bytearray(good)
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            out.append(bytes(b))
        else:
            out.append(good[:3] + bytes(rng.randrange(256) for _ in range(rng.randrange(300))))
    return out


def test_link_rejects_malformed_datagrams_cheaply():
    """Issue 20: garbage costs less than a real message (PX4's C parser rejects it for free).
    Measured in one run, best of 3 (sim/mavlink_io.py frames_of): malformed 3.0-4.2 us against
    13 us for a valid SET_ATTITUDE_TARGET (0.23-0.32x); pymavlink's per-byte parser took
    17-25 us for the same garbage (1.33-1.47x), a third of a core at 2,000 datagrams/s."""
    link = Link("t", "127.0.0.1", 0, None, sysid=1)
    try:
        bad = _malformed(2000)
        mav = M.MAVLink(None, srcSystem=9, srcComponent=1)
        sp = M.MAVLink_set_attitude_target_message(0, 1, 1, 128, [1, 0, 0, 0], 0.1, 0, 0,
                                                   0.5).pack(mav)
        t_bad = t_good = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            assert not any(link._parse(d) for d in bad)
            t_bad = min(t_bad, (time.perf_counter() - t0) / len(bad))
            t0 = time.perf_counter()
            for _ in range(len(bad)):
                link._parse(sp)
            t_good = min(t_good, (time.perf_counter() - t0) / len(bad))
        # bound: 0.6x, about twice the 0.23-0.32 measured and half of the old parser's 1.33
        assert t_bad <= 0.6 * t_good, (f"malformed {t_bad * 1e6:.1f} us vs valid "
                                       f"{t_good * 1e6:.1f} us per datagram")
    finally:
        link.close()


def test_garbage_with_an_unknown_message_id_is_not_a_message_nor_a_partner():
    """pymavlink hands back a frame with an unknown id as UNKNOWN_<id> without checking its CRC
    (it has no CRC_EXTRA for it); the MAVLink C library in PX4 checks the CRC anyway, so random
    bytes never pass. Such garbage must not become the link's partner (where telemetry goes)."""
    link = Link("t", "127.0.0.1", 0, None, sysid=1)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        junk = bytes([0xFD, 4, 0, 0, 0, 7, 1, 0xEF, 0xCD, 0xAB, 1, 2, 3, 4, 0x55, 0xAA])
        assert link._parse(junk) == [] and link.stats.rx_bad == 1
        tx.sendto(junk, ("127.0.0.1", link.local_port))
        deadline = time.monotonic() + 1.0
        while link.stats.rx_datagrams == 0 and time.monotonic() < deadline:
            assert link.receive() == []
            time.sleep(0.01)
        assert link.stats.rx_datagrams == 1 and link.peer is None and link.stats.rx_messages == 0
    finally:
        tx.close()
        link.close()


def test_link_counts_garbage_truncated_crc_bad_and_foreign_packets():
    link = Link("t", "127.0.0.1", 0, None, sysid=1)
    try:
        mav = M.MAVLink(None, srcSystem=9, srcComponent=1)
        good = M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
        other = M.MAVLink_command_long_message(5, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
        bad_crc = bytearray(good)
        bad_crc[-1] ^= 0xFF
        assert len(link._parse(good)) == 1
        assert link._parse(good[:10]) == [] and link.stats.rx_bad == 1
        assert link._parse(bytes(bad_crc)) == [] and link.stats.rx_bad == 2
        assert link._parse(b"hello world") == [] and link.stats.rx_bad == 3
        assert link._parse(other) == [] and link.stats.rx_other_system == 1
        # a garbage prefix before a good packet still yields the packet
        assert len(link._parse(b"\x00\x01junk" + good)) == 1
        # a truncated packet does not swallow the next datagram
        assert link._parse(good[:15]) == []
        assert len(link._parse(good)) == 1
    finally:
        link.close()


def test_vehicle_options_wind_seed_and_validation():
    from sim.vehicle import Vehicle, VehicleOptions

    v = Vehicle(VehicleOptions.ephemeral(wind=5.0, seed=9))
    try:
        assert v.env.wind.mean_speed == 5.0 and v.env.wind.gusts and v.env.wind.seed == 9
        assert v.env.ground_contact  # the vehicle always stands on the ground
    finally:
        v.close()
    for bad in ({"speed": 0.0}, {"instance": -1}, {"port_offboard": 0}, {"step": 1.0}):
        with pytest.raises(ValueError):
            VehicleOptions(**bad).validate()


def test_jitter_floor_reports_the_app_target_figures(capsys):
    from tools import jitter

    t0 = time.perf_counter()
    p = jitter.paced(0.1)
    # paced, never ahead: 25 deadlines 4 ms apart take at least 0.1 s of wall time
    assert p["cycles"] == 25 and time.perf_counter() - t0 >= 0.1
    # (p50 and p99 are rounded to 0.001 ms, the max to 0.01 ms)
    assert p["period_err_p50_ms"] <= p["period_err_p99_ms"] <= p["period_err_max_ms"] + 0.005
    # a count implies its maximum (>=: the maxima are rounded), a period over 8 ms is also one
    # whose error is over 0.5 ms
    assert p["periods_over_8ms"] == 0 or p["period_err_max_ms"] >= 4.0, p
    assert p["late_over_1ms"] == 0 or p["late_max_ms"] >= 1.0, p
    assert p["periods_over_8ms"] <= p["period_err_over_0_5ms"], p
    # one 10.2 ms stall at cycle 10, caught up at once as the loop does (wake-ups 6.2 and 2.2 ms
    # late): one 14.2 ms period, two of 0 and one of 1.8 ms; three late wake-ups
    late = np.zeros(25)
    late[10:13] = (0.0102, 0.0062, 0.0022)
    f = jitter.figures(late)
    assert (f["periods_over_8ms"], f["late_over_1ms"], f["period_err_over_0_5ms"]) == (1, 3, 4), f
    assert f["period_err_max_ms"] == 10.2 and f["late_max_ms"] == 10.2, f
    s = jitter.stalls(0.05)
    # every gap counted is > 1 ms and inside the 50 ms window
    for kind in ("cpu_charged", "descheduled"):
        assert s[f"{kind}_ms"] <= 50.0 + s[f"{kind}_max_ms"]
        assert s[f"{kind}_ms"] >= 1.0 * s[f"{kind}_gaps"]
    assert jitter.main(["0.05"]) == 0
    assert "no-work 250 Hz loop" in capsys.readouterr().out
