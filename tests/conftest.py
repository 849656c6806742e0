"""Shared fixtures. `px4`: a real PX4 SITL (SIH quadrotor) for the tests that need one."""

from __future__ import annotations

import pytest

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
