"""Robustness: a fuzzer sends thousands of random, truncated, CRC-broken, foreign and absurd
packets while a client reads 250 Hz telemetry, and the rate holds; NaN setpoints are refused
and counted; a client that vanishes mid-offboard triggers the PX4-like failsafe (hold, then
land) with a STATUSTEXT; instances and the GCS link; SIGTERM exits 0 with a summary."""

from __future__ import annotations

import json
import math
import random
import socket
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as M

from sim.mavlink_io import RawClient
from sim.streams import px4_custom_mode
from sim.vehicle import VehicleOptions, spawn_vehicle, start_vehicle

RATES_ONLY = 128


def _valid_packets(mav: M.MAVLink, rng: random.Random) -> list[bytes]:
    """Well-formed packets with hostile contents (NaN, inf, absurd, other systems, random
    commands except the stream-rate ones, which a fuzzer may legitimately change)."""
    nan, inf = float("nan"), float("inf")
    cmds = [c for c in (400, 176, 22, 21, 31337, 0, 65535, 183, 20) if c not in (511, 512)]
    msgs = [
        M.MAVLink_set_attitude_target_message(0, 1, 1, RATES_ONLY, [1, 0, 0, 0], nan, 0, 0,
                                              0.5),
        M.MAVLink_set_attitude_target_message(0, 1, 1, RATES_ONLY, [1, 0, 0, 0], 1e9, 0, 0,
                                              inf),
        M.MAVLink_set_attitude_target_message(0, 1, 1, 0, [nan, 0, 0, 0], 0, 0, 0, 0.5),
        M.MAVLink_set_actuator_control_target_message(0, 0, 1, 1, [nan, 0, 0, 7e7, 0, 0, 0,
                                                                   0]),
        M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0, inf, 0, -1e12, 0, 0, 0,
                                                         0, 0, 0, nan, 0),
        M.MAVLink_command_long_message(1, 1, rng.choice(cmds), 0,
                                       *[rng.choice([nan, inf, -1e30, 0.0, 1.0]) for _ in
                                         range(7)]),
        M.MAVLink_command_long_message(7, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),  # other system
        M.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", nan, 9),
        M.MAVLink_param_set_message(1, 1, bytes(rng.randrange(1, 255) for _ in range(16)),
                                    1.0, 9),
        M.MAVLink_param_request_read_message(1, 1, b"", rng.randrange(-5, 5000)),
        M.MAVLink_timesync_message(0, rng.randrange(1 << 62)),
        M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3),
    ]
    return [m.pack(mav) for m in msgs]


def _mutate(pkt: bytes, rng: random.Random) -> bytes:
    b = bytearray(pkt)
    kind = rng.randrange(4)
    if kind == 0:  # truncated
        return bytes(b[: rng.randrange(1, len(b))])
    if kind == 1:  # flipped bits (CRC or header broken)
        for _ in range(rng.randrange(1, 4)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == 2:  # two packets glued, second one cut
        return bytes(b) + bytes(b[: len(b) // 2])
    return bytes(b[:3]) + bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300)))


def _fuzz_pool(n: int, seed: int = 1) -> list[bytes]:
    """n hostile datagrams, made up front so the fuzzer thread costs little CPU while the
    telemetry is being timed."""
    rng = random.Random(seed)
    mav = M.MAVLink(None, srcSystem=66, srcComponent=1)
    pool = []
    while len(pool) < n:
        valid = _valid_packets(mav, rng)
        for _ in range(20):
            r = rng.random()
            if r < 0.3:
                pool.append(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 600))))
            elif r < 0.7:
                pool.append(_mutate(rng.choice(valid), rng))
            else:
                pool.append(rng.choice(valid))
    return pool


FUZZ_HZ = 2000.0  # hostile datagrams per wall second (issue 20's load, PX4 measured under it)


