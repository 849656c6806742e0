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
(perf_counter s); `summary` reports them after the flight (events.txt, result.json).

Thread use: `on_reply` runs on MAVSDK's receive thread (a set add, a dict pop and a deque
append, each atomic under the GIL); `due`, `loss` and `summary` on the control loop.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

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
        self._rtt: deque[float] = deque(maxlen=8192)  # s, answered round trips (newest kept)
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

    def summary(self) -> dict[str, float | int]:
        """Probes sent and timed, and their round trip p50 / p99 / max in ms (NaN: none)."""
        rtt = np.asarray(self._rtt) * 1e3
        p50, p99, top = (np.percentile(rtt, (50, 99, 100)) if rtt.size
                         else (float("nan"),) * 3)
        return {"link_probes_sent": self.sent, "link_probes_timed": int(rtt.size),
                "link_rtt_p50_ms": round(float(p50), 2), "link_rtt_p99_ms": round(float(p99), 2),
                "link_rtt_max_ms": round(float(top), 2)}

    def describe(self) -> str:
        """One line for events.txt."""
        d = self.summary()
        return ("link: {link_probes_timed} of {link_probes_sent} TIMESYNC probes answered, "
                "round trip p50/p99/max {link_rtt_p50_ms}/{link_rtt_p99_ms}/{link_rtt_max_ms} ms"
                ).format(**d)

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
