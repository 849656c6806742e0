import math

import numpy as np
import pytest

from sim.wind import FT, WindField, dryden_params


def _acf(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))


def test_dryden_parameters_follow_mil_f_8785c_low_altitude():
    p = dryden_params(3.2, altitude=5.0)
    h = 5.0 / FT
    k = 0.177 + 0.000823 * h
    assert p.sigma[2] == pytest.approx(0.1 * 3.2)
    assert p.sigma[0] == p.sigma[1] == pytest.approx(0.32 / k**0.4)
    assert p.length[2] == pytest.approx(5.0)
    assert p.length[0] == pytest.approx(h / k**1.2 * FT)
    assert p.airspeed == 3.2
    # below 10 ft the altitude is clamped
    assert dryden_params(3.2, altitude=0.5).length[2] == pytest.approx(10 * FT)


def test_gust_statistics_match_the_spec():
    w = WindField(15.0, direction_deg=0.0, gusts=True, seed=7, altitude=5.0, sample_dt=0.05)
    t, g = w.sample_grid(12000.0)
    p = w.params
    # wind from the north blows south: u is along -x, v (90 deg right of it, west) along -y
    u, v, wz = -g[:, 0], g[:, 1], g[:, 2]
    for comp, sigma in ((u, p.sigma[0]), (v, p.sigma[1]), (wz, p.sigma[2])):
        assert np.std(comp) == pytest.approx(sigma, rel=0.06)
        assert abs(np.mean(comp)) < 0.1 * sigma
    # longitudinal: R(tau) = exp(-V tau / L): at tau = L / V the correlation is 1/e
    T_u = p.length[0] / p.airspeed
    lag = round(T_u / w.sample_dt)
    assert _acf(u, lag) == pytest.approx(math.exp(-lag * w.sample_dt / T_u), abs=0.05)
    # vertical (second order): R(tau) = (1 - V tau / (2 L)) exp(-V tau / L)
    T_w = p.length[2] / p.airspeed
    for tau in (0.5 * T_w, T_w, 2 * T_w):
        lag = round(tau / w.sample_dt)
        x = lag * w.sample_dt / T_w
        assert _acf(wz, lag) == pytest.approx((1 - x / 2) * math.exp(-x), abs=0.04)
    # the components are independent
    assert abs(np.corrcoef(u, wz)[0, 1]) < 0.05


def test_same_seed_same_wind_and_query_order_does_not_matter():
    a = WindField(3.2, 270.0, True, seed=1)
    b = WindField(3.2, 270.0, True, seed=1)
    c = WindField(3.2, 270.0, True, seed=2)
    ts = np.linspace(0, 30, 777)
    wa = np.array([a(t) for t in ts])
    wb = np.array([b(t) for t in ts[::-1]])[::-1]  # queried backwards
    wc = np.array([c(t) for t in ts])
    assert np.array_equal(wa, wb)
    assert not np.allclose(wa, wc)


def test_mean_wind_direction_convention():
    w = WindField(3.0, direction_deg=270.0)  # from the west: blows towards the east
    assert np.allclose(w(12.3), [0.0, 3.0, 0.0], atol=1e-12)
    assert np.allclose(WindField(0.0, gusts=True)(1.0), 0.0)
