"""RLS-DI (7)-(10) / (27): drives F to zero (sub-step remedy and continuous), the closed form
equals explicit sub-steps, and the literal discrete form diverges (DESIGN.md's trap)."""

import dataclasses
import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from offboard.airframe import load_airframe
from offboard.control import build_controller, load_gains, rls_di
from offboard.control.gains import check_discrete
from offboard.model import b_d
from offboard.types import Measurement, Reference

AF = load_airframe("paper_hw")
I = tuple(float(v) for v in AF.inertia)
ANG = (0.2, -0.15)
B = b_d(*ANG, *I)
A = (3.0, -20.0, 7.0)  # F_Theta1 + sigma_s - f_r held fixed, rad/s^2
G = load_gains("paper_hw")


def _F(U):
    return np.array(rls_di.residual(A, B, U))


def test_substep_remedy_drives_F_to_zero_in_one_period():
    n = check_discrete(G, AF, 0.004)
    assert n > 30  # the paper's numbers need many sub-steps at 250 Hz
    U, P = list(G.rls.U_R0), list(G.rls.P0.reshape(9))
    U, P = rls_di.step_substep(U, P, A, B, ANG, I, 0.004, G.eps2, 1.0, n)
    assert np.max(np.abs(_F(U))) < 1e-9
    assert P[0] < 0.18 and P[1] == 0.0  # P decays, stays diagonal


def test_closed_form_equals_explicit_substeps():
    P = [0.01, 0.001, 0.0, 0.001, 0.012, 0.0, 0.0, 0.0, 0.02]  # slow: U must not converge
    U0 = [0.3, -0.2, 0.1]
    n, T, eps2 = 7, 0.004, G.eps2
    U_cf, _ = rls_di.step_substep(U0, P, A, B, ANG, I, T, eps2, 1.0, n)
    U = np.array(U0)
    Pm = np.array(P).reshape(3, 3)
    for _ in range(n):
        U = U - (T / n / eps2) * Pm.T @ _F(U)
    assert np.allclose(U_cf, U, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(_F(U))) > 1e-3  # really a partial convergence


def test_continuous_law_drives_F_to_zero():
    eps2 = 0.001

    def rhs(t, x):
        dU, dP = rls_di.derivative(list(x[:3]), list(x[3:]), A, B, eps2, 1.0)
        return dU + dP

    x0 = [48.0, 0.5, 0.5, *np.eye(3).reshape(9)]  # Section 5 initial U_R, P0 = I3
    sol = solve_ivp(rhs, (0.0, 0.01), x0, method="Radau", rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(_F(sol.y[:3, 0]))) > 1e3
    assert np.max(np.abs(_F(sol.y[:3, -1]))) < 1e-6
    # P' = -P^T P: P(t) = (1 + t)^-1 I
    assert sol.y[3, -1] == pytest.approx(1.0 / 1.01, rel=1e-6)


def test_scalar_trap_of_design_md():
    """u <- u - (T/eps2) p b u, p <- p - (T/eps2) p^2: ~1e19 (Sec 6.1) and ~1e15 (hardware)."""
    for name, af, lo in (("paper_discrete", "paper_sim", 1e18), ("paper_hw", "paper_hw", 1e14)):
        peak = max(abs(r[2]) for r in rls_di.trap_report(name, af, 60))
        assert lo < peak < lo * 1e3


def test_literal_form_diverges_in_the_full_controller():
    """Same measurement every period (vehicle frozen, time advancing 4 ms a period): the literal
    (27) blows U_R up, the sub-step remedy settles at once."""
    meas = Measurement(0.0, [0.3, -0.2, -5.0], [0.05, -0.05, 0.1])
    ref = Reference([0.0, 0.0, -5.0])
    peaks = {}
    for gains in ("paper_hw_literal", "paper_hw"):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            c = build_controller("ehgo-rls-di", AF, gains)
        assert len(w) == (1 if gains.endswith("literal") else 0)
        c.reset(meas, ref)
        peak = 0.0
        with np.errstate(all="ignore"):
            for k in range(40):
                tau = c.update(dataclasses.replace(meas, t=0.004 * (k + 1)), ref).torque
                peak = max(peak, float(np.max(np.abs(tau)))) if np.all(np.isfinite(tau)) \
                    else math.inf
        peaks[gains] = peak
    assert peaks["paper_hw_literal"] > 1e10
    assert peaks["paper_hw"] < 5.0


def test_rls_di_and_fl_agree_when_the_di_has_converged():
    """With the paper's gains the sub-stepped DI reaches U* = -B_d^-1 a each period, which is
    EHGO-FL's torque: a documented consequence of the remedy, not a bug."""
    meas = Measurement(0.0, [0.3, -0.2, -5.0], [0.05, -0.05, 0.1])
    ref = Reference([0.0, 0.0, -5.0])
    a, b = build_controller("ehgo-rls-di", AF), build_controller("ehgo-fl", AF)
    a.reset(meas, ref)
    b.reset(meas, ref)
    for k in range(5):
        m = dataclasses.replace(meas, t=0.004 * (k + 1))  # frozen vehicle, time advancing
        ta, tb = a.update(m, ref).torque, b.update(m, ref).torque
    assert np.allclose(ta, tb, rtol=1e-9, atol=1e-12)


def test_scaled_p0_remedy_contracts_in_one_step_per_period():
    """P(0) = 0.18 diag(I): the literal one-step (27) contracts (no warning, F shrinks each
    period by about 1 - (T/eps2) 0.18 = 0.45) instead of blowing up."""
    g = load_gains("paper_hw_scaled")
    P0 = g.rls.initial_P(AF.inertia)
    assert np.allclose(P0, 0.18 * np.diag(AF.inertia))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_discrete(g, AF, 0.004) == 1
    U, P = [0.0, 0.0, 0.0], list(P0.reshape(9))
    f0 = np.max(np.abs(_F(U)))
    for _ in range(10):
        U, P = rls_di.step_literal(U, P, A, B, 0.004, g.eps2, 1.0)
        f1 = np.max(np.abs(_F(U)))
        assert f1 < 0.6 * f0
        f0 = f1


def test_structured_squaring_matches_the_general_product():
    M = [0.3, 0.1, -0.2, 0.0, 0.5, 0.05, 0.0, -0.04, 0.7]
    assert np.allclose(rls_di._sq_upper(M), rls_di._sq(M))
    Mn = np.array(M).reshape(3, 3)
    assert np.allclose(np.array(rls_di._sq(M)).reshape(3, 3), Mn @ Mn)
    # a non-diagonal P takes the general path and still equals explicit sub-steps
    P = [0.01, 0.002, 0.0, 0.002, 0.012, 0.0, 0.0, 0.0, 0.02]
    U_cf, _ = rls_di.step_substep([0.1, 0.2, 0.3], P, A, B, ANG, I, 0.004, G.eps2, 1.0, 8)
    U = np.array([0.1, 0.2, 0.3])
    for _ in range(8):
        U = U - (0.004 / 8 / G.eps2) * np.array(P).reshape(3, 3).T @ _F(U)
    assert np.allclose(U_cf, U, rtol=1e-12)
