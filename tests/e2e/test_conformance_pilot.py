"""tools/conformance.py's pilot scenario on both vehicles: a pilot on the GCS link (tools/pilot.py)
takes over from a client flying OFFBOARD: POSCTL refused without a joystick and accepted with
one, Hold, a stick moved in Hold. Both are held to what PX4 SITL does, and agree row by row.
Real time: about 50 s each (PX4 boot included)."""

from __future__ import annotations

import pytest

from sim.vehicle import VehicleOptions, start_vehicle
from tools import conformance as cf
from tools.pilot import Pilot

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def bundled_pilot() -> cf.PilotConformance:
    with start_vehicle(VehicleOptions.ephemeral(gcs=True)) as ep, \
            Pilot.for_bundled(ep) as pilot:
        return cf.run_pilot_scenario(ep.offboard_url, pilot, "bundled", ready_timeout=20.0)


@pytest.fixture
def px4_pilot(px4) -> cf.PilotConformance:
    with Pilot.for_px4(px4.instance) as pilot:
        return cf.run_pilot_scenario(px4.offboard_url, pilot, "px4")


def _report(r: cf.PilotConformance) -> str:
    return cf.table(cf.pilot_expectations(r), (r.label, "")) + f"\ntexts: {r.texts}"


def test_bundled_vehicle_meets_the_pilot_expectations(bundled_pilot):
    assert all(c.ok for c in cf.pilot_expectations(bundled_pilot)), _report(bundled_pilot)


def test_px4_and_the_bundled_vehicle_agree_on_the_pilot(bundled_pilot, px4_pilot):
    assert all(c.ok for c in cf.pilot_expectations(px4_pilot)), _report(px4_pilot)
    rows = cf.compare_pilot(bundled_pilot, px4_pilot)
    assert all(r.ok for r in rows if r.kind == "exact"), cf.table(rows, ("bundled", "px4"))
