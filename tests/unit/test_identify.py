"""offboard.identify on synthetic flights with known answers: a rate axis flown in closed loop
(PX4-like P+D rate loop, doublets on the rate setpoint, first-order motors, a dead time, gyro
noise) and the collective thrust (curved thrust model, steps, accelerometer noise). The fits
must recover what the simulation used, and refuse a window without excitation."""

from __future__ import annotations

import numpy as np
import pytest

from offboard.identify.fit import (
    NotExcited,
    butterworth2,
    first_order_lag,
    fit_rate_axis,
    fit_thrust,
)

H = 0.002  # s, the fit grid


def _doublets(t: np.ndarray, amp: float, width: float, period: float) -> np.ndarray:
    ph = t % period
    return np.where(ph < width, amp, np.where(ph < 2 * width, -amp, 0.0))


class _Biquad:
    """Second-order Butterworth low-pass, one sample at a time (bilinear, prewarped: the
    textbook form, written apart from offboard.identify.fit.butterworth2 to check it)."""

    def __init__(self, cutoff: float):
        wc = np.tan(np.pi * cutoff * H)
        q = 1 + np.sqrt(2) * wc + wc * wc
        self.b = np.array([1.0, 2.0, 1.0]) * wc * wc / q
        self.a = np.array([2 * (wc * wc - 1), 1 - np.sqrt(2) * wc + wc * wc]) / q
        self.x = [0.0, 0.0]
        self.y = [0.0, 0.0]

    def __call__(self, v: float) -> float:
        out = (self.b[0] * v + self.b[1] * self.x[0] + self.b[2] * self.x[1]
               - self.a[0] * self.y[0] - self.a[1] * self.y[1])
        self.x = [v, self.x[0]]
        self.y = [out, self.y[0]]
        return out


def _rate_flight(a=85.0, b=0.3, tau=0.08, delay=0.010, noise=0.03, amp=1.5, seed=1, T=20.0,
                 gyro_cutoff=None, gains=(0.15, 0.003)):
    """A rate axis in closed loop at 500 Hz: u = P (w_sp - w) - D w', w' = a m - b w. With
    gyro_cutoff (Hz) the rate the loop sees and the log records is the noisy gyro through
    that second-order low-pass, as PX4's vehicle_angular_velocity."""
    rng = np.random.default_rng(seed)
    n = int(T / H)
    t = np.arange(n) * H
    wsp = _doublets(t, amp, 0.15, 1.3)
    u = np.zeros(n)
    w = np.zeros(n)
    logged = np.zeros(n)
    m = 0.0
    nd = int(round(delay / H))
    wm = 0.0
    lp = _Biquad(gyro_cutoff) if gyro_cutoff else None
    for k in range(1, n):
        ud = u[k - 1 - nd] if k - 1 - nd >= 0 else 0.0
        m += (1 - np.exp(-H / tau)) * (ud - m)
        w[k] = w[k - 1] + H * (a * m - b * w[k - 1])
        wm_prev = wm
        wm = w[k] + noise * rng.standard_normal()
        if lp is not None:
            wm = lp(wm)
        logged[k] = wm
        u[k] = np.clip(gains[0] * (wsp[k] - wm) - gains[1] * (wm - wm_prev) / H, -1, 1)
    if gyro_cutoff:
        return u, logged
    return u, w + noise * rng.standard_normal(n)


def test_rate_axis_recovers_authority_motor_lag_and_delay():
    u, w = _rate_flight()
    f = fit_rate_axis("roll", H, u, w)
    assert f.authority.value == pytest.approx(85.0, rel=0.05)
    assert f.tau.value == pytest.approx(0.08, rel=0.10)
    assert f.delay.value == pytest.approx(0.010, abs=0.003)
    assert 0 < f.authority.rel() < 0.05 and f.r2 > 0.8


@pytest.mark.slow  # three 10 s fits: 4.0 s here
def test_a_gyro_low_pass_is_modelled_not_read_as_delay():
    """The light SIH quad's numbers (authority 170, lag 28 ms, 4 ms delay) with the rate seen
    through PX4's 40 Hz gyro low-pass: with the filter modelled the delay is the actuation's;
    left out, the filter's ~5.6 ms is read as delay. A command logged 4 ms late (so acting
    "before" its timestamp) is found at -4 ms, not on the search's old edge at 0."""
    kw = dict(a=170.0, tau=0.028, noise=0.0, gyro_cutoff=40.0, gains=(0.08, 0.0015), T=10.0)
    u, w = _rate_flight(delay=0.004, **kw)
    lp = lambda x: butterworth2(x, 40.0, H)  # noqa: E731
    f = fit_rate_axis("roll", H, u, w, smooth=0.016, min_delay=-0.01, measured=lp)
    assert f.delay.value == pytest.approx(0.004, abs=0.001)
    assert f.tau.value == pytest.approx(0.028, rel=0.10)
    assert f.authority.value == pytest.approx(170.0, rel=0.05)
    lumped = fit_rate_axis("roll", H, u, w, smooth=0.016, min_delay=-0.01)
    assert lumped.delay.value > 0.004 + 0.004
    u0, w0 = _rate_flight(delay=0.0, **kw)
    late = np.concatenate([np.full(2, u0[0]), u0[:-2]])
    f = fit_rate_axis("roll", H, late, w0, smooth=0.016, min_delay=-0.01, measured=lp)
    assert f.delay.value == pytest.approx(-0.004, abs=0.001)


