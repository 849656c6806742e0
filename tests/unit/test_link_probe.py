"""offboard.app.link.probe: loss over a window of round-trip probes, and their round-trip times
(the arithmetic, on given clocks; the real TIMESYNC path is flown in
tests/e2e/test_linkfault_flight.py, 20 ms each way through the fault proxy)."""

from __future__ import annotations

import math

import pytest

from offboard.app.link.probe import PROBE_BASE, LinkProbe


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
    d = p.summary()
    assert d["link_probes_sent"] == 2 and d["link_probes_timed"] == 2
    assert d["link_rtt_max_ms"] == pytest.approx(45.0)
    assert d["link_rtt_p50_ms"] == pytest.approx(38.0)  # the two timed: 31 and 45 ms
    assert a > PROBE_BASE


def test_summary_reports_round_trip_percentiles_in_ms():
    p = LinkProbe(rate=100.0, window=1.0, reply_timeout=1.0)
    assert math.isnan(p.summary()["link_rtt_p50_ms"])  # nothing answered yet
    for k in range(100):
        ts1 = p.due(0.01001 * k)
        if k < 90:  # 10 unanswered
            p.on_reply(ts1, now=0.01001 * k + 0.001 * (1 + k % 10))  # 1..10 ms
    d = p.summary()
    assert d["link_probes_sent"] == 100 and d["link_probes_timed"] == 90
    assert d["link_rtt_p50_ms"] == pytest.approx(5.5, abs=0.01)
    assert d["link_rtt_max_ms"] == pytest.approx(10.0, abs=0.01)
    assert "90 of 100 TIMESYNC probes answered" in p.describe()
