"""Round-trip link probes: how much of the link the app and the autopilot still share.

The app cannot count the autopilot's lost telemetry directly: MAVSDK hands over decoded
messages without MAVLink sequence numbers, and the autopilot's own stream rate is no reference
(PX4 SITL sends ATTITUDE at 166-200 Hz when asked for 250 on a clean link, the bundled vehicle
at 250). So the app asks: a TIMESYNC request (tc1 = 0, ts1 = a probe number) every 1/rate s,
which both PX4 (mavlink_timesync.cpp) and the bundled vehicle answer at once with the same ts1.
A probe is lost when no answer came within reply_timeout s. Loss over the last `window` s of
answerable probes is one number for both directions: with independent loss p_up and p_down
it is 1 - (1 - p_up)(1 - p_down), e.g. 19 % for 10 % each way, 51 % for 30 % each way.

The same probes time the link: a probe's round trip is its answer's arrival minus its send
(perf_counter s), which `measure_round_trip` uses before flight to tell the rate-lookahead fit
how much latency the link adds (offboard.lookahead).

Thread use: `on_reply` runs on MAVSDK's receive thread (a set add, a dict pop and a deque
append, each atomic under the GIL); `due`, `loss` and `round_trips` on the control loop.
"""

from __future__ import annotations

import asyncio
import statistics
import time
from collections import deque
from dataclasses import dataclass

#: probe numbers live in their own range of ts1 (int64 ns elsewhere: MAVSDK's and the
#: autopilot's own TIMESYNC requests carry their clocks, far below this)
PROBE_BASE = 7 << 60


class LinkProbe:
    """rate Hz probes; window s of loss statistics; reply_timeout s before a probe counts as
    lost; min_fraction: share of window * rate probes needed before loss() answers."""

    def __init__(self, rate: float, window: float, reply_timeout: float,
                 min_fraction: float = 0.8) -> None:
        self.period = 1.0 / rate
        self.window = window
        self.reply_timeout = reply_timeout
        self.min_count = max(int(window * rate * min_fraction), 1)
        self._sent: deque[tuple[float, int]] = deque()
        self._answered: set[int] = set()
        self._sent_at: dict[int, float] = {}  # ts1 -> send time, until answered
        self._rtt: deque[float] = deque(maxlen=256)  # s, the newest answered round trips
        self._k = 0
        self._next = 0.0
        self.sent = 0
        self.answered = 0

    def due(self, now: float) -> int | None:
        """The ts1 of the probe to send now (now: perf_counter s), or None if not due. A
        stalled caller sends one probe, not the backlog."""
        if now < self._next:
            return None
        self._next = max(self._next + self.period, now)
        self._k += 1
        ts1 = PROBE_BASE + self._k
        self._sent.append((now, ts1))
        self._sent_at[ts1] = now
        if len(self._sent_at) > 1024:  # unanswered ones: keep the newest only
            for old in list(self._sent_at)[:512]:
                self._sent_at.pop(old, None)
        self.sent += 1
        return ts1

    def on_reply(self, ts1: int, now: float | None = None) -> None:
        """An answer to probe ts1 arrived (now: perf_counter s, default the current time)."""
        if ts1 > PROBE_BASE:
            self._answered.add(ts1)
            t_sent = self._sent_at.pop(ts1, None)
            if t_sent is not None:
                self._rtt.append((time.perf_counter() if now is None else now) - t_sent)

    def round_trips(self) -> list[float]:
        """Round trips (s) of the newest answered probes, oldest first."""
        return list(self._rtt)

    def loss(self, now: float) -> tuple[float, int] | None:
        """(lost fraction, probes counted) over probes sent in [now - reply_timeout - window,
        now - reply_timeout]; None until enough probes are old enough to judge."""
        t_hi = now - self.reply_timeout
        t_lo = t_hi - self.window
        sent = self._sent
        while sent and sent[0][0] < t_lo:
            _, ts1 = sent.popleft()
            if ts1 in self._answered:
                self._answered.discard(ts1)
                self.answered += 1
        n = lost = 0
        for t, ts1 in sent:
            if t > t_hi:
                break
            n += 1
            lost += ts1 not in self._answered
        if n < self.min_count:
            return None
        return lost / n, n


@dataclass(frozen=True)
class RoundTrip:
    """A before-flight link timing: median and max round trip s of the answered probes."""

    median: float
    max: float
    answered: int
    sent: int

    def describe(self) -> str:
        return (f"link round trip {self.median * 1e3:.1f} ms (median of {self.answered} of "
                f"{self.sent} TIMESYNC probes, max {self.max * 1e3:.1f} ms)")


async def measure_round_trip(link, count: int = 20, rate: float = 40.0,
                             reply_timeout: float = 1.0) -> RoundTrip | None:
    """Send `count` probes at `rate` Hz through `link` (start_probe / send_probe, as the
    control loop does), wait up to reply_timeout s for the last answer, and return their
    round trip; None when fewer than half were answered (an autopilot that does not answer
    TIMESYNC, or a link too bad to time). The link has no probe afterwards."""
    probe = LinkProbe(rate, window=count / rate, reply_timeout=reply_timeout)
    link.start_probe(probe)
    try:
        while probe.sent < count:
            link.send_probe(time.perf_counter())
            await asyncio.sleep(probe.period / 4)
        t_end = time.perf_counter() + reply_timeout
        while len(probe.round_trips()) < count and time.perf_counter() < t_end:
            await asyncio.sleep(0.01)
    finally:
        link.start_probe(None)
    rtt = probe.round_trips()
    if len(rtt) < count / 2:
        return None
    return RoundTrip(statistics.median(rtt), max(rtt), len(rtt), probe.sent)
