"""Mission files (missions/*.yaml): parse, validate, build.

Every error is a one-line ConfigError naming the file, the key and the rule, e.g.
``missions/x.yaml: segments[1].radius: expected a number > 0, got -2``.

File format (see missions/*.yaml for complete examples):

    name: hold_circle_hold          # optional, default: the file name
    description: "one line"         # optional
    frame: relative                 # relative (offsets from where tracking starts) | absolute
    start_altitude: 5.0             # m above home for the app's takeoff (NED z = -5)
    joins: smooth                   # smooth (default, quintic blends) | exact (formulas as written)
    blend: 2.0                      # s, blend time of smooth joins (default 2)
    segments:                       # non-empty list, flown in order
      - {type: hold, duration: 15, position: [0, 0, 0], yaw: 0}
      - {type: circle, duration: 40, radius: 2.5, period: 20}

Segment keys (all positions in the mission frame, m; angles rad, a number or "pi/2"-style text):
  common:   type, name (default: the type), blend (s, overrides the mission's), yaw
            (default: keep the previous yaw), duration (s > 0; required except line, takeoff
            and land, where it defaults to the time the move needs and may be longer, the rest
            being a hold at the end)
  hold:     position (default: where the previous segment ended)
  takeoff:  altitude (m above home, required), speed (1 m/s), accel (1 m/s^2)
  land:     altitude (m above home, default 0), speed (0.5 m/s), accel (0.5 m/s^2)
  line:     to (a point) or by (an offset from the start), speed (1 m/s), accel (1 m/s^2)
  circle:   radius, period (s), direction (cw | ccw seen from above; cw = north -> east, the
            paper's), center (default: placed so that the start is on the circle at `phase`),
            phase (angle at clock 0, default 0), clock (segment | mission), yaw (angle |
            tangent | center)
  figure_eight: length, width (default length / 2), period, heading (axis from north, 0),
            center (default: the start, which is then the crossing point at phase 0), phase,
            clock, yaw (angle | tangent)
  excite:   axis (roll | pitch | yaw | thrust), amplitude (rad/s of body rate, or a fraction of
            the thrust), shape (doublet | chirp), width (s, each half of a doublet, 0.15; a
            chirp's sweep, 5), f0, f1 (Hz, a chirp's start and end, 1 and 10), count (3), gap
            (s of rest after each, 1.0), position (default: where the previous segment
            ended); no duration (it is count (2 width + gap), a chirp's count (width + gap)).
            Holds position while it excites (offboard.mission.segments.Excite; flown for
            offboard identify).
  sinusoid: amplitude, frequency (rad/s, default 1), phase (per axis; 3 numbers or one),
            offset (default: placed so that the segment starts at the previous end), clock
`clock: mission` evaluates the formula with mission time t instead of the segment's own time
(the paper's Section 6.4 circle is written in mission time).

Heights: takeoff/land `altitude` is metres above home. For a relative mission home is taken to
be start_altitude below the origin (the app takes off to start_altitude, then starts tracking).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from offboard.config import MISSIONS_DIR, ConfigError, Section, resolve
from offboard.mission.segments import (
    EXCITE_AXES,
    Circle,
    Excite,
    FigureEight,
    Hold,
    Line,
    Segment,
    Sinusoid,
    Vec3,
    YawLaw,
)
from offboard.mission.sequencer import BuildContext, Mission, MissionSpec

SEGMENT_TYPES = ("takeoff", "hold", "line", "circle", "figure_eight", "sinusoid", "land",
                 "excite")
_ALIASES = {"figure-eight": "figure_eight", "figure8": "figure_eight"}
FRAMES = ("relative", "absolute")
JOINS = ("smooth", "exact")
CLOCKS = ("segment", "mission")

_PI_RE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)?)\s*\*?\s*pi\s*(?:/\s*(\d+\.?\d*))?\s*$")


def _parse_angle(v: Any) -> float | None:
    """A number, or text like 'pi', '-pi/2', '1.5*pi', '3pi/2'; None if neither."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, str):
        m = _PI_RE.match(v)
        if m:
            k = m.group(1)
            factor = 1.0 if k in ("", "+") else -1.0 if k == "-" else float(k)
            den = float(m.group(2)) if m.group(2) else 1.0
            if den != 0:
                return factor * math.pi / den
    return None


