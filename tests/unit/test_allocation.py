"""Mixer (28), its inverse, saturation priority, PWM polynomial and MAVLink normalisation."""

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.allocation import PAPER_PWM, Mixer, Normalizer, pwm_polynomial


@pytest.fixture(scope="module")
def hw():
    return load_airframe("paper_hw")


@pytest.fixture(scope="module")
def mixer(hw):
    return Mixer(hw)


def test_pure_thrust_gives_equal_rotors(mixer):
    f = mixer.wrench_to_rotors(10.0, [0, 0, 0])
    assert np.allclose(f, 2.5)


def test_pure_roll_torque_pattern(mixer):
    u2 = 0.2
    f = mixer.wrench_to_rotors(0.0, [u2, 0, 0], saturate=False)
    a = u2 / (4 * 0.153)
    # rotors 1 (front-right) and 4 (rear-right) lose thrust, 2 and 3 (left side) gain:
    # positive roll (right side down) in FRD.
    assert np.allclose(f, [-a, a, a, -a])


def test_rotor1_is_equation_28_as_printed(mixer):
    u1, u2, u3, u4 = 12.0, 0.1, -0.2, 0.05
    f = mixer.wrench_to_rotors(u1, [u2, u3, u4], saturate=False)
    d, c = 0.153, 0.1
    assert f[0] == pytest.approx(u1 / 4 - u2 / (4 * d) + u3 / (4 * d) + u4 / (4 * c))


def test_pitch_and_yaw_patterns(mixer):
    f = mixer.wrench_to_rotors(0.0, [0, 0.2, 0], saturate=False)
    assert np.all(f[[0, 2]] > 0) and np.all(f[[1, 3]] < 0)  # front rotors up: nose up
    f = mixer.wrench_to_rotors(0.0, [0, 0, 0.1], saturate=False)
    assert np.all(f[:2] > 0) and np.all(f[2:] < 0)  # CCW rotors 1, 2 give +yaw


def test_round_trip_exact(mixer):
    rng = np.random.default_rng(1)
    for _ in range(50):
        u1 = rng.uniform(0, 30)
        tau = rng.normal(0, 0.5, 3)
        t, tq = mixer.rotors_to_wrench(mixer.wrench_to_rotors(u1, tau, saturate=False))
        assert t == pytest.approx(u1)
        assert np.allclose(tq, tau)
        f = rng.uniform(0, 9, 4)
        assert np.allclose(mixer.wrench_to_rotors(*mixer.rotors_to_wrench(f), saturate=False), f)


def test_geometry_matches_moment_arms(mixer):
    # Torque from rotor forces computed directly from r x F and spin reaction.
    pos = np.array([[1, 1], [-1, -1], [1, -1], [-1, 1]]) * 0.153
    spin = np.array([1, 1, -1, -1])
    f = np.array([1.0, 2.0, 3.0, 4.0])
    tau = np.zeros(3)
    for (x, y), fi, s in zip(pos, f, spin, strict=True):
        tau += np.cross([x, y, 0.0], [0, 0, -fi]) + [0, 0, s * 0.1 * fi]
    _, tq = mixer.rotors_to_wrench(f)
    assert np.allclose(tq, tau)


def test_saturation_identity_inside_limits(mixer, hw):
    u1, tau = hw.mass * hw.g, np.array([0.3, -0.2, 0.1])
    assert np.allclose(mixer.wrench_to_rotors(u1, tau), mixer.wrench_to_rotors(u1, tau, False))


def test_saturation_keeps_roll_pitch_and_gives_up_yaw(mixer, hw):
    u1 = hw.mass * hw.g
    tau = np.array([1.0, 0.5, 1.0])  # roll/pitch fit at hover, yaw on top does not
    f = mixer.wrench_to_rotors(u1, tau)
    assert np.all(f >= hw.rotor_min_thrust - 1e-12) and np.all(f <= hw.rotor_max_thrust + 1e-12)
    t, tq = mixer.rotors_to_wrench(f)
    assert np.allclose(tq[:2], tau[:2])         # roll/pitch preserved
    assert t == pytest.approx(u1)               # collective preserved
    assert 0 <= tq[2] < tau[2]                  # yaw reduced, same sign


def test_saturation_shifts_collective_before_roll_pitch(mixer, hw):
    tau = np.array([2.0, 0.0, 0.0])  # needs +-3.27 N differential
    f = mixer.wrench_to_rotors(0.5, tau)  # collective far too low for that
    t, tq = mixer.rotors_to_wrench(f)
    assert np.allclose(tq, tau)
    assert t > 0.5
    assert np.min(f) == pytest.approx(hw.rotor_min_thrust)


