"""Sequencer: smooth joins are continuous, the clamp outside [0, duration], segment_at, speed."""

import math
import time

import numpy as np
import pytest

from offboard.mission import bundled_missions, load_mission
from offboard.types import Reference

SMOOTH = ["hold_circle_hold_smooth", "square", "figure_eight", "takeoff_hold_land"]


def _state(m, t):
    r = m.reference(t)
    return r.position, r.velocity, r.acceleration, r.yaw, r.yaw_rate


@pytest.mark.parametrize("name", SMOOTH)
def test_smooth_missions_are_continuous_at_every_join(name):
    m = load_mission(name).with_origin([2.0, -3.0, -4.0], 0.7)
    joins = [s.t_start for s in m.segments[1:]]
    assert joins, "needs at least one join"
    for tj in [0.0, *joins]:  # 0: a relative mission starts at rest at the origin, yaw0
        if tj == 0.0:
            p, v, a, y, yr = np.array([2.0, -3.0, -4.0]), np.zeros(3), np.zeros(3), 0.7, 0.0
        else:
            p, v, a, y, yr = _state(m, tj - 1e-9)
        q, w, b, z, zr = _state(m, tj)
        np.testing.assert_allclose(q, p, atol=1e-6, err_msg=f"{name} position at {tj}")
        np.testing.assert_allclose(w, v, atol=1e-6, err_msg=f"{name} velocity at {tj}")
        np.testing.assert_allclose(b, a, atol=1e-5, err_msg=f"{name} acceleration at {tj}")
        assert abs(math.remainder(z - y, 2 * math.pi)) < 1e-6 and abs(zr - yr) < 1e-6


@pytest.mark.parametrize("name", SMOOTH)
def test_smooth_missions_have_no_steps_anywhere(name):
    m = load_mission(name)
    ts = np.arange(0.0, m.duration, 0.004)
    pos = np.array([m.reference(t).position for t in ts])
    vel = np.array([m.reference(t).velocity for t in ts])
    # 4 ms apart: a step would show as a jump far above speed * dt / accel * dt
    assert np.abs(np.diff(pos, axis=0)).max() < 0.01
    assert np.abs(np.diff(vel, axis=0)).max() < 0.01
    # velocity is the derivative of position over the whole mission, blends included
    fd = np.gradient(pos, ts, axis=0)
    np.testing.assert_allclose(fd[1:-1], vel[1:-1], atol=2e-3)


def test_smooth_variant_passes_through_x_init_without_the_jump():
    m = load_mission("hold_circle_hold_smooth")
    for t in (0.0, 15.0, 35.0, 55.0, 60.0, 69.0):
        np.testing.assert_allclose(m.reference(t).position, 0.0, atol=1e-9)
    # after the 3 s blend it is exactly a 2.5 m, 20 s circle through x_init
    for t in (20.0, 27.5, 45.0):
        r = m.reference(t)
        assert abs(np.linalg.norm(r.position - [0.0, 2.5, 0.0]) - 2.5) < 1e-9
        assert abs(np.linalg.norm(r.velocity) - 2.5 * math.pi / 10) < 1e-9
    assert m.reference(17.0).yaw == 0.0


def test_outside_the_mission_the_reference_rests():
    m = load_mission("figure_eight").with_origin([1.0, 1.0, -3.0])
    before, after = m.reference(-5.0), m.reference(m.duration + 10.0)
    np.testing.assert_allclose(before.position, [1.0, 1.0, -3.0])
    np.testing.assert_allclose(after.position, m.reference(m.duration - 1e-9).position, atol=1e-6)
    for r in (before, after, m.reference(float("nan"))):
        assert not r.velocity.any() and not r.acceleration.any() and r.yaw_rate == 0.0
        assert np.all(np.isfinite(r.position))
    after.position[0] = 99.0  # callers get their own copy
    assert m.reference(m.duration + 1).position[0] != 99.0
    assert m.segment_at(-1.0) == m.segments[0].name
    assert m.segment_at(1e9) == m.segments[-1].name


def test_yaw0_only_fills_segments_without_yaw_and_yaw_is_wrapped():
    sq = load_mission("square").with_origin([0, 0, 0], 3.0)
    assert all(abs(sq.reference(t).yaw - 3.0) < 1e-12 for t in (0.0, 10.0, 30.0))
    sq = load_mission("square").with_origin([0, 0, 0], 3.5)
    assert abs(sq.reference(5.0).yaw - (3.5 - 2 * math.pi)) < 1e-12  # wrapped to [-pi, pi)
    hch = load_mission("hold_circle_hold").with_origin([0, 0, 0], 1.0)
    assert hch.reference(0.0).yaw == 0.0  # the paper's psi_r = 0 wins over yaw0