def _angle(s: Section, k: str, default: Any) -> float | None:
    v = s.raw(k, default)
    if v is None:
        return None
    a = _parse_angle(v)
    if a is None:
        raise s.error(k, f"expected an angle in rad (a number or text like 'pi/2'), got {v!r}")
    return a


def _angles3(s: Section, k: str, default: Any) -> Vec3:
    v = s.raw(k, default)
    items = v if isinstance(v, (list, tuple)) else [v] * 3
    out = [_parse_angle(x) for x in items]
    if len(out) != 3 or any(a is None for a in out):
        raise s.error(k, f"expected 3 angles in rad (or one for all axes), got {v!r}")
    return tuple(out)  # type: ignore[return-value]


def _vec(s: Section, k: str, default: Any = None) -> Vec3 | None:
    if default is None and not s.has(k):
        s.raw(k, None)
        return None
    return tuple(s.vector(k, 3, default))  # type: ignore[return-value]


def _yaw_law(s: Section, allowed: tuple[str, ...]) -> YawLaw | None:
    v = s.raw("yaw", None)
    if v is None:
        return None
    if isinstance(v, str) and v in allowed:
        return YawLaw(v)
    a = _parse_angle(v)
    if a is None:
        modes = "".join(f" or {m}" for m in allowed)
        raise s.error("yaw", f"expected an angle in rad{modes}, got {v!r}")
    return YawLaw("fixed", a)


def _fixed_yaw(law: YawLaw | None, ctx: BuildContext) -> YawLaw:
    return law if law is not None else YawLaw("fixed", ctx.start.yaw)


# ----------------------------------------------------------------------------------------------
# Segment specs: validated parameters; build() places the segment after the previous one.


@dataclass(frozen=True)
class _Spec:
    section: Section  # kept to report build-time errors (needs the chain) with file and key
    name: str
    blend: float | None
    duration: float | None

    def error(self, k: str, rule: str) -> ConfigError:
        return self.section.error(k, rule)


@dataclass(frozen=True)
class HoldSpec(_Spec):
    position: Vec3 | None
    yaw: YawLaw | None

    def build(self, ctx: BuildContext) -> Segment:
        pos = self.position if self.position is not None else ctx.start.position
        return Hold(self.name, self.duration, pos, _fixed_yaw(self.yaw, ctx).value)


@dataclass(frozen=True)
class ExciteSpec(_Spec):
    position: Vec3 | None
    yaw: YawLaw | None
    axis: str
    amplitude: float
    width: float
    count: int
    gap: float
    chirp: tuple[float, float] | None

    def build(self, ctx: BuildContext) -> Segment:
        pos = self.position if self.position is not None else ctx.start.position
        return Excite(self.name, pos, _fixed_yaw(self.yaw, ctx).value, self.axis,
                      self.amplitude, self.width, self.count, self.gap, self.chirp)


@dataclass(frozen=True)
class LineSpec(_Spec):
    kind: str  # line | takeoff | land
    to: Vec3 | None
    by: Vec3 | None
    altitude: float | None
    speed: float
    accel: float
    yaw: YawLaw | None

    def build(self, ctx: BuildContext) -> Segment:
        p0 = ctx.start.position
        if self.kind == "line":
            end = self.to if self.to is not None else tuple(
                a + b for a, b in zip(p0, self.by, strict=True))
            if math.dist(end, p0) == 0.0:
                raise self.error("to" if self.to is not None else "by",
                                 "expected a move of non-zero length")
        else:
            z = ctx.home_z - self.altitude
            here = ctx.home_z - p0[2]
            if self.kind == "takeoff" and not z < p0[2]:
                raise self.error("altitude", f"expected above the segment's start ({here:g} m "
                                 f"above home), got {self.altitude:g}")
            if self.kind == "land" and not z > p0[2]:
                raise self.error("altitude", f"expected below the segment's start ({here:g} m "
                                 f"above home), got {self.altitude:g}")
            end = (p0[0], p0[1], z)
        seg = Line(self.name, p0, end, self.speed, self.accel, _fixed_yaw(self.yaw, ctx).value,
                   kind=self.kind)
        if self.duration is not None:
            if self.duration < seg.motion_time:
                raise self.error("duration", f"expected >= {seg.motion_time:.3f} s (the move "
                                 f"needs that at speed {self.speed:g}), got {self.duration:g}")
            seg.duration = self.duration
        return seg


