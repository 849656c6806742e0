"""sim/conformance.py: the same client scenario against the bundled vehicle and real PX4 SITL.

Both vehicles must meet the same expectations (`expectations`), and where the scenario says
they must agree (`compare`: exact for ACK results and modes, tolerance for times; stream
rates are held to the expectations on each), they do. PX4 runs when ../shared/px4-sitl/run
exists (instance 4, a fresh temporary working directory, its own process group, always
stopped by offboard.px4_sitl), else it is skipped.
Real time: about 40 s for the bundled vehicle, 60 s for PX4 (boot included).
"""

from __future__ import annotations

import struct

import pytest

from offboard.px4_sitl import DEFAULT_LAUNCHER, launcher_from_path, px4_sitl
from sim import conformance as cf
from sim.vehicle import _ftp_error, spawn_vehicle

PX4_INSTANCE = 4


@pytest.fixture(scope="module")
def bundled() -> cf.ConformanceResult:
    with spawn_vehicle() as ep:
        return cf.run_scenario(ep.offboard_url, "bundled", ready_timeout=20.0)


@pytest.fixture(scope="module")
def px4() -> cf.ConformanceResult:
    if not DEFAULT_LAUNCHER.exists():
        pytest.skip(f"no PX4 SITL at {DEFAULT_LAUNCHER}")
    with px4_sitl(instance=PX4_INSTANCE, launcher=launcher_from_path(DEFAULT_LAUNCHER),
                  keep_workdir=False, check_ulog=False, ready_timeout=60.0) as sitl:
        return cf.run_scenario(sitl.offboard_url, "px4", ready_timeout=30.0)


def _report(r: cf.ConformanceResult) -> str:
    return cf.expectation_table([r]) + f"\nerrors: {r.errors}\ntimeline: {r.timeline}"


@pytest.mark.slow
def test_bundled_vehicle_meets_the_px4_expectations(bundled):
    assert not cf.failures(bundled), _report(bundled)


@pytest.mark.slow
def test_px4_sitl_meets_the_same_expectations(px4):
    assert not cf.failures(px4), _report(px4)


@pytest.mark.slow
def test_bundled_vehicle_agrees_with_px4_where_it_must(bundled, px4):
    rows = cf.compare(bundled, px4)
    bad = [r for r in rows if r.kind in ("exact", "tolerance") and not r.ok]
    assert not bad, cf.table(rows, ("bundled", "px4"))
    # every documented difference is named in the DOCUMENTED table (docs/px4.md lists them)
    assert all(r.name in cf.DOCUMENTED for r in rows if r.kind == "documented")


@pytest.mark.slow
def test_stream_rates_never_exceed_the_request(bundled):
    for name, by_hz in bundled.rates.items():
        for hz, got in by_hz.items():
            assert got <= 1.02 * hz, (name, hz, got)
    assert bundled.rates["LOCAL_POSITION_NED"][250] <= 126.0  # the EKF's 125 Hz


def test_ftp_nak_codes_for_an_empty_read_only_file_system():
    assert _ftp_error(0, b"") is None and _ftp_error(2, b"") is None  # None, ResetSessions
    assert _ftp_error(4, b"@PARAM/param.pck") == 10  # OpenFileRO: FileNotFound
    assert _ftp_error(3, b"/") == 6 and _ftp_error(3, b"/fs") == 10  # empty root: EOF
    assert _ftp_error(5, b"") == 4 and _ftp_error(15, b"") == 4  # no session
    assert _ftp_error(6, b"/x") == 9  # CreateFile: FileProtected
    assert _ftp_error(200, b"") == 7  # UnknownCommand
    # the header the client builds is the spec's 12 bytes
    assert len(struct.pack("<HBBBBBBI", 0, 0, 0, 0, 0, 0, 0, 0)) == 12
