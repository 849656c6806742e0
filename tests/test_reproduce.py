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


# ---------------------------------------------------------------- closed loop (quick versions)


@pytest.fixture(scope="module")
def table1_json(tmp_path_factory):
    """`offboard reproduce table1 --json --no-sweep` on a 6 s version of the bundled settings
    (same perturbation, parameters and initial conditions; window 0-6 s, plus 3-6 s)."""
    import json
    import subprocess
    import sys

    from offboard.repro.settings import REPRO_DIR

    text = (REPRO_DIR / "table1.yaml").read_text()
    for a, b in (("sweep_t_end: 10.0", "sweep_t_end: 6.0"), ("\nt_end: 10.0", "\nt_end: 6.0"),
                 ("window: [0.0, 10.0]", "window: [0.0, 6.0]"),
                 ("extra_windows: [[0.0, 5.0], [5.0, 10.0]]", "extra_windows: [[3.0, 6.0]]")):
        assert a in text
        text = text.replace(a, b)
    p = tmp_path_factory.mktemp("repro") / "table1_quick.yaml"
    p.write_text(text)
    out = subprocess.run([sys.executable, "-m", "offboard", "reproduce", "table1", "--json",
                          "--no-sweep", "--settings", str(p)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_table1_every_controller_tracks_the_section5_reference(table1_json):
    res = table1_json
    assert res["window_s"] == [0.0, 6.0] and res["perturbation"]["relative"] == 0.5
    for name in ("ehgo-rls-di", "ehgo-fl", "dob-csmc"):
        c = res["controllers"][name]
        assert c["status"] == "ok" and c["diverged"] is False, (name, c["reason"])
        # bounded over the whole window (includes the 4 m initial y error of Section 5)...
        assert c["rmse"] < 3.5, name
        # ...and converged to the reference after the transient
        # (DOB-CSMC's observer, 15 rad/s translational, converges more slowly)
        assert c["windows"]["3-6"] < (0.15 if name.startswith("ehgo") else 1.5), name


def test_table1_rls_di_versus_fl_under_the_perturbation(table1_json):
    """The paper: EHGO-RLS-DI 15.78 % better than EHGO-FL. The equations, integrated
    accurately, give the two the same RMSe: the EHGO absorbs the Jacobian mismatch D tau into
    sigma_Theta_hat within ~1e-4 s, and the DI loop (gain P B_d / eps2 ~ 1e5 1/s) settles
    U_R on the FL solution of (5), so RLS-DI reduces to FL. EHGO-RLS-DI must not be worse
    (it is the proposed controller); the tie is asserted so a change to either is noticed
    (see /work/notes/readme_repro.md)."""
    c = table1_json["controllers"]
    rls, fl = c["ehgo-rls-di"]["rmse"], c["ehgo-fl"]["rmse"]
    assert rls <= fl * 1.01
    assert abs(table1_json["improvement_pct"]) < 1.0
    # Table 1's other claim holds: DOB-CSMC is the worst of the three
    assert c["dob-csmc"]["rmse"] > 1.1 * max(rls, fl)
    assert table1_json["paper"]["improvement_pct"] == 15.78


def _hover(name: str):
    from offboard.control import build_controller
    from offboard.repro.discrete import StepMission
    from offboard.simulate import simulate

    ctrl = build_controller(name, "paper_hw", gains="paper_hw" if name.startswith("ehgo")
                            else None)
    return simulate(ctrl, StepMission(np.zeros(3), 3.0, 5.0), "paper_hw", "default")


@pytest.mark.parametrize("name", ["ehgo-rls-di", "ehgo-fl", "dob-csmc", "pid"])
def test_every_controller_holds_hover_offline(name):
    r = _hover(name)
    assert not r.diverged, r.reason
    a = r.arrays
    err = np.abs(np.column_stack([a["x"] - a["xr"], a["y"] - a["yr"], a["z"] - a["zr"]]))
    assert np.max(err) < 0.01  # m: started at rest at the reference, nothing disturbs it
    assert np.max(np.abs(a["psi"])) < 0.01
    assert abs(float(np.mean(a["thrust"][-100:])) - 1.164 * 9.81) < 0.05  # u1 = m g


def test_pid_flies_the_section5_reference_bounded():
    """The PX4-style cascade (offboard.control.pid) cannot follow z_r = 5 sin t (5 m/s
    vertical) with PX4's MPC_Z_VEL_MAX_UP/DN = 3 / 1.5 m/s and 45 deg tilt limit; it must stay
    bounded and on the reference's side (documented bound, total RMSe < 8 over 0-10 s)."""
    from offboard.control import build_controller
    from offboard.simulate import simulate

    r = simulate(build_controller("pid", "paper_sim"), "paper_sim", "paper_sim", "paper_sim",
                 t_end=10.0)
    assert not r.diverged, r.reason
    assert r.rmse["total"] < 8.0
    assert r.rmse["y"] < 2.0  # y is not velocity-limited: it tracks


def test_discrete_controller_flies_hold_circle_hold_in_wind():
    """Section 6.4's mission offline at 250 Hz (paper_hw gains and airframe) in the windy
    environment (3.2 m/s mean + Dryden gusts, rotor-level plant with motor lag, sensor noise).
    Documented bound: total RMSe < 1.0 over 0-70 s. (The paper's hardware flight: 0.4776; the
    literal mission jumps 2.5 m in y at t = 15 s, which alone gives y about 0.6.)"""
    from offboard.control import build_controller
    from offboard.simulate import simulate

    r = simulate(build_controller("ehgo-rls-di", "paper_hw", gains="paper_hw"),
                 "hold_circle_hold", "paper_hw", "windy", seed=0)
    assert not r.diverged, r.reason
    assert r.rmse["total"] < 1.0
    assert r.rmse["x"] < 0.3 and r.rmse["z"] < 0.2 and r.rmse["psi"] < 0.05


def test_discrete_reproduction_times_and_literal_divergence():
    from offboard.repro.discrete import run_discrete

    res, curves = run_discrete(load_discrete())
    z = res["steps"]["z"]
    assert z["remedy"]["diverged"] is False
    # 0-100 % rise time within 5 % of the paper's 0.628 s; peak within 10 % of 0.848 s
    assert z["remedy"]["rise_0_100"] == pytest.approx(0.628, rel=0.05)
    assert z["remedy"]["peak"] == pytest.approx(0.848, rel=0.10)
    # the literal (27) diverges when the attitude loop is excited (x step) before P has
    # decayed (step one period after the start); after 0.5 s of hover P ~ 0.06 and it
    # contracts: the DESIGN.md trap is real and transient
    x = res["steps"]["x"]
    assert x["literal_at_once"]["diverged"] is True
    assert x["literal"]["diverged"] is False and x["remedy"]["diverged"] is False
    assert x["literal"]["rise_0_100"] == pytest.approx(x["remedy"]["rise_0_100"], abs=0.01)
    assert "z step, remedy" in curves


@pytest.mark.parametrize("argv, message", [
    (["table1", "--perturbation", "-3"], "--perturbation: expected a number > -1"),
    (["table1", "--sweep", "a,b"], "--sweep: expected comma-separated numbers"),
    (["table1", "--sweep", "0,-1"], "--sweep: expected numbers > -1"),
    (["table1", "--gains", "no_such_gains"], "no_such_gains: file not found"),
    (["table1", "--jobs", "0"], "--jobs: expected an integer >= 1"),
    (["table1", "--settings", "no_such_settings"], "no_such_settings: file not found"),
    (["discrete", "--settings", "no_such_settings"], "no_such_settings: file not found"),
])
def test_reproduce_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    from offboard.cli import main

    assert main(["reproduce", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err


def test_plots_write_png_files(tmp_path):
    from offboard.plots import fig3, fig4, step_plot

    t = np.linspace(0, 2, 201)
    ref = np.column_stack([np.sin(t), np.cos(t), np.sin(t)])
    tr = _traj(t, ref + 0.1, ref, np.zeros(t.size), np.zeros(t.size))
    tr.estimates = {"X_hat": np.zeros((t.size, 6)), "sigma_Theta": np.ones((t.size, 3))}
    tr.euler_rates = np.zeros((t.size, 3))
    paths = [fig3(tr, tmp_path / "a.png"), fig3(tr, tmp_path / "b.png", t_max=0.5),
             fig4([tr, tr], tmp_path / "c.png"),
             step_plot({"y": (t, 1 - np.exp(-3 * t))}, tmp_path / "d.png")]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
