"""Trajectory segments: closed-form position, velocity, acceleration and yaw references.

Every segment is evaluated at a local time tau in [0, duration] (s since the segment started)
and returns a `Sample`: position, velocity, acceleration (NED, m, m/s, m/s^2) and yaw, yaw rate,
yaw acceleration (rad, rad/s, rad/s^2). All derivatives are analytic (no finite differences).
Positions are in the mission frame (offsets from the mission origin); the sequencer adds the
origin. Plain `math` on floats: a sample costs a few microseconds, because the sequencer is
asked for one every 4 ms on the vehicle and >= 10,000 times per second in offline simulation.

Directions: angles in the horizontal plane are measured from north (x) towards east (y), so an
increasing angle turns clockwise seen from above ("cw"). The paper's circle of Section 6.4,
(cos(pi t/10), sin(pi t/10)), is therefore "cw".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from offboard.rotation import wrap_angle

Vec3 = tuple[float, float, float]
ZERO: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Sample:
    """One reference instant. position m, velocity m/s, acceleration m/s^2 (NED);
    yaw rad (not wrapped here; the sequencer wraps it), yaw_rate rad/s, yaw_accel rad/s^2;
    excitation: (p, q, r rad/s, thrust fraction) an Excite segment adds to the command, or None."""

    position: Vec3
    velocity: Vec3 = ZERO
    acceleration: Vec3 = ZERO
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_accel: float = 0.0
    excitation: tuple[float, float, float, float] | None = None


# ----------------------------------------------------------------------------------------------
# Yaw laws shared by the segments


@dataclass(frozen=True)
class YawLaw:
    """How a segment sets yaw: "fixed" at `value` rad, "tangent" (nose along the horizontal
    velocity), or "center" (nose towards the circle's centre; circle only)."""

    mode: str = "fixed"
    value: float = 0.0


def _tangent_yaw(v: Vec3, a: Vec3, j: Vec3, offset: float = 0.0) -> tuple[float, float, float]:
    """yaw = atan2(vy, vx) + offset and its first two time derivatives, from velocity v,
    acceleration a and jerk j (requires a non-zero horizontal speed)."""
    vx, vy = v[0], v[1]
    ax, ay = a[0], a[1]
    jx, jy = j[0], j[1]
    s2 = vx * vx + vy * vy
    num = vx * ay - vy * ax
    rate = num / s2
    accel = ((vx * jy - vy * jx) * s2 - num * 2.0 * (vx * ax + vy * ay)) / (s2 * s2)
    return math.atan2(vy, vx) + offset, rate, accel


# ----------------------------------------------------------------------------------------------
# Segments


class Segment:
    """Base class. Subclasses set `kind`, `duration` (s) and implement sample(tau)."""

    kind = "segment"

    def __init__(self, name: str, duration: float) -> None:
        self.name = name
        self.duration = float(duration)

    def sample(self, tau: float) -> Sample:  # pragma: no cover - abstract
        raise NotImplementedError

    def start(self) -> Sample:
        return self.sample(0.0)

    def end(self) -> Sample:
        return self.sample(self.duration)

    def describe(self) -> str:
        return f"{self.kind} {self.duration:g}s"


class Hold(Segment):
    """Hold `position` (mission frame) at a fixed yaw: x_r = const, zero velocity/acceleration."""

    kind = "hold"

    def __init__(self, name: str, duration: float, position: Vec3, yaw: float) -> None:
        super().__init__(name, duration)
        self._sample = Sample(tuple(float(c) for c in position), ZERO, ZERO, float(yaw))

    def sample(self, tau: float) -> Sample:
        return self._sample


#: the axes an Excite segment can excite: body rates p, q, r and the collective thrust
EXCITE_AXES = ("roll", "pitch", "yaw", "thrust")


class Excite(Segment):
    """Hold `position` at a fixed yaw while `count` doublets or chirps excite one axis (system
    identification, offboard.identify), each followed by `gap` s of rest. amplitude is rad/s
    of body rate for roll/pitch/yaw and a fraction of the commanded thrust for thrust.
    Doublet (chirp None): +amplitude for `width` s, -amplitude for `width` s; it has no net
    rate integral, so the attitude returns to level by itself; its spectrum peaks near
    0.37 / width Hz. Chirp ((f0, f1) Hz): amplitude sin(2 pi (f0 t + (f1 - f0) t^2 / 2 T))
    over T = `width` s, a linear sweep that spreads the same amplitude over every frequency
    from f0 to f1, so the motor lag and the delay (seen above ~5 Hz) get far more signal
    than a few doublets give; the tilt it leaves is at most about amplitude / (pi f0) rad."""

    kind = "excite"

    def __init__(self, name: str, position: Vec3, yaw: float, axis: str, amplitude: float,
                 width: float, count: int, gap: float,
                 chirp: tuple[float, float] | None = None) -> None:
        one = width if chirp is not None else 2.0 * width
        super().__init__(name, count * (one + gap))
        self._hold = Sample(tuple(float(c) for c in position), ZERO, ZERO, float(yaw))
        self.axis, self.amplitude, self.width, self.gap = axis, amplitude, width, gap
        self.chirp = chirp
        self._period = one + gap
        self._k = EXCITE_AXES.index(axis)

    def value(self, tau: float) -> float:
        """The excitation at local time tau s (rad/s or thrust fraction)."""
        phase = tau % self._period
        if self.chirp is not None:
            if phase >= self.width:
                return 0.0
            f0, f1 = self.chirp
            k = (f1 - f0) / self.width
            return self.amplitude * math.sin(2.0 * math.pi * (f0 * phase + 0.5 * k * phase ** 2))
        if phase < self.width:
            return self.amplitude
        if phase < 2.0 * self.width:
            return -self.amplitude
        return 0.0

    def sample(self, tau: float) -> Sample:
        e = [0.0, 0.0, 0.0, 0.0]
        e[self._k] = self.value(tau)
        h = self._hold
        return Sample(h.position, ZERO, ZERO, h.yaw, 0.0, 0.0, (e[0], e[1], e[2], e[3]))

    def describe(self) -> str:
        n = int(round(self.duration / self._period))
        what = "" if self.chirp is None else f" chirp {self.chirp[0]:g}-{self.chirp[1]:g} Hz"
        return f"excite {self.axis} {self.amplitude:g}{what} x{n} {self.duration:g}s"


def _ramp(tau: float, v: float, ta: float) -> tuple[float, float, float]:
    """Distance, speed, acceleration tau seconds into a smooth speed-up from 0 to v over ta.
    Speed follows the quintic smoothstep b(u) = 10u^3 - 15u^4 + 6u^5 (u = tau/ta), so the
    acceleration (and the jerk) are zero at both ends of the ramp: the joins to rest and to
    cruise are smooth. Distance covered by the full ramp = v ta / 2."""
    u = tau / ta
    u2 = u * u
    u3 = u2 * u
    dist = v * ta * u2 * u2 * (2.5 - 3.0 * u + u2)
    speed = v * u3 * (10.0 - 15.0 * u + 6.0 * u2)
    acc = v / ta * 30.0 * u2 * (1.0 - u) * (1.0 - u)
    return dist, speed, acc


class Line(Segment):
    """Straight move from `start` to `end` (mission frame), rest to rest: speed-up ramp, cruise
    at `speed` m/s, slow-down ramp; the ramps are quintic smoothsteps whose peak acceleration
    is `accel` m/s^2 (ramp time 1.875 speed / accel). If the distance is too short to reach
    `speed`, the cruise speed is lowered so that the peak acceleration stays `accel`. After the
    move (motion_time s) the reference rests at `end` until `duration`. Takeoff and land are
    vertical lines."""

    kind = "line"

    def __init__(self, name: str, start: Vec3, end: Vec3, speed: float, accel: float,
                 yaw: float, duration: float | None = None, kind: str | None = None) -> None:
        if kind is not None:
            self.kind = kind
        d = [e - s for s, e in zip(start, end, strict=True)]
        dist = math.sqrt(sum(c * c for c in d))
        self.start_pos = tuple(float(c) for c in start)
        self.end_pos = tuple(float(c) for c in end)
        self.distance = dist
        self.unit = tuple(c / dist for c in d) if dist > 0 else ZERO
        v = float(speed)
        ta = 1.875 * v / accel
        if dist < v * ta:  # no room for a cruise phase: lower the speed, keep the peak accel
            v = math.sqrt(dist * accel / 1.875)
            ta = 1.875 * v / accel
        self.cruise_speed = v
        self.ramp_time = ta
        self.cruise_time = dist / v - ta if v > 0 else 0.0
        self.motion_time = self.cruise_time + 2.0 * ta if dist > 0 else 0.0
        super().__init__(name, self.motion_time if duration is None else duration)
        self.yaw = float(yaw)

    def sample(self, tau: float) -> Sample:
        v, ta, tm = self.cruise_speed, self.ramp_time, self.motion_time
        if tau <= 0.0 or self.distance == 0.0:
            s, sd, sdd = 0.0, 0.0, 0.0
        elif tau >= tm:
            s, sd, sdd = self.distance, 0.0, 0.0
        elif tau < ta:
            s, sd, sdd = _ramp(tau, v, ta)
        elif tau <= ta + self.cruise_time:
            s, sd, sdd = 0.5 * v * ta + v * (tau - ta), v, 0.0
        else:  # slow-down ramp, mirror image of the speed-up ramp
            s, sd, sdd = _ramp(tm - tau, v, ta)
            s, sdd = self.distance - s, -sdd
        ux, uy, uz = self.unit
        p0 = self.start_pos
        return Sample((p0[0] + s * ux, p0[1] + s * uy, p0[2] + s * uz),
                      (sd * ux, sd * uy, sd * uz), (sdd * ux, sdd * uy, sdd * uz), self.yaw)

    def describe(self) -> str:
        return f"{self.kind} {self.distance:g}m {self.duration:.3g}s"


class Circle(Segment):
    """Horizontal circle: p = center + radius (cos th, sin th, 0), th = phase + dir w tc,
    w = 2 pi / period, dir = +1 for "cw" (north -> east, seen from above), -1 for "ccw".
    tc is the segment's clock: tau, or mission time (tau + t_start) when the mission uses the
    paper's formula literally (Section 6.4 writes cos(pi t / 10) with t the mission time)."""

    kind = "circle"

    def __init__(self, name: str, duration: float, center: Vec3, radius: float, period: float,
                 direction: int, phase: float, clock_offset: float, yaw: YawLaw) -> None:
        super().__init__(name, duration)
        self.center = tuple(float(c) for c in center)
        self.radius = float(radius)
        self.period = float(period)
        self.omega = direction * 2.0 * math.pi / period
        self.phase = float(phase)
        self.clock_offset = float(clock_offset)
        self.yaw = yaw

    def angle(self, tau: float) -> float:
        return self.phase + self.omega * (tau + self.clock_offset)

    def sample(self, tau: float) -> Sample:
        th = self.angle(tau)
        c, s = math.cos(th), math.sin(th)
        r, w = self.radius, self.omega
        cx, cy, cz = self.center
        pos = (cx + r * c, cy + r * s, cz)
        vel = (-r * w * s, r * w * c, 0.0)
        acc = (-r * w * w * c, -r * w * w * s, 0.0)
        mode = self.yaw.mode
        if mode == "fixed":
            return Sample(pos, vel, acc, self.yaw.value)
        # tangent: nose along velocity, th + dir pi/2; center: nose to the centre, th + pi
        yaw = th + (math.copysign(0.5 * math.pi, w) if mode == "tangent" else math.pi)
        return Sample(pos, vel, acc, yaw, w, 0.0)

    def describe(self) -> str:
        return f"circle r={self.radius:g}m T={self.period:g}s {self.duration:g}s"


class FigureEight(Segment):
    """Figure-eight (lemniscate of Gerono) in the horizontal plane, crossing point `center`:
    local (a sin th, b sin 2 th) with a = length/2, b = width/2, th = phase + w tc,
    w = 2 pi / period, rotated by `heading` (rad from north). One period traces both lobes."""

    kind = "figure_eight"

    def __init__(self, name: str, duration: float, center: Vec3, length: float, width: float,
                 period: float, heading: float, phase: float, clock_offset: float,
                 yaw: YawLaw) -> None:
        super().__init__(name, duration)
        self.center = tuple(float(c) for c in center)
        self.a = 0.5 * length
        self.b = 0.5 * width
        self.period = float(period)
        self.omega = 2.0 * math.pi / period
        self.ch, self.sh = math.cos(heading), math.sin(heading)
        self.phase = float(phase)
        self.clock_offset = float(clock_offset)
        self.yaw = yaw

    def _rot(self, x: float, y: float) -> tuple[float, float]:
        return self.ch * x - self.sh * y, self.sh * x + self.ch * y

    def sample(self, tau: float) -> Sample:
        w = self.omega
        th = self.phase + w * (tau + self.clock_offset)
        a, b = self.a, self.b
        s1, c1 = math.sin(th), math.cos(th)
        s2, c2 = math.sin(2.0 * th), math.cos(2.0 * th)
        # local coordinates and their derivatives (d/dt th = w)
        px, py = self._rot(a * s1, b * s2)
        vx, vy = self._rot(a * w * c1, 2.0 * b * w * c2)
        ax, ay = self._rot(-a * w * w * s1, -4.0 * b * w * w * s2)
        cx, cy, cz = self.center
        pos = (cx + px, cy + py, cz)
        vel = (vx, vy, 0.0)
        acc = (ax, ay, 0.0)
        if self.yaw.mode == "fixed":
            return Sample(pos, vel, acc, self.yaw.value)
        jx, jy = self._rot(-a * w ** 3 * c1, -8.0 * b * w ** 3 * c2)
        yaw, yr, ya = _tangent_yaw(vel, acc, (jx, jy, 0.0))
        return Sample(pos, vel, acc, yaw, yr, ya)

    def describe(self) -> str:
        return f"figure_eight {2 * self.a:g}x{2 * self.b:g}m T={self.period:g}s {self.duration:g}s"


class Sinusoid(Segment):
    """Per-axis sinusoid p_i = offset_i + A_i sin(w_i tc + phi_i) (Section 5's reference
    [5 sin t, 5 cos t, 5 sin t] is A = 5, w = 1 rad/s, phi = (0, pi/2, 0), offset 0)."""

    kind = "sinusoid"

    def __init__(self, name: str, duration: float, offset: Vec3, amplitude: Vec3,
                 frequency: Vec3, phase: Vec3, clock_offset: float, yaw: float) -> None:
        super().__init__(name, duration)
        self.offset = tuple(float(c) for c in offset)
        self.amplitude = tuple(float(c) for c in amplitude)
        self.frequency = tuple(float(c) for c in frequency)
        self.phase = tuple(float(c) for c in phase)
        self.clock_offset = float(clock_offset)
        self.yaw = float(yaw)

    def sample(self, tau: float) -> Sample:
        tc = tau + self.clock_offset
        p, v, a = [], [], []
        axes = zip(self.offset, self.amplitude, self.frequency, self.phase, strict=True)
        for o, amp, w, ph in axes:
            th = w * tc + ph
            s, c = math.sin(th), math.cos(th)
            p.append(o + amp * s)
            v.append(amp * w * c)
            a.append(-amp * w * w * s)
        return Sample(tuple(p), tuple(v), tuple(a), self.yaw)

    def describe(self) -> str:
        return f"sinusoid {self.duration:g}s"


# ----------------------------------------------------------------------------------------------
# Smooth joins


class Blend:
    """Quintic correction that removes a mismatch at a join over `time` s.

    At the start of a segment the reference is segment(tau) + c(tau), where each component of c
    is the quintic Hermite polynomial with c(0) = d0, c'(0) = d1, c''(0) = d2 (the previous
    segment's end minus this segment's start, in position, velocity and acceleration; yaw
    likewise, wrapped) and c = c' = c'' = 0 at tau = time. So the reference is continuous in
    position, velocity and acceleration across the join, and after `time` it is exactly the
    segment's own formula (a minimum-jerk style transfer, like a fifth-order spline)."""

    def __init__(self, time: float, d0: Vec3, d1: Vec3, d2: Vec3,
                 yaw: tuple[float, float, float]) -> None:
        self.time = float(time)
        self.d0, self.d1, self.d2 = d0, d1, d2
        self.yaw = yaw

    def weights(self, tau: float) -> tuple[tuple[float, float, float], ...]:
        """Basis values h0, T h1, T^2 h2 and their first two tau-derivatives at tau."""
        T = self.time
        s = tau / T
        s2 = s * s
        s3 = s2 * s
        s4 = s3 * s
        s5 = s4 * s
        h0 = (1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
              (-30.0 * s2 + 60.0 * s3 - 30.0 * s4) / T,
              (-60.0 * s + 180.0 * s2 - 120.0 * s3) / (T * T))
        h1 = (T * (s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5),
              1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4,
              (-36.0 * s + 96.0 * s2 - 60.0 * s3) / T)
        h2 = (T * T * (0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5),
              T * (s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4),
              1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3)
        return h0, h1, h2

    def apply(self, tau: float, smp: Sample) -> Sample:
        if tau >= self.time:
            return smp
        h0, h1, h2 = self.weights(tau)
        d0, d1, d2 = self.d0, self.d1, self.d2
        out = []
        for k in range(3):  # derivative order
            base = (smp.position, smp.velocity, smp.acceleration)[k]
            out.append(tuple(base[i] + d0[i] * h0[k] + d1[i] * h1[k] + d2[i] * h2[k]
                             for i in range(3)))
        y0, y1, y2 = self.yaw
        yaw = smp.yaw + y0 * h0[0] + y1 * h1[0] + y2 * h2[0]
        yr = smp.yaw_rate + y0 * h0[1] + y1 * h1[1] + y2 * h2[1]
        ya = smp.yaw_accel + y0 * h0[2] + y1 * h1[2] + y2 * h2[2]
        return Sample(out[0], out[1], out[2], yaw, yr, ya, smp.excitation)


def mismatch(prev: Sample, nxt: Sample) -> tuple[Vec3, Vec3, Vec3, tuple[float, float, float]]:
    """prev - nxt in position, velocity, acceleration, and (yaw wrapped, yaw rate, accel)."""
    d = tuple(tuple(a - b for a, b in zip(pa, pb, strict=True)) for pa, pb in
              ((prev.position, nxt.position), (prev.velocity, nxt.velocity),
               (prev.acceleration, nxt.acceleration)))
    dy = (wrap_angle(prev.yaw - nxt.yaw), prev.yaw_rate - nxt.yaw_rate,
          prev.yaw_accel - nxt.yaw_accel)
    return d[0], d[1], d[2], dy
