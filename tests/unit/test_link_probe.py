"""offboard.link.probe: loss over a window of round-trip probes, and their round-trip times.

The link here is a fake that answers each probe after a fixed delay on the asyncio loop (or
not at all), so the timing arithmetic is checked without a vehicle; the real TIMESYNC path is
flown in tests/e2e/test_linkfault_flight.py (20 ms each way through the fault proxy)."""

from __future__ import annotations

import asyncio

import pytest

from offboard.link.probe import PROBE_BASE, LinkProbe, measure_round_trip


def test_loss_counts_unanswered_probes_once_they_are_old_enough():
    p = LinkProbe(rate=10.0, window=1.0, reply_timeout=0.5)
    times = [0.1001 * k for k in range(20)]  # a hair slower than 10 Hz: every call is due
    sent = [p.due(t) for t in times]
    assert all(s is not None for s in sent)
    for k, ts1 in enumerate(sent):
        if k % 4:  # probes 0, 4, 8, 12, 16 lost
            p.on_reply(ts1, now=times[k] + 0.01)
    assert p.loss(1.0) is None  # 5 probes older than the timeout: fewer than 80 % of 10
    lost, n = p.loss(1.95)  # judged: probes sent in [0.45, 1.45] s, 5..14, of them 8 and 12
    assert n == 10 and lost == pytest.approx(0.2)
    # a caller stalled for 3 s sends a probe or two, not the 30 it owes
    assert sum(p.due(5.0 + 0.01 * k) is not None for k in range(10)) <= 2


def test_round_trip_is_answer_minus_send_and_ignores_foreign_timesync():
    p = LinkProbe(rate=50.0, window=1.0, reply_timeout=1.0)
    a = p.due(1.000)
    b = p.due(1.020)
    p.on_reply(b, now=1.065)
    p.on_reply(a, now=1.031)
    p.on_reply(a, now=1.500)  # a duplicate answer is not a second round trip
    p.on_reply(12345, now=1.6)  # an autopilot's own TIMESYNC, not a probe
    assert p.round_trips() == pytest.approx([0.045, 0.031])
    assert a > PROBE_BASE


class _FakeLink:
    """Answers each probe `delay` s later on the running loop, or never (delay None)."""

    def __init__(self, delay: float | None) -> None:
        self.delay = delay
        self.probe: LinkProbe | None = None
        self.loop = asyncio.get_running_loop()

    def start_probe(self, probe) -> None:
        self.probe = probe

    def send_probe(self, now: float) -> None:
        ts1 = self.probe.due(now)
        if ts1 is not None and self.delay is not None:
            self.loop.call_later(self.delay, self.probe.on_reply, ts1)


def test_measure_round_trip_times_a_slow_link_and_leaves_no_probe_behind():
    async def go():
        link = _FakeLink(0.030)
        rt = await measure_round_trip(link, count=10, rate=40.0)
        return rt, link.probe

    rt, left = asyncio.run(go())
    assert left is None
    assert rt is not None and rt.answered == 10 and rt.sent == 10
    assert 0.029 < rt.median < 0.045 and rt.max >= rt.median  # the loop's wake-up on top
    assert "median of 10 of 10" in rt.describe()


def test_measure_round_trip_says_none_when_the_autopilot_does_not_answer():
    async def go():
        link = _FakeLink(None)
        return await measure_round_trip(link, count=5, rate=50.0, reply_timeout=0.1), link.probe

    rt, left = asyncio.run(go())
    assert rt is None and left is None
