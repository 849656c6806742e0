"""Shared fixtures: the vehicles. `bundled` / `bundled_realtime`: the bundled PX4-like vehicle
in this process (lockstep / real time); `vehicle_client`: a fresh bundled vehicle with a raw
pymavlink client on its offboard port; `px4`: a real PX4 SITL (SIH quadrotor).

Layout: tests/unit (pure code, in process), tests/sim (offline simulation, the bundled
vehicle's protocol and physics, the sweep/reproduction tools), tests/e2e (the MAVSDK app
flying a vehicle, CLI subprocesses, PX4 SITL)."""

from __future__ import annotations

import os

import pytest

#: set (to 1) by .ci/run: a missing or broken PX4 SITL fails the run instead of skipping
REQUIRE_PX4_ENV = "OFFBOARD_REQUIRE_PX4"
#: the skip reason every PX4 test gives when there is no PX4 SITL (offboard/px4_sitl.py)
NO_PX4 = "no PX4 SITL"

#: a test not marked `slow` that takes longer than this (s, setup + call + teardown) is named at
#: the end of the run: `pytest -m "not slow"` is the quick edit loop, and a flight that slips
#: into it unmarked makes it slow for everyone. Each test that flies or starts a vehicle says
#: so itself (`@pytest.mark.slow`, or `pytestmark` where every test in the module does).
UNMARKED_SLOW_S = 5.0
#: the one flight the edit loop keeps on purpose (a short lockstep flight through MAVSDK)
EDIT_LOOP_FLIGHT = "tests/e2e/test_app_quick_flight.py::test_quick_lockstep_flight_through_mavsdk"
_unmarked_slow: dict[str, float] = {}


def pytest_runtest_logreport(report):
    if "slow" not in report.keywords and report.nodeid != EDIT_LOOP_FLIGHT:
        _unmarked_slow[report.nodeid] = _unmarked_slow.get(report.nodeid, 0.0) + report.duration


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Under .ci/run a PX4 test may not skip for want of PX4: real-PX4 coverage must not vanish
    silently."""
    outcome = yield
    rep = outcome.get_result()
    if rep.skipped and os.environ.get(REQUIRE_PX4_ENV) and NO_PX4 in str(rep.longrepr):
        rep.outcome = "failed"
        rep.longrepr = f"{REQUIRE_PX4_ENV} is set and there is no PX4 SITL: {rep.longrepr}"


def pytest_terminal_summary(terminalreporter):
    """One line saying what a run without PX4 SITL did not test; the unmarked slow tests."""
    slow = {k: v for k, v in _unmarked_slow.items() if v > UNMARKED_SLOW_S}
    for nodeid, s in sorted(slow.items(), key=lambda kv: -kv[1]):
        terminalreporter.write_line(f"not marked slow but took {s:.1f} s: {nodeid}",
                                    yellow=True)
    n = sum(NO_PX4 in str(r.longrepr) for r in terminalreporter.stats.get("skipped", []))
    if n:
        terminalreporter.write_line(
            f"PX4 SITL not found: {n} tests of real PX4 were skipped (set PX4_SITL or provide "
            "../shared/px4-sitl/run; CI fails instead)", yellow=True)


@pytest.fixture
def bundled():
    """The bundled vehicle in lockstep (tests/app_support.LOCKSTEP): its endpoint (ep.offboard_url,
    ep.vehicle), stopped afterwards."""
    from app_support import vehicle

    with vehicle() as ep:
        yield ep


@pytest.fixture
def bundled_realtime():
    """The bundled vehicle in real time (the default real-time safety limits apply to it)."""
    from app_support import vehicle

    with vehicle(lockstep=False) as ep:
        yield ep


@pytest.fixture
def vehicle_client():
    """(endpoint, RawClient) of a fresh bundled vehicle, its first HEARTBEAT already heard."""
    from offboard.vehicles import VehicleKind, open_vehicle
    from sim.mavlink_io import RawClient
    from sim.vehicle import VehicleOptions

    with open_vehicle(VehicleKind.BUNDLED, None, bundled=VehicleOptions.ephemeral()) as v, \
            RawClient(v.sim.offboard_port) as c:
        ep = v.sim
        assert c.wait_for("HEARTBEAT", 5.0) is not None
        yield ep, c


#: instance numbers the tests may use (other engineers' manual runs use 0-4)
TEST_INSTANCES = range(5, 8)


@pytest.fixture
def px4_instances() -> range:
    """PX4 instance numbers a test may start (PX4 SITL or a stand-in script)."""
    return TEST_INSTANCES


@pytest.fixture
def px4(tmp_path_factory):
    """A running PX4 SITL (fresh vehicle, first free instance of 5-7), stopped afterwards
    whatever the test did; its ULog and console output are kept in a temporary directory
    (px4.saved_ulogs, once stopped). Skips when no PX4 SITL is installed."""
    from offboard.px4_sitl import find_px4_sitl
    from offboard.vehicles import VehicleKind, open_vehicle

    if find_px4_sitl() is None:
        pytest.skip("no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")
    dest = tmp_path_factory.mktemp("px4")
    with open_vehicle(VehicleKind.PX4, dest, px4_instances=TEST_INSTANCES) as v:
        yield v.px4
