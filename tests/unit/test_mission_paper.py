"""The paper's two references, checked against the formulas as printed."""

import math

import numpy as np
import pytest

from offboard.mission import load_mission

W = math.pi / 10  # Section 6.4: pi t / 10


def paper_64(t: float, x0: np.ndarray) -> np.ndarray:
    """Section 6.4 as printed: hold x_init for t < 15, circle for 15 <= t < 55, hold after."""
    if 15.0 <= t < 55.0:
        return x0 + np.array([2.5 * math.cos(W * t), 2.5 * math.sin(W * t), 0.0])
    return x0.copy()


@pytest.mark.parametrize("t", [0.0, 14.99, 15.0, 30.0, 55.0, 60.0])
def test_hold_circle_hold_is_literal(t):
    x0 = np.array([3.0, -7.0, -5.0])
    m = load_mission("hold_circle_hold").with_origin(x0, 0.4)
    r = m.reference(t)
    np.testing.assert_allclose(r.position, paper_64(t, x0), atol=1e-12)
    assert r.yaw == 0.0 and r.yaw_rate == 0.0  # psi_r = 0, not the start heading
    if 15.0 <= t < 55.0:
        v = 2.5 * W * np.array([-math.sin(W * t), math.cos(W * t), 0.0])
        a = -2.5 * W * W * np.array([math.cos(W * t), math.sin(W * t), 0.0])
        np.testing.assert_allclose(r.velocity, v, atol=1e-12)
        np.testing.assert_allclose(r.acceleration, a, atol=1e-12)
    else:
        assert not r.velocity.any() and not r.acceleration.any()


def test_hold_circle_hold_keeps_the_paper_jump():
    m = load_mission("hold_circle_hold")
    jump = m.reference(15.0).position - m.reference(15.0 - 1e-9).position
    np.testing.assert_allclose(jump, [0.0, -2.5, 0.0], atol=1e-6)
    back = m.reference(55.0).position - m.reference(55.0 - 1e-9).position
    np.testing.assert_allclose(back, [0.0, 2.5, 0.0], atol=1e-6)
    assert m.duration == 70.0 and m.frame == "relative" and m.start_altitude == 5.0
    assert [m.segment_at(t) for t in (0, 15, 54.9, 55, 69.9)] == \
        ["hold", "circle", "circle", "hold_end", "hold_end"]


def test_paper_sim_reference():
    m = load_mission("paper_sim")
    assert m.frame == "absolute" and m.duration == 20.0
    for t in np.linspace(0.0, 19.9, 37):
        r = m.reference(t)
        s, c = math.sin(t), math.cos(t)
        np.testing.assert_allclose(r.position, [5 * s, 5 * c, 5 * s], atol=1e-12)
        np.testing.assert_allclose(r.velocity, [5 * c, -5 * s, 5 * c], atol=1e-12)
        np.testing.assert_allclose(r.acceleration, [-5 * s, -5 * c, -5 * s], atol=1e-12)
        assert r.yaw == 0.0
    # absolute missions ignore the origin
    r = m.with_origin([10.0, 10.0, -3.0], 1.0).reference(1.0)
    np.testing.assert_allclose(r.position, [5 * math.sin(1), 5 * math.cos(1), 5 * math.sin(1)])


def test_with_origin_shifts_positions_only():
    m = load_mission("hold_circle_hold")
    o = np.array([1.5, 2.5, -4.0])
    shifted = m.with_origin(o, 0.0)
    for t in (-1.0, 0.0, 7.0, 15.0, 22.2, 54.0, 56.0, 80.0):
        a, b = m.reference(t), shifted.reference(t)
        np.testing.assert_allclose(b.position - a.position, o, atol=1e-12)
        np.testing.assert_array_equal(b.velocity, a.velocity)
        np.testing.assert_array_equal(b.acceleration, a.acceleration)
        assert (b.yaw, b.yaw_rate, b.yaw_accel) == (a.yaw, a.yaw_rate, a.yaw_accel)
    assert m.reference(1.0).position.tolist() == [0.0, 0.0, 0.0]  # original is unchanged