@dataclass(frozen=True)
class CircleSpec(_Spec):
    radius: float
    period: float
    direction: int
    center: Vec3 | None
    phase: float
    clock: str
    yaw: YawLaw | None

    def build(self, ctx: BuildContext) -> Segment:
        off = ctx.t_start if self.clock == "mission" else 0.0
        w = self.direction * 2.0 * math.pi / self.period
        th0 = self.phase + w * off
        p0 = ctx.start.position
        center = self.center
        if center is None:  # start on the circle at th0
            center = (p0[0] - self.radius * math.cos(th0), p0[1] - self.radius * math.sin(th0),
                      p0[2])
        return Circle(self.name, self.duration, center, self.radius, self.period, self.direction,
                      self.phase, off, _fixed_yaw(self.yaw, ctx))


@dataclass(frozen=True)
class FigureEightSpec(_Spec):
    length: float
    width: float
    period: float
    heading: float
    center: Vec3 | None
    phase: float
    clock: str
    yaw: YawLaw | None

    def build(self, ctx: BuildContext) -> Segment:
        off = ctx.t_start if self.clock == "mission" else 0.0
        yaw = _fixed_yaw(self.yaw, ctx)
        seg = FigureEight(self.name, self.duration, (0.0, 0.0, 0.0), self.length, self.width,
                          self.period, self.heading, self.phase, off, yaw)
        if self.center is None:  # start on the curve at the segment's first instant
            p0, q = ctx.start.position, seg.sample(0.0).position
            seg.center = (p0[0] - q[0], p0[1] - q[1], p0[2])
        else:
            seg.center = self.center
        return seg


@dataclass(frozen=True)
class SinusoidSpec(_Spec):
    amplitude: Vec3
    frequency: Vec3
    phase: Vec3
    offset: Vec3 | None
    clock: str
    yaw: YawLaw | None

    def build(self, ctx: BuildContext) -> Segment:
        off = ctx.t_start if self.clock == "mission" else 0.0
        yaw = _fixed_yaw(self.yaw, ctx).value
        seg = Sinusoid(self.name, self.duration, (0.0, 0.0, 0.0), self.amplitude,
                       self.frequency, self.phase, off, yaw)
        if self.offset is None:  # start where the previous segment ended
            p0, q = ctx.start.position, seg.sample(0.0).position
            seg.offset = tuple(a - b for a, b in zip(p0, q, strict=True))
        else:
            seg.offset = self.offset
        return seg


# ----------------------------------------------------------------------------------------------
# Parsing


