"""Reproduction harness (offboard/repro): unit tests of its pieces, then quick closed-loop
checks against the real controllers and plant (marked, still quick)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard.config import ConfigError
from offboard.repro.continuous import SolverSettings, Trajectory, rmse_terms, simulate_continuous
from offboard.repro.settings import load_discrete, load_table1
from offboard.repro.stepinfo import second_order, step_metrics
from offboard.types import Command, Measurement, Reference

# ---------------------------------------------------------------- step metrics


def test_second_order_matches_textbook_formulas():
    # s^2 + 6 s + 22 (Section 6.1 translational gains): closed-form rise, peak, overshoot.
    m = second_order(22.0, 6.0)
    wn, z = math.sqrt(22.0), 6.0 / (2 * math.sqrt(22.0))
    wd = wn * math.sqrt(1 - z * z)
    assert m["rise_0_100"] == pytest.approx((math.pi - math.acos(z)) / wd, abs=1e-3)
    assert m["rise_0_100"] == pytest.approx(0.628, abs=1e-3)  # the paper's rise time
    assert m["peak"] == pytest.approx(math.pi / wd, abs=1e-3)
    assert m["overshoot_pct"] == pytest.approx(100 * math.exp(-math.pi * z / math.sqrt(1 - z * z)),
                                               abs=0.01)
    # 2 % settling lies between the envelope bound's crossing times
    assert 1.0 < m["settling"] < 4.0 / (z * wn) + 0.1


def test_step_metrics_first_order_and_unsettled():
    t = np.linspace(0, 5, 5001)
    y = 1 - np.exp(-t)  # tau = 1 s
    m = step_metrics(t, y)
    assert m["rise_0_100"] is None and m["peak"] is None and m["overshoot_pct"] == 0.0
    assert m["rise_10_90"] == pytest.approx(math.log(9.0), abs=1e-3)
    assert m["settling"] == pytest.approx(math.log(50), abs=1e-3)  # e^-t = 0.02
    assert step_metrics(t[:3001], y[:3001])["settling"] is None  # still outside at 3 s
    assert step_metrics(t, 1 - np.exp(-2 * t))["settling"] == pytest.approx(math.log(50) / 2,
                                                                             abs=1e-3)
    assert step_metrics(t[:1], y[:1])["rise_10_90"] is None


# ---------------------------------------------------------------- RMSe


def _traj(t, pos, ref, yaw, ref_yaw) -> Trajectory:
    n = t.size
    z3 = np.zeros((n, 3))
    eul = np.zeros((n, 3))
    eul[:, 2] = yaw
    return Trajectory("t", t, pos, z3, eul, z3, ref, z3, ref_yaw, np.zeros(n), z3, z3, z3, z3)


def test_rmse_terms_is_the_papers_sum_and_respects_window():
    t = np.linspace(0, 10, 1001)
    pos = np.zeros((t.size, 3))
    pos[:, 0] = 1.0  # constant 1 m error in x
    pos[:, 1] = np.where(t < 5, 0.0, 2.0)
    ref = np.zeros((t.size, 3))
    yaw = np.full(t.size, math.pi - 0.05)
    ref_yaw = np.full(t.size, -math.pi + 0.05)  # 0.1 rad error across the wrap
    r = rmse_terms(_traj(t, pos, ref, yaw, ref_yaw), 0.0, 10.0)
    assert r["x"] == pytest.approx(1.0)
    assert r["y"] == pytest.approx(math.sqrt(4 * 501 / 1001), rel=1e-9)
    assert r["psi"] == pytest.approx(0.1, abs=1e-9)
    assert r["total"] == pytest.approx(r["x"] + r["y"] + r["z"] + r["psi"])
    assert rmse_terms(_traj(t, pos, ref, yaw, ref_yaw), 0.0, 4.9)["y"] == 0.0


# ---------------------------------------------------------------- continuous harness


class _DoubleIntegrator:
    """Toy plant: position'' = thrust-as-acceleration along x (state [p(3), v(3)])."""

    n = 6

    def rhs(self, t, x, thrust, torque):
        return np.concatenate([x[3:], [thrust, 0.0, 0.0]])

    def measure(self, t, x):
        return Measurement(t, x[:3], np.zeros(3), x[3:], np.zeros(3))

    def disturbances(self, t, x):
        return np.zeros(3), np.zeros(3)


class _StiffPD:
    """Toy controller with a very fast first-order filter state (time constant 1e-5 s) on
    the PD command, so the loop is stiff like the EHGO/RLS-DI ones."""

    name = "toy"

    def reset(self, meas, ref):
        self.u0 = 0.0

    def initial_state(self):
        return np.array([0.0])

    def derivative(self, t, xc, meas, ref):
        target = -4.0 * (meas.position[0] - ref.position[0]) - 4.0 * meas.velocity[0]
        du = (target - xc[0]) / 1e-5
        cmd = Command(float(xc[0]), np.zeros(3), np.zeros(3), np.zeros(3),
                      {"u": np.array([xc[0]])})
        return np.array([du]), cmd


def test_continuous_harness_integrates_a_stiff_loop_accurately():
    x0 = np.array([1.0, 0, 0, 0, 0, 0])
    traj = simulate_continuous(_StiffPD(), _DoubleIntegrator(), x0,
                               lambda t: Reference(np.zeros(3)), 3.0,
                               SolverSettings(rtol=1e-8, atol=1e-8, sample_dt=0.01))
    assert not traj.diverged and traj.nfev < 20000
    # critically damped p'' + 4 p' + 4 p = 0 (the filter is 1e-5 s): p = (1 + 2t) e^-2t
    exact = (1 + 2 * traj.t) * np.exp(-2 * traj.t)
    assert np.max(np.abs(traj.position[:, 0] - exact)) < 1e-3
    assert traj.estimates["u"].shape == (traj.t.size, 1)


def test_continuous_harness_flags_divergence():
    class Unstable(_StiffPD):
        def derivative(self, t, xc, meas, ref):
            d, cmd = super().derivative(t, xc, meas, ref)
            return -d, cmd  # the filter runs away: a blow-up the harness must catch

    traj = simulate_continuous(Unstable(), _DoubleIntegrator(), np.array([1.0, 0, 0, 0, 0, 0]),
                               lambda t: Reference(np.zeros(3)), 3.0,
                               SolverSettings(divergence_m=10.0, wall_budget_s=10.0))
    assert traj.diverged and traj.reason


# ---------------------------------------------------------------- settings


def test_bundled_settings_load():
    s = load_table1()
    assert s.controllers == ["ehgo-rls-di", "ehgo-fl", "dob-csmc"]
    assert s.paper["ehgo-rls-di"] == 3.1233 and s.paper["ehgo-fl"] == 3.7084
    assert list(s.position) == [1, 1, 1] and list(s.velocity) == [0.2, -0.1, 0.1]
    d = load_discrete()
    assert d.dt == 0.004 and d.paper == {"rise_s": 0.628, "peak_s": 0.848, "settling_s": 1.5}


@pytest.mark.parametrize("edit, message", [
    (("window: [0.0, 10.0]", "window: [5.0, 1.0]"), "window: expected [t0, t1]"),
    (("perturbation: 0.5", "perturbation: -2"), "perturbation: expected a number >= -0.99"),
    (("method: Radau", "method: RK45"), "solver.method: expected one of Radau, BDF, LSODA"),
    (("t_end: 10.0", "t_end: 10.0\nbogus: 1"), "bogus: unknown key"),
    (("controllers: [ehgo-rls-di, ehgo-fl, dob-csmc]", "controllers: [lqr]"),
     "controllers: expected a non-empty list"),
])
def test_bad_table1_settings_fail_with_one_line(tmp_path, edit, message):
    from offboard.repro.settings import REPRO_DIR

    text = (REPRO_DIR / "table1.yaml").read_text()
    assert edit[0] in text
    p = tmp_path / "bad.yaml"
    p.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(ConfigError) as e:
        load_table1(p)
    assert message in str(e.value) and str(p) in str(e.value) and "\n" not in str(e.value)
