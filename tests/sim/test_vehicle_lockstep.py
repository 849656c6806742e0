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


def _fly(seed: int, steps: int = 900, config: str = "windy") -> tuple[np.ndarray, dict, float]:
    """Arm in OFFBOARD from the ground and climb to 1 m on a P loop over body-rate + thrust
    setpoints, one setpoint per LOCAL_POSITION_NED sample. Returns rows (t, x, y, z, roll,
    pitch), the vehicle stats and the wall time of the flight."""
    opts = VehicleOptions.ephemeral(lockstep=True, sim_config=config, seed=seed,
                                    lockstep_timeout=0.5)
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
                assert c.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == 0
                assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
                armed = True
            # altitude P-D loop on thrust, attitude P loop on body rates (level, heading 0)
            thrust = hover + 0.08 * (pos.z + 1.0) + 0.06 * pos.vz
            thrust = min(max(thrust, 0.0), 1.0) if armed else 0.0
            rates = [-4.0 * att[0], -4.0 * att[1], 0.0]
            c.send(M.MAVLink_set_attitude_target_message(
                last_t, 1, 1, RATES_ONLY, [1, 0, 0, 0], *rates, thrust))
            if armed:
                rows.append((t, pos.x, pos.y, pos.z, att[0], att[1]))
        wall = time.perf_counter() - wall0
        stats = v.stats()
    return np.array(rows), stats, wall


def test_lockstep_is_deterministic_and_seeded():
    # same seed, same flight: to 1e-5 m / rad (about one run in three differs in the last
    # digits late in the flight, by 1e-7 relative; a different seed differs by centimetres).
    # The claim holds while this client answers every step: if it stalls > 0.5 s wall (a
    # starved CI host; seen once, the pair then 1e-3 m apart late in the flight) the vehicle
    # steps on without it, by design (sim/vehicle.py _wait_lockstep). So a pair that differs
    # is flown again, three pairs at most; a vehicle that is not deterministic fails all three.
    for _ in range(3):
        a, sa, wall_a = _fly(seed=3)
        b, sb, _ = _fly(seed=3)
        n = min(len(a), len(b))
        assert n > 800
        if np.allclose(a[:n], b[:n], rtol=0.0, atol=1e-5):
            break
    else:
        raise AssertionError("same seed, different flight (three pairs)")
    c, _, _ = _fly(seed=4)
    # one sample per 4 ms step, no gaps: lockstep never skipped a step
    assert np.allclose(np.diff(a[:n, 0]), 0.004, atol=1e-6)
    assert a[-1, 3] < -0.5, f"did not climb: z = {a[-1, 3]:.2f}"
    assert not np.allclose(a[:n, 1:3], c[:n, 1:3]), "a different seed gave the same wind"
    assert sa["lockstep_fresh"] > 800 and sa["lockstep_timeouts"] <= 2
    # the plant never waited for the wall clock while the client streamed
    sim = a[-1, 0] - a[0, 0]
    print(f"lockstep: {sim:.2f} s sim in {wall_a:.2f} s wall ({sim / wall_a:.2f}x)")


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
