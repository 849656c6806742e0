"""tools/conformance.py: the same client scenario against the bundled vehicle and real PX4 SITL.

Both vehicles must meet the same expectations (`expectations`), and where the scenario says
they must agree (`compare`: exact for ACK results and modes, tolerance for times; stream
rates are held to the expectations on each), they do. PX4 runs when ../shared/px4-sitl/run
exists (instance 4, a fresh temporary working directory, its own process group, always
stopped by offboard.px4_sitl), else it is skipped.
Real time: about 40 s for the bundled vehicle, 60 s for PX4 (boot included).
"""

from __future__ import annotations

import re

import pytest

from offboard.px4_sitl import DEFAULT_LAUNCHER, launcher_from_path, px4_sitl
from sim.vehicle import _ftp_error, _ftp_reply, spawn_vehicle
from tools import conformance as cf

#: PX4 instances the tests may take (tests/conftest.py TEST_INSTANCES; 0-4 are people's own runs)
PX4_INSTANCES = range(5, 8)


@pytest.fixture(scope="module")
def bundled() -> cf.ConformanceResult:
    with spawn_vehicle() as ep:
        return cf.run_scenario(ep.offboard_url, "bundled", ready_timeout=20.0)


@pytest.fixture(scope="module")
def px4() -> cf.ConformanceResult:
    if not DEFAULT_LAUNCHER.exists():
        pytest.skip(f"no PX4 SITL at {DEFAULT_LAUNCHER}")
    with px4_sitl(instances=PX4_INSTANCES, launcher=launcher_from_path(DEFAULT_LAUNCHER),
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
    # every documented difference is the one docs/px4.md and DOCUMENTED describe
    assert not undocumented(rows), cf.table(rows, ("bundled", "px4"))


#: what docs/px4.md ("Where the bundled vehicle still differs from PX4") says of each
#: documented row, as a predicate of (bundled, px4); stream rates and the landed time are held
#: to the expectations on each vehicle instead (test_*_meets_the_*_expectations)
DIFFERENCES = {
    "param COM_OBL_RC_ACT": lambda a, b: (a, b) == (4, 0),
    "ftp ListDirectory /": lambda a, b: a == "NAK EOF" and b == "ACK",
    "takeoff time": lambda a, b: a < b,  # ~3 s bundled trapezoid, 7-8 s PX4 jerk-limited
    "offboard loss mode": lambda a, b: (a, b) == ("AUTO.LOITER", "AUTO.RTL"),
    "offboard loss: modes after": lambda a, b: _hold_then_land(a) and b.startswith("AUTO.RTL@"),
    # the bundled vehicle's default 1.13.3 ACKs once; PX4 ACKs every DO_SET_MODE twice
    "double DO_SET_MODE ACK": lambda a, b: a == "-" and b != "-" and all(
        len(x.split(": ", 1)[1].split(",")) == 2 for x in b.split("; ")),
}


def _hold_then_land(modes: str) -> bool:
    """Hold, then Land COM_FAIL_ACT_T (5 s) later, as the bundled vehicle documents."""
    m = re.fullmatch(r"AUTO\.LOITER@([\d.]+)s -> AUTO\.LAND@([\d.]+)s", modes)
    return m is not None and 4.5 < float(m[2]) - float(m[1]) < 5.5


def undocumented(rows: list[cf.Check]) -> list[str]:
    """The documented rows that do not show the difference DIFFERENCES describes."""
    bad = []
    for r in rows:
        if r.kind != "documented" or r.name == "landed time" or " Hz" in r.name:
            continue
        ok = DIFFERENCES.get(r.name)
        if ok is None or not ok(r.a, r.b):
            bad.append(f"{r.name}: bundled {r.a!r}, px4 {r.b!r}")
    return bad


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
    # the payload layout, byte by byte as the spec lists it (seq u16 LE, session, opcode, size,
    # req_opcode, burst_complete, padding, offset u32 LE, data from byte 12): the client's
    # request, and the vehicle's reply to it
    req = cf.ftp_request(4, "@PARAM/param.pck", seq=0x1234)
    assert len(req) == 251
    assert req[:12] == bytes([0x34, 0x12, 0, 4, 16, 0, 0, 0, 0, 0, 0, 0]), req[:12]
    assert req[12:28] == b"@PARAM/param.pck" and not any(req[28:])
    assert _ftp_reply(req) == bytes([0x35, 0x12, 0, 129, 1, 4, 0, 0, 0, 0, 0, 0, 10])
    # the session is echoed and seq wraps; ResetSessions is ACKed with no data
    assert _ftp_reply(bytes([0xFF, 0xFF, 7, 2, 0, 0, 0, 0, 0, 0, 0, 0])) == \
        bytes([0, 0, 7, 128, 0, 2, 0, 0, 0, 0, 0, 0])