@pytest.mark.slow  # two 20 s fits: about 5 s here
def test_the_rate_setpoint_as_instrument_removes_the_closed_loop_noise_bias():
    """Gyro noise 0.2 rad/s through the 40 Hz filter and the rate loop: ordinary least squares
    reads the 28 ms lag about a fifth low (the loop's torque follows the noise); two-stage least
    squares on the doublet setpoint recovers it."""
    kw = dict(a=170.0, tau=0.028, noise=0.2, gyro_cutoff=40.0, gains=(0.08, 0.0015), seed=1,
              delay=0.004)
    u, w = _rate_flight(**kw)
    wsp = _doublets(np.arange(len(u)) * H, 1.5, 0.15, 1.3)
    lp = lambda x: butterworth2(x, 40.0, H)  # noqa: E731
    ols = fit_rate_axis("roll", H, u, w, smooth=0.016, min_delay=-0.01, measured=lp)
    assert ols.tau.value < 0.9 * 0.028  # the bias this is about
    iv = fit_rate_axis("roll", H, u, w, smooth=0.016, min_delay=-0.01, measured=lp,
                       instrument=wsp)
    assert iv.tau.value == pytest.approx(0.028, rel=0.10)
    assert iv.authority.value == pytest.approx(170.0, rel=0.05)


def test_rate_axis_refuses_without_excitation():
    u, w = _rate_flight(amp=0.05)
    with pytest.raises(NotExcited, match=r"^pitch: no rate excitation above 0.5 rad/s"):
        fit_rate_axis("pitch", H, u, w)


def _thrust_flight(fm=15.0, k=0.3, dm=0.4, tau=0.05, delay=0.01, noise=0.5, seed=2, T=20.0,
                   step=0.1):
    rng = np.random.default_rng(seed)
    n = int(T / H)
    t = np.arange(n) * H
    hover = 0.55
    base = hover + _doublets(t, step, 0.3, 1.6)
    diff = 0.05 * np.sin(2 * np.pi * 1.7 * t)  # roll/pitch differential spreads the rotors
    motors = np.column_stack([base + diff, base - diff, base + diff, base - diff])
    nd = int(round(delay / H))
    lag = np.column_stack([first_order_lag(motors[:, i], tau, H) for i in range(4)])
    lag = np.vstack([np.repeat(lag[:1], nd, 0), lag[:-nd]])
    vz = np.cumsum(rng.standard_normal(n)) * 0.002
    thrust = fm * ((1 - k) * lag.sum(1) + k * (lag ** 2).sum(1))
    fz = -(thrust + dm * vz) + noise * rng.standard_normal(n)
    return motors, fz, vz


def test_thrust_recovers_max_thrust_curvature_and_hover():
    motors, fz, vz = _thrust_flight()
    f = fit_thrust(H, motors, fz, vz, tau=0.05, delay=0.01)
    assert f.thrust_to_mass.value == pytest.approx(15.0, rel=0.03)
    assert f.curvature.value == pytest.approx(0.3, abs=0.05)
    assert f.hover.value == pytest.approx(9.81 / 60.0, rel=0.03)


def test_thrust_refuses_a_steady_hover():
    motors, fz, vz = _thrust_flight(step=0.0)
    motors[:] = motors.mean(axis=1, keepdims=True)  # no differential either
    with pytest.raises(NotExcited, match=r"^thrust: no thrust excitation in the window"):
        fit_thrust(H, motors, fz, vz, tau=0.05, delay=0.01)


@pytest.mark.slow  # three 12 s axes with jackknife refits: 4.4 s quiet, 5.3 s in CI
def test_an_axis_with_its_delay_on_the_search_edge_does_not_set_the_common_delay():
    """Roll and pitch with a 10 ms delay; yaw's input logged 6 ms late, so its own best delay
    lies below the search range, on its edge at 0, where every jackknife block hits the same
    edge (error 0). It must get no weight in the common delay; with weight 1/1e-4^2 it pulled
    the delay to 0 and roll's refit put the missing 10 ms into its motor lag."""
    from offboard.identify.fit import fit_axes

    u1, w1 = _rate_flight(seed=1, T=12.0)
    u2, w2 = _rate_flight(seed=2, T=12.0)
    u3, w3 = _rate_flight(delay=0.0, seed=3, T=12.0)
    u3 = np.concatenate([np.full(3, u3[0]), u3[:-3]])  # 6 ms late: its delay would be -6 ms
    fits, refused = fit_axes(H, np.column_stack([u1, u2, u3]), np.column_stack([w1, w2, w3]))
    assert not refused
    assert fits["yaw"].delay.value == pytest.approx(0.0, abs=1e-9)
    assert fits["yaw"].delay.sigma >= 0.03  # the search range, not 0
    for ax in ("roll", "pitch"):
        assert fits[ax].tau.value == pytest.approx(0.08, rel=0.10), ax
        assert fits[ax].authority.value == pytest.approx(85.0, rel=0.05), ax
