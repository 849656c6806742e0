"""--lockstep and --speed: a client that answers every telemetry step with one setpoint flies
the same trajectory twice (same seed, same wind); a different seed flies a different wind;
--speed F runs sim time F times wall time. How fast lockstep runs (sim s per wall s: the round
trip sets it, so a loaded 2-core machine changes it) is printed for information, not asserted."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from sim.mavlink_io import RawClient
from sim.vehicle import VehicleOptions, start_vehicle

pytestmark = pytest.mark.slow  # every test here flies a vehicle

RATES_ONLY = 128  # SET_ATTITUDE_TARGET type_mask: ignore the attitude quaternion
#: s wall the vehicle waits for this client's setpoint before stepping on without it: far
#: above any stall of a loaded host, so every step after the first setpoint is the client's
LOCKSTEP_TIMEOUT = 5.0


def _fly(seed: int, steps: int = 900, config: str = "windy") -> tuple[np.ndarray, dict, float]:
    """Arm in OFFBOARD from the ground and climb to 1 m on a P loop over body-rate + thrust
    setpoints, one setpoint per ATTITUDE sample (one per step). Returns rows (t, x, y, z, roll,
    pitch, age: s from the position sample to the step), the vehicle stats and the wall time
    of the flight."""
    opts = VehicleOptions.ephemeral(lockstep=True, sim_config=config, seed=seed,
                                    lockstep_timeout=LOCKSTEP_TIMEOUT)
    rows = []
    with start_vehicle(opts) as ep, RawClient(ep.offboard_port) as c:
        v = ep.vehicle
        hover = v.airframe.hover_thrust
        assert c.wait_for("HEARTBEAT", 5.0) is not None
        for mid in (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_ATTITUDE):
            assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 4000).result == 0
        att = (0.0, 0.0)
        pos = None
        fresh: list = []  # position samples not yet usable (this step's or later)
        last_t = -1
        armed = False
        wall0 = time.perf_counter()
        while len(rows) < steps:
            assert c.recv(1.0) or c.pending, "vehicle stopped sending"
            msgs = list(c.pending)  # including what c.command() saw while waiting for ACKs
            c.pending.clear()
            # one setpoint per ATTITUDE sample (one per 4 ms step; LOCAL_POSITION_NED comes at
            # the estimator's 125 Hz, as on PX4) with the newest position of an EARLIER step:
            # whether this step's position datagram is in yet is arrival timing, not sim state
            step = None
            for m in msgs:
                if m.get_type() == "ATTITUDE" and m.time_boot_ms > last_t:
                    att, step = (m.roll, m.pitch), m
                elif m.get_type() == "LOCAL_POSITION_NED":
                    fresh.append(m)
            if step is None:
                continue
            while fresh and fresh[0].time_boot_ms < step.time_boot_ms:
                pos = fresh.pop(0)
            if pos is None:
                continue
            last_t = step.time_boot_ms
            t = last_t * 1e-3
            if t >= 3.0 and not armed:  # the setpoint stream is > 1 s old by then
                # keep_older: this step's position sample can arrive after its ATTITUDE, while
                # the ACK is awaited; a wait that dropped it (RawClient's default) flew the
                # next two steps on an older sample when it did (1.9e-2 m apart at the end)
                assert c.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0, keep_older=True).result == 0
                assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, keep_older=True).result == 0
                armed = True
            # altitude P-D loop on thrust, attitude P loop on body rates (level, heading 0)
            thrust = hover + 0.08 * (pos.z + 1.0) + 0.06 * pos.vz
            thrust = min(max(thrust, 0.0), 1.0) if armed else 0.0
            rates = [-4.0 * att[0], -4.0 * att[1], 0.0]
            c.send(M.MAVLink_set_attitude_target_message(
                last_t, 1, 1, RATES_ONLY, [1, 0, 0, 0], *rates, thrust))
            if armed:
                rows.append((t, pos.x, pos.y, pos.z, att[0], att[1],
                             t - pos.time_boot_ms * 1e-3))
        wall = time.perf_counter() - wall0
        stats = v.stats()
    return np.array(rows), stats, wall


def test_lockstep_is_deterministic_and_seeded():
    # same seed, same flight, bit for bit: every step after the client's first setpoint is
    # released by the client's answer to that step (asserted below), the plant and autopilot
    # run the same float operations in the same order on the same inputs, and the noise and
    # the gusts are drawn per step from the seed; a difference in the last bit would be a
    # different input, not rounding. One pair, judged; a different seed differs by centimetres
    a, sa, wall_a = _fly(seed=3)
    b, sb, _ = _fly(seed=3)
    for s in (sa, sb):
        # the client decided every step once it streamed: no step released by the timeout (the
        # client stalled > LOCKSTEP_TIMEOUT s) or paced by the clock (it went quiet for 0.5 s)
        assert s["lockstep_timeouts"] == 0 and s["lockstep_self_paced"] == 0, s
        assert s["lockstep_fresh"] > 800, s
    for r in (a, b):
        # the client flew on the newest position of an earlier step: at 125 Hz, one or two
        # steps old; older means it lost a sample (the cause of a 1.9e-2 m same-seed pair)
        assert np.all(np.round(r[:, 6], 6) <= 0.008), np.unique(np.round(r[:, 6], 6))
    n = min(len(a), len(b))
    assert n > 800
    diff = float(np.max(np.abs(a[:n] - b[:n])))
    first = int(np.argmax(np.any(a[:n] != b[:n], axis=1)))
    assert np.array_equal(a[:n], b[:n]), \
        f"same seed, different flight: max |a - b| {diff:.2e}, first at t = {a[first, 0]:.3f} s"
    print(f"same seed: max |a - b| = {diff:.1e}")
    c, _, _ = _fly(seed=4)
    # one sample per 4 ms step, no gaps: lockstep never skipped a step
    assert np.allclose(np.diff(a[:n, 0]), 0.004, atol=1e-6)
    assert a[-1, 3] < -0.5, f"did not climb: z = {a[-1, 3]:.2f}"
    assert not np.allclose(a[:n, 1:3], c[:n, 1:3]), "a different seed gave the same wind"
    sim = a[-1, 0] - a[0, 0]
    print(f"lockstep: {sim:.2f} s sim in {wall_a:.2f} s wall ({sim / wall_a:.2f}x)")


def test_steps_the_client_did_not_decide_are_counted():
    # the determinism test's precondition, seen failing: a client that answers 100 steps
    # and goes quiet for 1 s gets steps released by the timeout (0.2 s: at 0.2, 0.4, 0.6 s),
    # then the vehicle paces itself (no setpoint for 0.5 s): both counted, none before the
    # first setpoint
    opts = VehicleOptions.ephemeral(lockstep=True, lockstep_timeout=0.2)
    with start_vehicle(opts) as ep, RawClient(ep.offboard_port) as c:
        v = ep.vehicle
        assert c.wait_for("HEARTBEAT", 5.0) is not None
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE,
                         4000).result == 0
        assert v.stats()["lockstep_self_paced"] == 0
        last = -1
        while v.timing.lockstep_fresh < 100:
            m = c.wait_for("ATTITUDE", 2.0, lambda m, last=last: m.time_boot_ms > last)
            assert m is not None
            last = m.time_boot_ms
            c.send(M.MAVLink_set_attitude_target_message(last, 1, 1, RATES_ONLY, [1, 0, 0, 0],
                                                         0.0, 0.0, 0.0, 0.0))
        assert v.stats()["lockstep_timeouts"] == v.stats()["lockstep_self_paced"] == 0
        time.sleep(1.0)
        s = v.stats()
    assert 1 <= s["lockstep_timeouts"] <= 3, s
    assert s["lockstep_self_paced"] > 20, s  # ~0.4 s of 4 ms steps


def test_speed_factor_runs_sim_time_faster_than_wall():
    opts = VehicleOptions.ephemeral(speed=2.0)
    with start_vehicle(opts) as ep, RawClient(ep.offboard_port) as c:
        c.wait_for("HEARTBEAT", 5.0)
        v = ep.vehicle
        samples = [(v.t, time.perf_counter())]
        for _ in range(20):  # 2 s in 0.1 s slices
            time.sleep(0.1)
            samples.append((v.t, time.perf_counter()))
        t1 = samples[-1][0]
        # telemetry carries sim time
        m = c.wait_for("ATTITUDE", 2.0, lambda m: m.time_boot_ms * 1e-3 > t1 - 0.1)
        assert m is not None
    factors = [(b[0] - a[0]) / (b[1] - a[1]) for a, b in zip(samples, samples[1:], strict=False)]
    # bound: the median slice, so a stall (the vehicle resyncs, sim time pauses) costs a slice,
    # not the result; a vehicle ignoring --speed gives 1.0, an unpaced one far more than 2.4
    assert math.isclose(float(np.median(factors)), 2.0, rel_tol=0.2), factors
    # bound: pacing never runs ahead of F x wall, load can only slow it (sim/vehicle.py run())
    total = (samples[-1][0] - samples[0][0]) / (samples[-1][1] - samples[0][1])
    assert total <= 2.0 * 1.05, total
