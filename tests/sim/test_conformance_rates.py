"""tools.conformance's stream-rate measurement: a host that stalls the vehicle for one window is
measured again, a vehicle that streams too slowly (or too fast) fails in every window, and a
vehicle whose clock runs behind the wall clock (PX4 SITL on a host short of CPU) is measured in
its own clock."""

import time

from tools import conformance as cf


class _Stream:
    """Counts messages as if the vehicle sent them at `share(window_no)` of the asked rate."""

    def __init__(self, share, clock=1.0):
        self.share, self.counts, self.asked, self.windows = share, {}, {}, 0
        self.clock, self.t0 = clock, time.monotonic()  # vehicle s per wall s

    def now(self):
        return self.clock * (time.monotonic() - self.t0)

    def command(self, cmd, mid, interval_us, timeout=1.0):
        self.asked[mid] = 1e6 / interval_us if interval_us > 0 else None
        self.windows = 0
        return 0

    def pump(self, seconds, until=None):
        time.sleep(seconds)
        if seconds < 0.05:  # the settle pump
            return
        self.windows += 1
        for name in cf.RATE_MESSAGES:
            hz = self.asked[getattr(cf.M, f"MAVLINK_MSG_ID_{name}")]
            self.counts[name] = self.counts.get(name, 0) + round(
                self.share(self.windows) * min(hz, 200.0 if name == "ATTITUDE" else 120.0)
                * seconds * self.clock)


def _rate_failures(res):
    return [f for f in cf.failures(res) if " Hz: " in f]


def _measure(share, clock=1.0):
    res = cf.ConformanceResult("fake")
    cf._measure_rates(_Stream(share, clock), res, window=0.2, settle=0.01)
    return res


def test_a_stalled_window_is_measured_again():
    res = _measure(lambda k: 0.64 if k == 1 else 1.0)  # the CI run's 64 %, then normal
    assert not _rate_failures(res), _rate_failures(res)
    assert set(res.rate_windows.values()) == {2}


def test_a_slow_vehicle_fails_in_every_window():
    res = _measure(lambda k: 0.64)
    assert set(res.rate_windows.values()) == {3}
    fails = _rate_failures(res)
    assert len(fails) == len(cf.RATES_HZ) * len(cf.RATE_MESSAGES), fails


def test_a_fast_window_is_not_hidden():
    res = _measure(lambda k: 0.64 if k == 1 else 1.3)  # second window above the asked rate
    assert any("@ 50 Hz" in f for f in _rate_failures(res)), _rate_failures(res)


def test_a_vehicle_behind_real_time_is_measured_in_its_own_clock():
    """0.64 s of the vehicle's clock per wall second, every asked rate in its clock: passes
    (a wall-clock count read 64 % and failed every row, as CI did on PX4 SITL)."""
    res = _measure(lambda k: 1.0, clock=0.64)
    assert not _rate_failures(res), _rate_failures(res)
    assert set(res.rate_windows.values()) == {1}