def _parse_segment(s: Section) -> _Spec:
    t = s.raw("type")
    t = _ALIASES.get(t, t) if isinstance(t, str) else t
    if t not in SEGMENT_TYPES:
        raise s.error("type", f"expected one of {', '.join(SEGMENT_TYPES)}, got {t!r}")
    name = s.string("name", t)
    blend = s.number("blend", None, positive=True) if s.has("blend") else s.raw("blend", None)
    movable = t in ("line", "takeoff", "land")
    if t == "excite":  # its length follows from count, width and gap
        s.check("duration", not s.has("duration"), "expected none: an excite segment lasts "
                "count (2 width + gap)")
        duration = None
    elif movable:
        duration = s.number("duration", positive=True) if s.has("duration") else None
        s.raw("duration", None)
    else:
        duration = s.number("duration", positive=True)
    common = dict(section=s, name=name, blend=blend, duration=duration)
    spec: _Spec
    if t == "hold":
        spec = HoldSpec(**common, position=_vec(s, "position"), yaw=_yaw_law(s, ()))
    elif t in ("line", "takeoff", "land"):
        defaults = {"line": (1.0, 1.0), "takeoff": (1.0, 1.0), "land": (0.5, 0.5)}[t]
        to = by = alt = None
        if t == "line":
            s.check("to", s.has("to") != s.has("by"), "expected exactly one of to or by")
            to, by = _vec(s, "to"), _vec(s, "by")
        elif t == "takeoff":
            alt = s.number("altitude")
        else:
            alt = s.number("altitude", 0.0)
        spec = LineSpec(**common, kind=t, to=to, by=by, altitude=alt,
                        speed=s.number("speed", defaults[0], positive=True),
                        accel=s.number("accel", defaults[1], positive=True),
                        yaw=_yaw_law(s, ()))
    elif t == "excite":
        axis = s.string("axis", choices=EXCITE_AXES)
        amp = s.number("amplitude", positive=True)
        s.check("amplitude", axis != "thrust" or amp < 0.5,
                f"expected a thrust fraction < 0.5, got {amp}")
        shape = s.string("shape", "doublet", choices=("doublet", "chirp"))
        chirp = None
        if shape == "chirp":
            f0 = s.number("f0", 1.0, positive=True)
            f1 = s.number("f1", 10.0, positive=True)
            s.check("f1", f1 > f0, f"expected f1 above f0 ({f0:g} Hz), got {f1:g}")
            chirp = (f0, f1)
        spec = ExciteSpec(**common, position=_vec(s, "position"), yaw=_yaw_law(s, ()),
                          axis=axis, amplitude=amp,
                          width=s.number("width", 0.15 if chirp is None else 5.0, positive=True),
                          count=int(s.number("count", 3, integer=True, min=1)),
                          gap=s.number("gap", 1.0, min=0.0), chirp=chirp)
    elif t == "circle":
        spec = CircleSpec(
            **common, radius=s.number("radius", positive=True),
            period=s.number("period", positive=True),
            direction=1 if s.string("direction", "cw", choices=("cw", "ccw")) == "cw" else -1,
            center=_vec(s, "center"), phase=_angle(s, "phase", 0.0),
            clock=s.string("clock", "segment", choices=CLOCKS),
            yaw=_yaw_law(s, ("tangent", "center")))
    elif t == "figure_eight":
        length = s.number("length", positive=True)
        spec = FigureEightSpec(
            **common, length=length, width=s.number("width", length / 2, positive=True),
            period=s.number("period", positive=True), heading=_angle(s, "heading", 0.0),
            center=_vec(s, "center"), phase=_angle(s, "phase", 0.0),
            clock=s.string("clock", "segment", choices=CLOCKS), yaw=_yaw_law(s, ("tangent",)))
    else:  # sinusoid
        freq = tuple(s.vector("frequency", 3, 1.0))
        s.check("frequency", all(f >= 0 for f in freq), f"expected rad/s >= 0, got {freq}")
        spec = SinusoidSpec(
            **common, amplitude=tuple(s.vector("amplitude", 3)), frequency=freq,
            phase=_angles3(s, "phase", 0.0), offset=_vec(s, "offset"),
            clock=s.string("clock", "segment", choices=CLOCKS), yaw=_yaw_law(s, ()))
    s.done()
    return spec


def parse_mission(path: str | Path) -> MissionSpec:
    """Validate a mission file into a MissionSpec (raises ConfigError with a one-line message)."""
    p = Path(path)
    s = Section.from_file(p)
    name = s.string("name", p.stem)
    description = s.string("description", "")
    frame = s.string("frame", choices=FRAMES)
    start_altitude = s.number("start_altitude", min=0.0)
    joins = s.string("joins", "smooth", choices=JOINS)
    blend = s.number("blend", 2.0, positive=True)
    seg_sections = s.sections("segments")
    segments = tuple(_parse_segment(seg) for seg in seg_sections)
    if joins == "exact":  # a blend time there would be silently unused: say so instead
        s.check("blend", not s.has("blend"), "only used with joins: smooth")
        for seg in seg_sections:
            seg.check("blend", not seg.has("blend"), "only used with joins: smooth")
    s.done()
    return MissionSpec(name, description, frame, start_altitude, joins, blend, segments, str(p))


def load_mission(path_or_name: str | Path) -> Mission:
    """Load a mission by path, or by bare name from missions/ (e.g. "hold_circle_hold").
    Relative missions come with origin (0, 0, 0); place them with Mission.with_origin()."""
    p = resolve(path_or_name, MISSIONS_DIR)
    return Mission(parse_mission(p))


def bundled_missions() -> list[Path]:
    """The mission files shipped in missions/, sorted by name."""
    return sorted(MISSIONS_DIR.glob("*.yaml"))
