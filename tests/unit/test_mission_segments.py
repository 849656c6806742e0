"""Every segment's velocity / acceleration / yaw rates are the derivatives of its position / yaw
(central finite differences here, in the test only)."""

import math

import numpy as np
import pytest

from offboard.mission.segments import (
    Blend,
    Circle,
    FigureEight,
    Hold,
    Line,
    Sample,
    Sinusoid,
    YawLaw,
)

H = 1e-5


def _arr(s: Sample) -> tuple[np.ndarray, ...]:
    return (np.array(s.position), np.array(s.velocity), np.array(s.acceleration),
            np.array([s.yaw, s.yaw_rate, s.yaw_accel]))


def assert_derivatives(seg, times):
    for t in times:
        p0, v0, a0, y0 = _arr(seg.sample(t))
        pm, vm, am, ym = _arr(seg.sample(t - H))
        pp, vp, ap, yp = _arr(seg.sample(t + H))
        scale = 1.0 + np.abs(v0).max() + np.abs(a0).max()
        np.testing.assert_allclose((pp - pm) / (2 * H), v0, atol=1e-5 * scale, err_msg=f"v t={t}")
        np.testing.assert_allclose((vp - vm) / (2 * H), a0, atol=1e-5 * scale, err_msg=f"a t={t}")
        dyaw = math.remainder(yp[0] - ym[0], 2 * math.pi) / (2 * H)
        assert abs(dyaw - y0[1]) < 1e-5 * (1 + abs(y0[1])), f"yaw t={t}"
        assert abs((yp[1] - ym[1]) / (2 * H) - y0[2]) < 1e-4 * (1 + abs(y0[2])), f"yaw' t={t}"


def test_hold_is_constant():
    seg = Hold("h", 5.0, (1.0, 2.0, -3.0), 0.5)
    assert seg.sample(0.0) == seg.sample(4.9) == Sample((1.0, 2.0, -3.0), yaw=0.5)


@pytest.mark.parametrize("yaw", [YawLaw("fixed", 0.3), YawLaw("tangent"), YawLaw("center")])
@pytest.mark.parametrize("direction", [1, -1])
def test_circle(yaw, direction):
    seg = Circle("c", 40.0, (1.0, -2.0, -5.0), 2.5, 20.0, direction, 0.7, 15.0, yaw)
    assert_derivatives(seg, np.linspace(0.1, 39.9, 23))
    for t in (0.0, 3.0, 11.0):  # radius and centripetal acceleration
        p, v, a, _ = _arr(seg.sample(t))
        assert abs(np.linalg.norm(p - seg.center) - 2.5) < 1e-12
        assert abs(np.linalg.norm(a) - 2.5 * (2 * math.pi / 20) ** 2) < 1e-12
    if yaw.mode == "tangent":
        s = seg.sample(2.0)
        assert abs(math.remainder(s.yaw - math.atan2(s.velocity[1], s.velocity[0]), 2 * math.pi))\
            < 1e-12


def test_circle_direction_cw_is_north_to_east():
    seg = Circle("c", 20.0, (0.0, 0.0, 0.0), 1.0, 20.0, 1, 0.0, 0.0, YawLaw())
    assert seg.sample(0.0).velocity[1] > 0  # at north, moving east: clockwise from above


@pytest.mark.parametrize("yaw", [YawLaw("fixed", -1.0), YawLaw("tangent")])
def test_figure_eight(yaw):
    seg = FigureEight("f", 40.0, (0.0, 1.0, -3.0), 6.0, 3.0, 20.0, 0.4, 0.2, 0.0, yaw)
    assert_derivatives(seg, np.linspace(0.1, 39.9, 31))
    pts = np.array([seg.sample(t).position for t in np.linspace(0, 20, 401)])
    local = pts[:, :2] - np.array([0.0, 1.0])
    c, s = math.cos(0.4), math.sin(0.4)
    along = local @ np.array([c, s])
    across = local @ np.array([-s, c])
    assert abs(np.abs(along).max() - 3.0) < 1e-3 and abs(np.abs(across).max() - 1.5) < 1e-3


def test_sinusoid():
    seg = Sinusoid("s", 20.0, (0.0, 1.0, 2.0), (5.0, 5.0, 5.0), (1.0, 2.0, 0.5),
                   (0.0, math.pi / 2, 1.0), 3.0, 0.0)
    assert_derivatives(seg, np.linspace(0.1, 19.9, 17))


@pytest.mark.parametrize("dist,speed,accel", [(4.0, 1.0, 0.8), (0.3, 2.0, 1.0), (10.0, 3.0, 2.5)])
def test_line(dist, speed, accel):
    start, unit = np.array([1.0, -1.0, -2.0]), np.array([2.0, -1.0, 2.0]) / 3.0
    end = start + dist * unit
    seg = Line("l", tuple(start), tuple(end), speed, accel, 0.0)
    tm = seg.motion_time
    assert_derivatives(seg, np.linspace(0.01, tm - 0.01, 41))
    ts = np.linspace(0.0, tm, 2001)
    v = np.array([np.linalg.norm(seg.sample(t).velocity) for t in ts])
    a = np.array([np.linalg.norm(seg.sample(t).acceleration) for t in ts])
    assert v.max() <= speed + 1e-9 and a.max() <= accel * (1 + 1e-6)
    assert abs(a.max() - accel) < 0.01 * accel  # the peak acceleration is the one asked for
    np.testing.assert_allclose(seg.sample(tm).position, end, atol=1e-12)
    np.testing.assert_allclose(seg.sample(0.0).position, start, atol=1e-12)
    for t in (0.0, tm, tm + 1.0):  # rest to rest
        assert not np.any(seg.sample(t).velocity) and not np.any(seg.sample(t).acceleration)


def test_blend_matches_the_join_and_vanishes():
    target = Circle("c", 40.0, (0.0, 2.5, 0.0), 2.5, 20.0, 1, 1.5 * math.pi, 0.0, YawLaw())
    b = Blend(3.0, (0.1, -0.2, 0.3), (0.5, -0.4, 0.2), (0.05, 0.1, -0.3), (0.4, -0.1, 0.02))
    s0 = b.apply(0.0, target.sample(0.0))
    t0 = target.sample(0.0)
    np.testing.assert_allclose(np.array(s0.position) - t0.position, b.d0, atol=1e-14)
    np.testing.assert_allclose(np.array(s0.velocity) - t0.velocity, b.d1, atol=1e-14)
    np.testing.assert_allclose(np.array(s0.acceleration) - t0.acceleration, b.d2, atol=1e-14)
    assert np.allclose([s0.yaw - t0.yaw, s0.yaw_rate - t0.yaw_rate, s0.yaw_accel - t0.yaw_accel],
                       b.yaw)
    for tau in (3.0 - 1e-9, 3.0, 5.0):  # gone (with its derivatives) at the end of the blend
        s, t = b.apply(tau, target.sample(tau)), target.sample(tau)
        for x, y in zip(_arr(s), _arr(t), strict=True):
            np.testing.assert_allclose(x, y, atol=1e-9)

    class Blended:
        def sample(self, tau):
            return b.apply(tau, target.sample(tau))

    assert_derivatives(Blended(), np.linspace(0.01, 2.99, 23))
