"""The sequencer: a list of segments laid end to end in time, evaluated at mission time t.

Time t is seconds since tracking started (t = 0 when the mission begins). Segment k covers
[t_k, t_k + duration_k); a lookup is a bisect over the start times, then plain math.

Joins:
  * every segment without an explicit position (hold without `position`, line with `by`,
    circle/figure-eight without `center`, sinusoid without `offset`, takeoff, land) starts where
    the previous one ended, and a segment without `yaw` keeps the previous yaw;
  * "smooth" (default): any remaining mismatch in position, velocity, acceleration or yaw at a
    join (e.g. hold -> circle, whose velocity is not zero) is removed by a quintic blend over
    the first `blend` seconds of the new segment (see segments.Blend), so the reference is C2
    at every join. A relative mission also blends its first segment from rest at the origin;
  * "exact": the segments use their formulas literally, jumps included (the paper's Section
    6.4 reference jumps 2.5 m at t = 15 s and back at t = 55 s).
Before t = 0 the reference is the start position at rest; from t = duration on it is the end
position at rest (so a mission that ends moving still gives a safe, finite reference).

Yaw is wrapped to [-pi, pi) on output (the yaw rate is continuous across the wrap).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from offboard.mission.segments import ZERO, Blend, Sample, Segment, mismatch
from offboard.rotation import wrap_angle
from offboard.types import Excitation, Reference

BLEND_TOL = 1e-9  # a mismatch below this is numerical noise, not a join to blend


@dataclass(frozen=True)
class BuildContext:
    """What a segment spec needs to place itself: the previous segment's end `start`, the
    segment's mission start time `t_start` s, `home_z` (NED z of home in the mission frame:
    +start_altitude for a relative mission, 0 for an absolute one)."""

    start: Sample
    t_start: float
    home_z: float


class SegmentSpec(Protocol):
    """A validated segment description from the mission file (see loader.py)."""

    name: str
    blend: float | None

    def build(self, ctx: BuildContext) -> Segment: ...


@dataclass(frozen=True)
class MissionSpec:
    """Everything in a mission file, validated. Mission objects are built from it."""

    name: str
    description: str
    frame: str  # "relative" | "absolute"
    start_altitude: float  # m above home, positive up (NED z = -start_altitude)
    joins: str  # "smooth" | "exact"
    blend: float  # s, default blend time of smooth joins
    segments: Sequence[SegmentSpec] = field(default_factory=tuple)
    source: str = ""


@dataclass(frozen=True)
class SegmentInfo:
    """Where a segment sits in mission time, for dashboards and logs."""

    name: str
    kind: str
    t_start: float
    t_end: float
    description: str


class Mission:
    """A reference trajectory: `reference(t)` -> Reference for t s since tracking started.

    Attributes: name, description, frame ("relative" offsets from where tracking starts, or
    "absolute" NED), start_altitude (m above home for the app's takeoff; NED z = -value),
    duration s, joins, origin (NED m, added to every position), yaw0 (rad or None)."""

    def __init__(self, spec: MissionSpec, origin: Sequence[float] = (0.0, 0.0, 0.0),
                 yaw0: float | None = None) -> None:
        self.spec = spec
        self.name = spec.name
        self.description = spec.description
        self.frame = spec.frame
        self.start_altitude = spec.start_altitude
        self.joins = spec.joins
        self.source = spec.source
        o = np.asarray(origin, dtype=float).reshape(3)
        if not np.all(np.isfinite(o)) or (yaw0 is not None and not math.isfinite(yaw0)):
            raise ValueError(f"mission origin and yaw0 must be finite, got {o}, {yaw0}")
        self.origin = tuple(float(c) for c in o)
        self.yaw0 = None if yaw0 is None else float(yaw0)
        self._build()

    # -- construction ----------------------------------------------------------------------

    def _build(self) -> None:
        spec = self.spec
        relative = spec.frame == "relative"
        home_z = spec.start_altitude if relative else 0.0
        rest = Sample(ZERO, ZERO, ZERO, float(self.yaw0 or 0.0))
        prev = rest
        t = 0.0
        segs: list[Segment] = []
        starts: list[float] = []
        blends: list[Blend | None] = []
        for i, sspec in enumerate(spec.segments):
            seg = sspec.build(BuildContext(prev, t, home_z))
            blend = None
            if spec.joins == "smooth" and (i > 0 or relative):
                d0, d1, d2, dy = mismatch(prev, seg.start())
                if max(map(abs, (*d0, *d1, *d2, *dy))) > BLEND_TOL:
                    tb = min(sspec.blend or spec.blend, seg.duration)
                    blend = Blend(tb, d0, d1, d2, dy)
            segs.append(seg)
            starts.append(t)
            blends.append(blend)
            t += seg.duration
            prev = seg.end()
        self._segments = segs
        self._starts = starts
        self._blends = blends
        self.duration = t
        first, last = self._sample_local(0.0), self._sample_local(t)
        self._before = self._to_reference(Sample(first.position, ZERO, ZERO, first.yaw))
        self._after = self._to_reference(Sample(last.position, ZERO, ZERO, last.yaw))
        self._names = [s.name for s in segs]

    def with_origin(self, origin_ned: Sequence[float], yaw0: float | None = None) -> Mission:
        """This mission placed at `origin_ned` (NED m, where tracking starts: x_init of Section
        6.4). Positions shift by the origin; velocities, accelerations and explicit yaws do not
        change. `yaw0` (rad, the heading when tracking starts) is the yaw of segments that do
        not set one. An absolute mission ignores both and is returned unchanged."""
        if self.frame == "absolute":
            return self
        return Mission(self.spec, origin_ned, yaw0)

    # -- evaluation ------------------------------------------------------------------------

    def _index(self, t: float) -> int:
        return bisect.bisect_right(self._starts, t) - 1

    def _sample_local(self, t: float) -> Sample:
        """Mission-frame sample at t in [0, duration] (origin not added, yaw not wrapped)."""
        i = max(0, min(self._index(t), len(self._segments) - 1))
        tau = t - self._starts[i]
        seg = self._segments[i]
        if tau > seg.duration:
            tau = seg.duration
        smp = seg.sample(tau)
        blend = self._blends[i]
        if blend is not None and tau < blend.time:
            smp = blend.apply(tau, smp)
        return smp

    def _to_reference(self, smp: Sample) -> Reference:
        p = smp.position
        o = self.origin
        e = smp.excitation
        return Reference(np.array((p[0] + o[0], p[1] + o[1], p[2] + o[2])),
                         np.array(smp.velocity), np.array(smp.acceleration),
                         wrap_angle(smp.yaw), smp.yaw_rate, smp.yaw_accel,
                         None if e is None else Excitation((e[0], e[1], e[2]), e[3]))

    def sample(self, t: float) -> Sample:
        """Like reference(t) but as a Sample of plain floats (origin added, yaw wrapped)."""
        if t < 0.0 or t >= self.duration or not math.isfinite(t):
            r = self._before if (t < 0.0 or t != t) else self._after
            return Sample(tuple(r.position), ZERO, ZERO, r.yaw)
        smp = self._sample_local(t)
        p, o = smp.position, self.origin
        return Sample((p[0] + o[0], p[1] + o[1], p[2] + o[2]), smp.velocity, smp.acceleration,
                      wrap_angle(smp.yaw), smp.yaw_rate, smp.yaw_accel, smp.excitation)

    def reference(self, t: float) -> Reference:
        """Reference at mission time t s (NED position m, velocity m/s, acceleration m/s^2,
        yaw rad in [-pi, pi), yaw rate rad/s, yaw acceleration rad/s^2). A fresh object each
        call, so callers may keep or modify it."""
        if t < 0.0 or t != t:
            return _copy(self._before)
        if t >= self.duration:
            return _copy(self._after)
        return self._to_reference(self._sample_local(t))

    def segment_at(self, t: float) -> str:
        """Name of the segment active at mission time t (first before 0, last after the end)."""
        i = self._index(t) if t == t else 0
        return self._names[max(0, min(i, len(self._names) - 1))]

    @property
    def segments(self) -> list[SegmentInfo]:
        return [SegmentInfo(s.name, s.kind, t0, t0 + s.duration, s.describe())
                for s, t0 in zip(self._segments, self._starts, strict=True)]

    def summary(self) -> str:
        """One-line segment summary, e.g. 'hold 15s, circle r=2.5m T=20s 40s, hold 15s'."""
        return ", ".join(s.describe() for s in self._segments)

    def __repr__(self) -> str:
        return (f"Mission({self.name!r}, frame={self.frame}, duration={self.duration:g}s, "
                f"joins={self.joins}, origin={self.origin})")


def _copy(r: Reference) -> Reference:
    return Reference(r.position.copy(), r.velocity.copy(), r.acceleration.copy(), r.yaw,
                     r.yaw_rate, r.yaw_accel)
