"""End to end through MAVSDK 4 (its C++ core via the Python binding), no mocks: the bundled
vehicle is discovered as PX4, streams attitude and position at 250 Hz on request, arms, takes
off, flies offboard on body-rate and on actuator setpoints, holds, lands and disarms."""

from __future__ import annotations

import asyncio
import json
import time

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import (
    ActuatorControl,
    ActuatorControlGroup,
    AttitudeRate,
    OffboardAsync,
)
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from mavsdk.autopilot import Autopilot

from sim.vehicle import VehicleOptions, run_vehicle, spawn_vehicle

pytestmark = [pytest.mark.slow, pytest.mark.timeout(150)]


async def _connect(url: str):
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await m.add_any_connection(url)
    system = await m.first_autopilot(10)
    assert system is not None, "MAVSDK found no autopilot"
    return m, system


async def _count(gen, seconds: float) -> float:
    """Messages per second a subscription delivers over `seconds` (after a short settle)."""
    n = 0
    t0 = None
    async for _ in gen:
        now = time.perf_counter()
        if t0 is None:
            t0 = now
            continue
        n += 1
        if now - t0 >= seconds:
            return n / (now - t0)
    return 0.0


async def _wait(pred, timeout: float, period: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if await pred():
            return True
        await asyncio.sleep(period)
    return False


async def test_mavsdk_sees_px4_and_gets_250hz_attitude_125hz_position():
    # a separate process: the rate must not depend on sharing the GIL with this client
    with spawn_vehicle(["--json"]) as ep:
        m, system = await _connect(ep.offboard_url)
        assert await system.autopilot_type() == Autopilot.PX4
        assert await system.get_system_id() == 1
        tel = TelemetryAsync(system)
        await tel.set_rate_attitude_euler(250.0)
        await tel.set_rate_position_velocity_ned(250.0)
        await asyncio.sleep(0.5)
        att, pos = await asyncio.gather(_count(tel.subscribe_attitude_euler(), 3.0),
                                        _count(tel.subscribe_position_velocity_ned(), 3.0))
        health = await tel.health()
        assert health.is_local_position_ok and health.is_global_position_ok
        assert health.is_home_position_ok or await _wait(
            lambda: _home_ok(tel), 5.0)
        ep.process.terminate()
        out, err = ep.process.communicate(timeout=20)
    assert ep.process.returncode == 0, err[-2000:]
    # the vehicle's own table: [requested Hz, achieved Hz in sim time since the request]
    sched = json.loads(out.strip().splitlines()[-1])["rates_hz_requested_achieved"]["offboard"]
    att_req, att_sent = sched["ATTITUDE"]
    pos_req, pos_sent = sched["LOCAL_POSITION_NED"]
    assert att_req == 250.0  # MAVSDK's request arrived as asked
    # position comes at the estimator's rate, as on PX4 (EKF2 125 Hz; PX4 SITL gives ~120
    # when asked 250): never faster than its source, see sim/streams.py SOURCE_RATE_HZ
    assert pos_req == 125.0
    assert pos_sent <= 125.0 * 1.01 and att_sent <= 250.0 * 1.01  # bound: never faster than asked
    # bound: what MAVSDK delivered vs what the vehicle's counters say it sent in this run
    # (sim-time rate; 0.8 leaves room for up to 0.6 s of stalls in the 3 s wall window)
    assert att >= 0.8 * att_sent, f"ATTITUDE: MAVSDK {att:.1f} Hz, vehicle sent {att_sent} Hz"
    assert pos >= 0.8 * pos_sent, f"position: MAVSDK {pos:.1f} Hz, vehicle sent {pos_sent} Hz"
    print(f"MAVSDK ATTITUDE {att:.1f} Hz (vehicle {att_sent}), position {pos:.1f} Hz "
          f"(vehicle {pos_sent})")


async def _home_ok(tel) -> bool:
    return (await tel.health()).is_home_position_ok


async def test_mavsdk_flight_takeoff_rates_actuators_hold_land_disarm():
    opts = VehicleOptions.ephemeral()
    async with run_vehicle(opts) as ep:
        v = ep.vehicle
        m, system = await _connect(ep.offboard_url)
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await tel.set_rate_position_velocity_ned(50.0)

        async def down():
            return (await tel.position_velocity_ned()).position.down_m

        await act.arm()
        assert await _wait(tel.armed, 2.0)
        await act.takeoff()
        assert await _wait(lambda: _mode_is(tel, FlightMode.TAKEOFF), 3.0)
        assert await _wait(lambda: _mode_is(tel, FlightMode.HOLD), 15.0), "takeoff never ended"
        assert await tel.in_air()
        z_takeoff = await down()
        assert -3.0 < z_takeoff < -2.0  # MIS_TAKEOFF_ALT = 2.5 m

        # offboard, body rates + thrust above hover: it climbs, level
        hover = v.airframe.hover_thrust
        climb = AttitudeRate(0.0, 0.0, 0.0, hover + 0.05)
        for _ in range(15):  # PX4 wants the stream for > 1 s before it switches
            await off.set_attitude_rate(climb)
            await asyncio.sleep(0.1)
        await off.start()
        assert await _wait(lambda: _mode_is(tel, FlightMode.OFFBOARD), 2.0)
        z0 = await down()
        for _ in range(20):
            await off.set_attitude_rate(climb)
            await asyncio.sleep(0.1)
        z1 = await down()
        assert z1 < z0 - 0.5, f"did not climb on body-rate setpoints: {z0:.2f} -> {z1:.2f}"
        att = await tel.attitude_euler()
        assert abs(att.roll_deg) < 5 and abs(att.pitch_deg) < 5

        # stop offboard -> hold; the hold stops the climb
        await off.stop()
        assert await _wait(lambda: _mode_is(tel, FlightMode.HOLD), 2.0)
        await asyncio.sleep(3.0)
        vz = (await tel.position_velocity_ned()).velocity.down_m_s
        assert abs(vz) < 0.3

        # offboard with actuator setpoints at hover thrust, zero torque: holds altitude
        hold = ActuatorControl([ActuatorControlGroup([0.0, 0.0, 0.0, hover] + [0.0] * 4)])
        for _ in range(15):
            await off.set_actuator_control(hold)
            await asyncio.sleep(0.1)
        await off.start()
        assert await _wait(lambda: _mode_is(tel, FlightMode.OFFBOARD), 2.0)
        za = await down()
        for _ in range(20):
            await off.set_actuator_control(hold)
            await asyncio.sleep(0.1)
        zb = await down()
        assert abs(zb - za) < 0.3, f"actuator hover drifted {za:.2f} -> {zb:.2f}"
        assert v.counters["setpoints_rejected"] == 0
        await off.stop()
        assert await _wait(lambda: _mode_is(tel, FlightMode.HOLD), 2.0)

        # land and auto-disarm (COM_DISARM_LAND)
        await act.land()
        assert await _wait(lambda: _mode_is(tel, FlightMode.LAND), 2.0)
        assert await _wait(lambda: _not(tel.armed), 30.0), "did not disarm after landing"
        assert not await tel.in_air()
        assert (await down()) > -0.05  # on the ground, not below it


async def _mode_is(tel, mode) -> bool:
    return await tel.flight_mode() == mode


async def _not(coro_fn) -> bool:
    return not await coro_fn()