def _fuzz(port: int, seconds: float, pool: list[bytes], counter: list[int]) -> None:
    """Send pool's datagrams at FUZZ_HZ (batches of 8, paced on the wall clock) for seconds."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.monotonic()
    i = 0
    try:
        while time.monotonic() - t0 < seconds:
            for _ in range(8):
                sock.sendto(pool[i % len(pool)], ("127.0.0.1", port))
                i += 1
            counter[0] = i
            pause = t0 + i / FUZZ_HZ - time.monotonic()
            if pause > 0:
                time.sleep(pause)
    finally:
        sock.close()


@pytest.mark.slow
def test_fuzz_does_not_crash_or_slow_the_telemetry():
    # made before connecting: a client silent for > 2 s may lose the link to another sender
    pool = _fuzz_pool(4000)
    with spawn_vehicle(["--json"]) as ep:
        with RawClient(ep.offboard_port) as c:
            assert c.wait_for("HEARTBEAT", 10.0) is not None
            c.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))  # become the partner
            ack = c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 4000)
            assert ack.result == M.MAV_RESULT_ACCEPTED
            c.recv(0.5)
            # quiet and fuzzed windows interleaved in one run, so machine load hits both alike
            sent = [0]
            # per kind of window: ATTITUDE received, wall s and vehicle-clock s spanned
            got = {"quiet": 0, "fuzzed": 0}
            win = {"quiet": 0.0, "fuzzed": 0.0}
            span = {"quiet": 0.0, "fuzzed": 0.0}
            times = []
            walls = []
            last_hb = time.monotonic()
            for _round in range(3):
                for kind in ("quiet", "fuzzed"):
                    fz = None
                    if kind == "fuzzed":
                        n0 = [0]
                        fz = threading.Thread(target=_fuzz,
                                              args=(ep.local_offboard_port, 1.0, pool, n0))
                        fz.start()
                    w0 = time.perf_counter()
                    boots = []
                    t_end = time.monotonic() + 1.0
                    while time.monotonic() < t_end:
                        for m in c.recv(0.05):
                            if m.get_type() == "ATTITUDE":
                                now = time.perf_counter()
                                times.append(m.time_boot_ms)
                                walls.append(now)
                                boots.append(m.time_boot_ms)
                        if time.monotonic() - last_hb > 0.5:
                            c.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
                            last_hb = time.monotonic()
                        c.pending.clear()
                    win[kind] += time.perf_counter() - w0
                    got[kind] += len(boots) - 1
                    span[kind] += (boots[-1] - boots[0]) * 1e-3
                    if fz is not None:
                        fz.join()
                        sent[0] += n0[0]
            for _try in range(3):  # a GCS retransmits an unanswered COMMAND_LONG (MAVLink
                # command protocol): a loaded machine may still be draining the fuzz backlog
                ok = c.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
                if ok is not None:
                    break
            assert ok is not None and ok.result == M.MAV_RESULT_ACCEPTED  # still answering
        ep.process.terminate()
        out, err = ep.process.communicate(timeout=20)
    assert ep.process.returncode == 0, err[-2000:]
    assert sent[0] > 0.8 * FUZZ_HZ * 3  # three 1 s fuzzed windows at FUZZ_HZ
    # rates per second of the vehicle's clock (its time_boot_ms), the clock it keeps its
    # streams in: a starved vehicle is not faster in it, a wall-clock count would blur the two
    rate_quiet = got["quiet"] / span["quiet"]
    rate_fuzzed = got["fuzzed"] / span["fuzzed"]
    # bound: fuzzed vs quiet windows of this same run, 2,000 datagrams/s, ATTITUDE asked 250 Hz.
    # PX4 SITL under the same pool, in its clock (2 s windows): 182-192 Hz fuzzed vs 185-189
    # quiet, 0.97-1.02. The bundled vehicle, this test (2026-12-20, load 3-4, also with the
    # whole test on one core): 0.91-0.99, with pymavlink's per-byte parser before the framing
    # check 0.93-0.99 (its cost then went into CPU a host may lack, test_vehicle_units
    # test_link_rejects_malformed_datagrams_cheaply); was 0.4, in wall time
    assert rate_fuzzed >= 0.85 * rate_quiet, (
        f"ATTITUDE {rate_fuzzed:.1f} Hz fuzzed vs {rate_quiet:.1f} Hz quiet (vehicle clock; "
        f"wall {got['fuzzed'] / win['fuzzed']:.1f} vs {got['quiet'] / win['quiet']:.1f})")
    # bound: never faster than asked (sim/streams.py due(): no bursts), in the vehicle's clock
    whole = (times[-1] - times[0]) * 1e-3
    assert (len(times) - 1) / whole <= 250.0 * 1.01, f"{len(times)} ATTITUDE in {whole:.2f} s"
    # bound: the stream kept flowing; a gap longer than PX4's COM_OF_LOSS_T (1 s) would make
    # a real offboard client fail over (load costs a few ms per gap, not a second)
    gap = max(b - a for a, b in zip(walls, walls[1:], strict=False))
    assert gap < 1.0, f"ATTITUDE stopped for {gap:.2f} s"
    assert all(a < b for a, b in zip(times, times[1:], strict=False))  # in order, no dups
    stats = json.loads(out.strip().splitlines()[-1])
    link = stats["links"]["offboard"]
    assert link["rx_bad"] > 100 and link["rx_other_system"] > 10
    assert link["peer_changes"] == 0  # the fuzzer never stole the telemetry stream
    # bound: the receive path keeps up. A poll that hits its 2 ms parsing budget leaves the
    # rest queued (the telemetry holds, setpoints and commands wait): measured 3 with the
    # framing check, 35 with pymavlink's per-byte parser, 1,235 with a rejection costing
    # 0.4 ms, over three fuzzed seconds; a preempted poll can hit it too on a busy host
    assert link["rx_deferred"] < 150, link
    assert stats["counters"]["setpoints_rejected"] > 100
    assert "Vehicle 1" in err and "ignored" in err  # the exit summary
    print(f"fuzz: {sent[0]} packets, ATTITUDE {rate_fuzzed:.1f} Hz fuzzed / {rate_quiet:.1f} Hz "
          f"quiet (vehicle clock), ratio {rate_fuzzed / rate_quiet:.3f} (wall "
          f"{got['fuzzed'] / win['fuzzed'] / (got['quiet'] / win['quiet']):.3f}), max gap "
          f"{gap * 1e3:.0f} ms, link {link}")


def test_nan_setpoints_are_refused_and_counted():
    with start_vehicle(VehicleOptions.ephemeral()) as ep, RawClient(ep.offboard_port) as c:
        c.wait_for("HEARTBEAT", 5.0)
        v = ep.vehicle
        nan = float("nan")
        c.send(M.MAVLink_set_attitude_target_message(0, 1, 1, RATES_ONLY, [1, 0, 0, 0], nan, 0,
                                                     0, 0.5))
        c.send(M.MAVLink_set_actuator_control_target_message(0, 0, 1, 1, [0, 0, 0, nan] +
                                                             [0] * 4))
        deadline = time.monotonic() + 2.0
        while v.counters["setpoints_rejected"] < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert v.counters["setpoints_rejected"] == 2
        assert v.autopilot.stats["setpoints"] == 0


@pytest.mark.slow
def test_client_lost_mid_offboard_triggers_hold_then_land():
    with start_vehicle(VehicleOptions.ephemeral()) as ep, RawClient(ep.offboard_port) as c:
        c.wait_for("HEARTBEAT", 5.0)
        v = ep.vehicle
        # shorten PX4's hold before the failsafe action (COM_FAIL_ACT_T) to keep the test quick
        c.send(M.MAVLink_param_set_message(1, 1, b"COM_FAIL_ACT_T", 1.0, 9))
        assert c.wait_for("PARAM_VALUE", 2.0, lambda m: m.param_id == "COM_FAIL_ACT_T")
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7).result == 0
        assert c.wait_for("HEARTBEAT", 15.0,
                          lambda m: m.custom_mode == px4_custom_mode("AUTO.LOITER"))
        hover = v.airframe.hover_thrust
        end = time.monotonic() + 1.5
        while time.monotonic() < end:  # proof of life, then OFFBOARD
            c.send(M.MAVLink_set_attitude_target_message(0, 1, 1, RATES_ONLY, [1, 0, 0, 0], 0,
                                                         0, 0, hover))
            time.sleep(0.02)
        assert c.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == 0
        t_lost = time.monotonic()  # the client "disappears": no more setpoints
        # the vehicle says why before the HEARTBEAT that shows the new mode (as PX4 sends a
        # failsafe's text): wait for the text first, the HEARTBEAT after it is still pending
        said = c.wait_for("STATUSTEXT", 5.0, lambda m: "offboard" in m.text.lower()
                          or "failsafe" in m.text.lower())
        assert said is not None, "no failsafe text"
        hb = c.wait_for("HEARTBEAT", 5.0,
                        lambda m: m.custom_mode != px4_custom_mode("OFFBOARD"))
        assert hb is not None and time.monotonic() - t_lost < 3.0
        assert hb.system_status == M.MAV_STATE_CRITICAL  # failsafe active
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        z_lost = v.plant.position[2]
        land = c.wait_for("HEARTBEAT", 10.0,
                          lambda m: m.custom_mode == px4_custom_mode("AUTO.LAND"))
        assert land is not None, "failsafe never landed"
        assert "offboard" in said.text.lower() or "failsafe" in said.text.lower(), said.text
        assert abs(v.plant.position[2] - z_lost) < 1.0  # it held, it did not fly away


def test_instance_and_gcs_link():
    opts = VehicleOptions.ephemeral(instance=2, gcs=True)
    with start_vehicle(opts) as ep, RawClient(ep.offboard_port) as c, \
            RawClient(ep.gcs_port) as g:
        hb = c.wait_for("HEARTBEAT", 5.0)
        assert hb.get_srcSystem() == 3 == ep.system_id
        hb = g.wait_for("HEARTBEAT", 5.0)
        assert hb is not None and hb.get_srcSystem() == 3
        assert g.wait_for("ATTITUDE", 2.0) is not None
        # the GCS link has its own rates: commands on one link do not change the other
        assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=1, timeout=0.5) is None
        ack = g.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1, target=3)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        g.recv(0.3)
        g.pending.clear()
        c.pending.clear()
        end = time.monotonic() + 0.6
        while time.monotonic() < end:
            g.recv(0.05)
            c.recv(0.05)
        assert not any(m.get_type() == "ATTITUDE" for m in g.pending)
        assert any(m.get_type() == "ATTITUDE" for m in c.pending)
