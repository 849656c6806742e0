"""Shared fixtures. `px4`: a real PX4 SITL (SIH quadrotor) for the tests that need one."""

from __future__ import annotations

import pytest

#: modules every test of which flies a vehicle in real time or starts one (the bundled vehicle
#: through MAVSDK, PX4 SITL): seconds to a minute each. Marked `slow` here, in one place, so
#: `pytest -m "not slow"` is the quick edit loop; `make test` runs everything. Modules with
#: both kinds mark their slow tests themselves.
SLOW_MODULES = frozenset({
    "test_app_compare", "test_app_demo", "test_app_failsafe", "test_app_flight_actuator",
    "test_app_flight_rates", "test_app_link_lost", "test_app_not_following",
    "test_app_output_refusal", "test_app_px4_native", "test_app_sigterm", "test_app_timing",
    "test_app_cli_errors", "test_app_failsafe_flight", "test_bench", "test_conformance",
    "test_examples", "test_px4_flight", "test_px4_sitl", "test_vehicle_lockstep",
    "test_vehicle_mavsdk", "test_vehicle_robustness",
})


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module is not None and item.module.__name__.rsplit(".", 1)[-1] in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)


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
    from offboard.px4_sitl import find_px4_sitl, px4_sitl

    launcher = find_px4_sitl()
    if launcher is None:
        pytest.skip("no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run")
    dest = tmp_path_factory.mktemp("px4")
    with px4_sitl(launcher=launcher, instances=TEST_INSTANCES, ready_timeout=60.0,
                  ulog_dest=dest, keep_workdir=False) as sitl:
        yield sitl