def test_saturation_scales_roll_pitch_when_range_exceeded(mixer, hw):
    tau = np.array([10.0, 5.0, 0.0])
    f = mixer.wrench_to_rotors(hw.mass * hw.g, tau)
    _, tq = mixer.rotors_to_wrench(f)
    assert np.all(f >= -1e-12) and np.all(f <= hw.rotor_max_thrust + 1e-12)
    assert tq[0] / tq[1] == pytest.approx(2.0)  # direction kept
    assert np.max(f) - np.min(f) == pytest.approx(hw.rotor_max_thrust)


def test_pwm_as_printed(mixer):
    assert PAPER_PWM == (2.269e-7, -3.5e-3, 2.598e-3, 9.676e3)
    assert mixer.pwm(0.0) == pytest.approx(9676.0)
    f = 2.0
    expect = 2.269e-7 * 8 - 3.5e-3 * 4 + 2.598e-3 * 2 + 9.676e3
    assert mixer.pwm(f) == pytest.approx(expect)
    assert np.allclose(pwm_polynomial([0, 1], (1, 2, 3, 4)), [4, 10])


def test_pwm_missing_coefficients():
    sim = load_airframe("paper_sim")
    with pytest.raises(ValueError, match="pwm"):
        Mixer(sim).pwm(1.0)


def test_normalizer_scale(hw):
    n = Normalizer(hw)
    f_h = hw.mass * hw.g / 4
    assert np.allclose(n.torque_scale, 4 * f_h * np.array([0.153, 0.153, 0.1]))
    assert n.thrust_to_normalized(hw.mass * hw.g) == pytest.approx(hw.hover_thrust)
    assert n.normalized_to_thrust(1.0) == pytest.approx(36.0)


def test_normalizer_round_trip_and_clamp(hw):
    n = Normalizer(hw)
    u1, tau = 14.0, np.array([0.4, -0.3, 0.2])
    c = n.to_actuator(u1, tau)
    assert np.all(np.abs(c[:3]) <= 1) and 0 <= c[3] <= 1
    t, tq = n.from_actuator(c)
    assert t == pytest.approx(u1) and np.allclose(tq, tau)
    t2, tq2 = n.from_actuator(*c)
    assert t2 == t and np.allclose(tq2, tq)
    c = n.to_actuator(100.0, [100.0, -100.0, 0.0])
    assert np.allclose(c, [1, -1, 0, 1])
    assert n.to_actuator(-5.0, [0, 0, 0])[3] == 0.0
    t, tq = n.from_actuator([2.0, -3.0, 0.5, 1.5])
    assert t == pytest.approx(36.0) and np.allclose(tq, n.torque_scale * [1, -1, 0.5])


def test_normalized_full_roll_is_achievable_at_hover(hw):
    n, m = Normalizer(hw), Mixer(hw)
    thrust, tau = n.from_actuator([1.0, 0.0, 0.0, hw.hover_thrust])
    f = m.wrench_to_rotors(thrust, tau)
    _, tq = m.rotors_to_wrench(f)
    assert np.allclose(tq, tau)


def test_normalizer_passes_nan_through_for_the_safety_checks(hw):
    n = Normalizer(hw)
    c = n.to_actuator(float("nan"), [0.1, float("nan"), 0.0])
    assert np.isnan(c[1]) and np.isnan(c[3]) and np.isfinite(c[0])
    t, tq = n.from_actuator([0.0, 0.0, float("nan"), 0.5])
    assert np.isnan(tq[2]) and t == pytest.approx(18.0)


def test_saturated_mix_matches_array_reference(mixer, hw):
    """The scalar fast path against a direct numpy statement of the same priority rules."""
    rng = np.random.default_rng(7)
    lo, hi = hw.rotor_min_thrust, hw.rotor_max_thrust
    for _ in range(300):
        u1, tau = rng.uniform(-5, 45), rng.normal(0, 1.5, 3)
        rp = mixer.wrench_to_rotors(0.0, [tau[0], tau[1], 0.0], saturate=False)
        yaw = mixer.wrench_to_rotors(0.0, [0.0, 0.0, tau[2]], saturate=False)
        if np.ptp(rp) > hi - lo:
            rp = rp * (hi - lo) / np.ptp(rp)
        base = np.clip(u1 / 4, lo - rp.min(), hi - rp.max())
        f = base + rp
        ks = [((hi if y > 0 else lo) - fi) / y for fi, y in zip(f, yaw, strict=True)
              if y != 0 and not lo <= fi + y <= hi]
        k = min([1.0, *ks])
        expect = np.clip(f + k * yaw, lo, hi)
        got = mixer.wrench_to_rotors(u1, tau)
        assert np.allclose(got, expect, atol=1e-12)
        assert np.all(got >= lo) and np.all(got <= hi)