def test_takeoff_and_land_heights_are_above_home():
    m = load_mission("takeoff_hold_land").with_origin([0.0, 0.0, -1.0])  # app took off to 1 m
    kinds = {s.kind: s for s in m.segments}
    climb_end = kinds["takeoff"].t_end
    np.testing.assert_allclose(m.reference(climb_end).position, [0.0, 0.0, -3.0], atol=1e-12)
    np.testing.assert_allclose(m.reference(m.duration).position, [0.0, 0.0, -0.5], atol=1e-12)


def test_every_bundled_mission_loads():
    names = {load_mission(p).name for p in bundled_missions()}
    assert {"hold_circle_hold", "hold_circle_hold_smooth", "paper_sim", "square",
            "figure_eight", "takeoff_hold_land"} <= names


def test_reference_is_cheap():
    """reference() costs a small multiple of building the Reference it returns (the absolute
    per-call time is in `offboard bench`, components_us.reference)."""
    m = load_mission("hold_circle_hold_smooth").with_origin([1.0, 2.0, -5.0], 0.3)
    ts = [float(t) for t in np.linspace(0.0, 70.0, 4000)]

    def per_call(fn) -> float:
        t0 = time.perf_counter()
        for t in ts:
            fn(t)
        return (time.perf_counter() - t0) / len(ts)

    def known(t):  # the least reference() must do: three vectors into one Reference
        return Reference(position=np.array([t, 2.0, -5.0]), velocity=np.array([0.0, t, 0.0]),
                         acceleration=np.array([0.0, 0.0, t]), yaw=t)

    ref, base = [], []
    for _ in range(5):  # interleaved, best of 5: a burst of load hits one pass, not the ratio
        ref.append(per_call(m.reference))
        base.append(per_call(known))
    ratio = min(ref) / min(base)
    # bound: same-run ratio, measured 2-3x idle and with 2 CPU hogs
    assert ratio < 8.0, f"reference() {min(ref) * 1e6:.1f} us = {ratio:.1f}x a bare Reference"


def test_tangent_yaw_wraps_but_its_rate_is_continuous(tmp_path):
    f = tmp_path / "spin.yaml"
    f.write_text("frame: relative\nstart_altitude: 2\njoins: exact\nsegments:\n"
                 "  - {type: circle, duration: 25, radius: 2, period: 10, yaw: tangent}\n")
    m = load_mission(f)
    ts = np.arange(0.0, 25.0, 0.01)
    yaw = np.array([m.reference(t).yaw for t in ts])
    rate = np.array([m.reference(t).yaw_rate for t in ts])
    assert yaw.min() >= -math.pi and yaw.max() < math.pi
    np.testing.assert_allclose(rate, 2 * math.pi / 10)
    np.testing.assert_allclose(np.diff(np.unwrap(yaw)) / 0.01, 2 * math.pi / 10, rtol=1e-9)
    r = m.reference(3.0)  # nose along the velocity
    assert abs(math.remainder(r.yaw - math.atan2(r.velocity[1], r.velocity[0]), 2 * math.pi)) \
        < 1e-12


def test_absolute_smooth_mission_starts_on_its_formula(tmp_path):
    f = tmp_path / "abs.yaml"
    f.write_text("frame: absolute\nstart_altitude: 0\nsegments:\n"
                 "  - {type: sinusoid, duration: 10, amplitude: 2, offset: [0, 0, -3]}\n"
                 "  - {type: hold, duration: 5, position: [0, 0, -3]}\n")
    m = load_mission(f)
    r = m.reference(0.0)  # no blend from "rest at the origin": the vehicle may be anywhere
    np.testing.assert_allclose(r.position, [0.0, 0.0, -3.0])
    np.testing.assert_allclose(r.velocity, [2.0, 2.0, 2.0])
    # the second join is blended: continuous position and velocity at t = 10
    a, b = m.reference(10.0 - 1e-9), m.reference(10.0)
    np.testing.assert_allclose(b.position, a.position, atol=1e-6)
    np.testing.assert_allclose(b.velocity, a.velocity, atol=1e-6)
    np.testing.assert_allclose(m.reference(14.0).position, [0.0, 0.0, -3.0], atol=1e-12)


def test_with_origin_rejects_non_finite_and_accepts_column_vectors():
    m = load_mission("hold_circle_hold")
    with pytest.raises(ValueError, match="finite"):
        m.with_origin([0.0, float("nan"), 0.0], 0.0)
    with pytest.raises(ValueError, match="finite"):
        m.with_origin([0.0, 0.0, 0.0], float("inf"))
    r = m.with_origin(np.array([[1.0], [2.0], [3.0]]), np.float64(0.1)).reference(0.0)
    np.testing.assert_allclose(r.position, [1.0, 2.0, 3.0])
