"""offboard.lookahead: the rates output's t_r keeps the attitude loop's gain margin through the
autopilot's lags (motors, PX4's yaw torque filter, latency)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.allocation import px4_torque_scale
from offboard.control.cascade import RateController, RateGains
from offboard.control.gains import load_gains
from offboard.lookahead import fit_lookahead, gain_margin_db
from sim.params import load_params


def _brute_margin(k1, k2, lags, latency, g=1.0):
    """Gain margin by a dense sweep of L(jw) itself (complex arithmetic, no phase formula)."""
    w = np.logspace(-1, 3, 400_000)
    s = 1j * w
    L = g * (k2 * s + k1) * np.exp(-s * latency) / s ** 2
    for t in lags:
        L = L / (1 + t * s)
    near = np.abs(np.angle(-L))  # 0 where L crosses the negative real axis
    cand = np.nonzero((near < 1e-3) & (w > k1 / k2))[0]
    return -20 * math.log10(abs(L[cand[0]]))


@pytest.mark.parametrize("k1,k2,lags,latency", [
    (61.7, 22.2, (0.03, 0.0796), 0.02),   # the paper's yaw gains behind PX4's 2 Hz filter
    (61.7, 22.2, (0.05,), 0.02),          # the paper's roll on the SIH quad
    (6.25, 5.0, (0.05, 0.0796), 0.03),    # px4_sih's yaw gains
])
def test_gain_margin_matches_the_loop_itself(k1, k2, lags, latency):
    assert gain_margin_db(k1, k2, lags, latency) == pytest.approx(
        _brute_margin(k1, k2, lags, latency), abs=0.05)


def test_gain_margin_edge_cases():
    assert gain_margin_db(61.7, 22.2, (), 0.0) == math.inf
    with pytest.raises(ValueError, match="no phase above -180"):  # zero slower than the lags
        gain_margin_db(100.0, 1.0, (0.05, 0.08), 0.02)


def _bundled_params():
    af = load_airframe("paper_hw")
    return af, dict(load_params(hover_thrust=af.hover_thrust, overrides=af.px4_params).values)


def _attitude_gains(name):
    g = load_gains(name)
    return g, ((g.k_theta1, g.k_theta2), (g.k_theta1, g.k_theta2), g.k_psi)


def test_bundled_vehicle_yaw_is_shortened_to_the_margin_and_px4_sih_is_kept():
    af, params = _bundled_params()
    g, att = _attitude_gains("paper_hw_ekf")
    fit = fit_lookahead(params, af, att, latency=0.02, min_margin_db=6.0)
    assert fit.scale[:2] == (1.0, 1.0) and fit.margin_db[0] > 6.0
    assert fit.margin_db[2] < 0.0 and fit.scale[2] < 0.5
    # the shortened yaw loop has exactly the margin asked for (gain g on L)
    k1, k2 = att[2]
    g_yaw = fit.scale[2]
    assert _brute_margin(k1, k2, fit.lags[2], 0.02, g_yaw) == pytest.approx(6.0, abs=0.05)
    assert "yaw shortened to keep 6 dB" in fit.describe()

    sih = load_airframe("px4_sih")
    px4_defaults = {f"MC_{ax}RATE_{k}": v for ax, (p, d) in
                    {"ROLL": (0.15, 0.003), "PITCH": (0.15, 0.003), "YAW": (0.2, 0.0)}.items()
                    for k, v in (("P", p), ("D", d), ("K", 1.0))} | {"MC_YAW_TQ_CUTOFF": 2.0}
    _, att_sih = _attitude_gains("px4_sih")
    kept = fit_lookahead(px4_defaults, sih, att_sih, latency=0.02, min_margin_db=6.0)
    assert kept.t_r == kept.full and kept.full[2] == pytest.approx(0.375, abs=1e-3)
    # without the yaw filter's parameter the yaw loop sees the motors only
    no_filter = fit_lookahead({k: v for k, v in params.items() if k != "MC_YAW_TQ_CUTOFF"},
                              af, att, latency=0.02, min_margin_db=6.0)
    assert no_filter.lags[2] == (af.motor_time_constant,) and no_filter.margin_db[2] > 6.0


def _fly_yaw(t_r: float, latency: float = 0.02, seconds: float = 8.0) -> np.ndarray:
    """Yaw alone, in the time domain: (10)'s yaw law every 4 ms on measurements `latency` s old,
    omega_sp = r + t_r tau / Izz into the bundled vehicle's own PX4-style rate loop (yaw torque
    filter, integrator) at 1 kHz, the motors' first-order lag, Izz. A 0.2 rad yaw step at t = 0;
    returns the yaw error history (rad) at 1 kHz."""
    af, params = _bundled_params()
    _, att = _attitude_gains("paper_hw_ekf")
    k1, k2 = att[2]
    rg = RateGains(
        p=np.array([params[f"MC_{a}RATE_P"] for a in ("ROLL", "PITCH", "YAW")]),
        i=np.array([params[f"MC_{a}RATE_I"] for a in ("ROLL", "PITCH", "YAW")]),
        d=np.array([params[f"MC_{a}RATE_D"] for a in ("ROLL", "PITCH", "YAW")]),
        k=np.array([params[f"MC_{a}RATE_K"] for a in ("ROLL", "PITCH", "YAW")]),
        yaw_torque_cutoff=params["MC_YAW_TQ_CUTOFF"])
    rc = RateController(rg, px4_torque_scale(af))
    izz, tau_m, dt = float(af.inertia[2]), float(af.motor_time_constant), 0.001
    lag = round(latency / dt)
    psi, r, torque, wsp = 0.0, 0.0, 0.0, 0.0
    hist: list[tuple[float, float]] = []
    err = []
    for n in range(round(seconds / dt)):
        hist.append((psi, r))
        if n % 4 == 0:  # the app's 250 Hz cycle on old samples
            p_m, r_m = hist[max(0, n - lag)]
            tau_c = izz * (k1 * (0.2 - p_m) - k2 * r_m)
            wsp = r_m + t_r * tau_c / izz
        cmd = rc.update(dt, np.array([0.0, 0.0, r]), np.array([0.0, 0.0, wsp]))[2]
        torque += dt * (cmd - torque) / tau_m
        r += dt * torque / izz
        psi += dt * r
        err.append(0.2 - psi)
    return np.array(err)


def test_the_fitted_yaw_lookahead_settles_where_the_full_one_oscillates():
    """The model behind the fit, checked in the time domain against the vehicle's rate loop:
    the full t_r (0.103 s, -2.3 dB) keeps a 2 Hz yaw oscillation going 20 ms behind; the
    fitted one (6 dB) settles the same step."""
    af, params = _bundled_params()
    _, att = _attitude_gains("paper_hw_ekf")
    fit = fit_lookahead(params, af, att, latency=0.02, min_margin_db=6.0)
    full = _fly_yaw(fit.full[2])
    fitted = _fly_yaw(fit.t_r[2])
    late = slice(5000, None)  # the last 3 s
    assert np.std(full[late]) > 0.02          # still oscillating (rad)
    assert np.max(np.abs(fitted[late])) < 0.01  # settled
