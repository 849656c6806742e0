"""A stream rate is a rate in the vehicle's clock: asked for ATTITUDE at 100 Hz on the
ground-station link, the bundled vehicle sends 100 per second of its time_boot_ms in real time
and in lockstep, as PX4 SITL does in its own clock.

Measured with one raw pymavlink client (2 s windows, 2026-12-20, /tmp helper scripts named in the
branch's report): PX4 SITL (instance 3) GCS link 99.6-99.9 Hz in its clock, 94-98 Hz wall (its
clock ran 0.94-0.97x); offboard link 99.8-100.2 / 94-98. The bundled vehicle, GCS link: real time
98.2-99.4 Hz in its clock (clock 0.995x); lockstep at speed 3 100.0 Hz in its clock and 230-235
Hz wall (clock 2.3x); lockstep at speed 1 100.0 and 84-90 wall (clock 0.84-0.90x). The 126 Hz
of issue 20 was such a wall-clock count of a lockstep vehicle running 1.26x real time, not a
scheduling fault."""

from __future__ import annotations

import time

import pytest
from pymavlink.dialects.v20 import common as M

from sim.mavlink_io import RawClient
from sim.vehicle import VehicleOptions, start_vehicle

ASKED_HZ = 100.0
WINDOW_S = 2.0  # wall s


def _count(c: RawClient, seconds: float) -> tuple[int, float, float]:
    """ATTITUDE messages in `seconds` wall: (count, span of their time_boot_ms s, wall s)."""
    boots: list[int] = []
    w0 = time.perf_counter()
    last_hb = 0.0
    while time.perf_counter() - w0 < seconds:
        for m in c.recv(0.05):
            if m.get_type() == "ATTITUDE":
                boots.append(m.time_boot_ms)
        if time.perf_counter() - last_hb > 0.5:  # stay the link's partner, as a GCS does
            c.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
            last_hb = time.perf_counter()
        c.pending.clear()
    return len(boots), (boots[-1] - boots[0]) * 1e-3, time.perf_counter() - w0


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["real time", "lockstep 3x"])
def test_gcs_attitude_at_100_hz_is_100_hz_in_the_vehicle_clock(mode):
    kw = {"lockstep": True, "lockstep_timeout": 0.003, "speed": 3.0} if mode != "real time" \
        else {}
    with start_vehicle(VehicleOptions.ephemeral(gcs=True, **kw)) as ep, \
            RawClient(ep.gcs_port) as g:
        assert g.wait_for("HEARTBEAT", 5.0) is not None
        ack = g.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE,
                        1e6 / ASKED_HZ)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        _count(g, 0.5)  # settle: the old rate's messages still queued
        n, span, wall = _count(g, WINDOW_S)
    rate = (n - 1) / span
    clock = span / wall  # vehicle s per wall s
    # bound: PX4 99.6-100.2 Hz in its clock; the bundled vehicle 98.2-100.0 (module docs); a
    # burst (sim-time catch-up) or a schedule in the wrong clock leaves this band
    assert 95.0 <= rate <= 101.0, f"{mode}: {rate:.1f} Hz in the vehicle's clock ({n} in " \
                                  f"{span:.2f} s, clock {clock:.2f}x, {n / wall:.1f} Hz wall)"
    if mode != "real time":
        # the case of issue 20: this vehicle's clock runs faster than the wall clock (2.3x
        # measured alone), so a wall-clock count reads far above the asked rate
        assert clock > 1.1 and n / wall > 1.1 * ASKED_HZ, (clock, n / wall)
