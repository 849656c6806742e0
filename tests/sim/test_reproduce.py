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
    (("controller:          {jacobian: controller,", "controller:          {jacobian: rotor,"),
     "placements.controller.jacobian: expected one of plant, controller, both"),
    (("default_placements: [plant,", "default_placements: [nowhere,"),
     "default_placements: expected a non-empty list from plant"),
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


QUICK_PLACEMENTS = ["plant", "controller", "controller_obs", "both"]


@pytest.fixture(scope="module")
def table1_json(tmp_path_factory):
    """`offboard reproduce table1 --json --no-sweep --placements plant` on a 6 s version of the
    bundled settings (same perturbation, parameters and initial conditions; window 0-6 s, plus
    3-6 s)."""
    import json
    import subprocess
    import sys

    from offboard.repro.settings import REPRO_DIR

    text = (REPRO_DIR / "table1.yaml").read_text()
    for a, b in (("sweep_t_end: 10.0", "sweep_t_end: 6.0"), ("\nt_end: 10.0", "\nt_end: 6.0"),
                 ("window: [0.0, 10.0]", "window: [0.0, 6.0]"),
                 ("extra_windows: [[0.0, 5.0], [5.0, 10.0]]", "extra_windows: [[3.0, 6.0]]"),
                 # the evaluation budget (max_evals) still applies; no wall-clock stop on a
                 # busy CI machine
                 ("wall_budget_s: 300.0", "wall_budget_s: 3000.0")):
        assert a in text
        text = text.replace(a, b)
    p = tmp_path_factory.mktemp("repro") / "table1_quick.yaml"
    p.write_text(text)
    out = subprocess.run([sys.executable, "-m", "offboard", "reproduce", "table1", "--json",
                          "--no-sweep", "--settings", str(p), "--placements", "plant"],
                         capture_output=True, text=True, timeout=850)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def placements_res():
    """run_table1 for the two EHGO controllers over 0-3 s in four placements (p = 0.5), and
    the nominal p = 0 run as the first placement's only sweep point (the others' sweep is
    their headline p, which reuses the headline runs): 10 short runs."""
    from dataclasses import replace

    from offboard.repro.table1 import run_table1

    s = load_table1()
    s = replace(s, controllers=["ehgo-rls-di", "ehgo-fl"], t_end=3.0, sweep_t_end=3.0,
                window=(0.0, 3.0), extra_windows=[], sweep=[0.0],
                solver=replace(s.solver, wall_budget_s=3000.0))
    res, _ = run_table1(s, placements=QUICK_PLACEMENTS, placement_sweep=[0.5])
    return res


def _ideal_translational_rmse(k1: float, k2: float, t_end: float) -> float:
    """Sum of x, y, z rms errors over [0, t_end] of e'' + k2 e' + k1 e = 0 from the Section 5
    initial errors (x1, y1, z1 = 1 against x_r(0) = (0, 5, 0); velocities (0.2, -0.1, 0.1)
    against x_r'(0) = (5, 0, 5)): the translational loop with perfect inner loops and exact
    disturbance cancellation, an independent basis for the whole-window RMSe."""
    from scipy.integrate import solve_ivp

    t = np.linspace(0.0, t_end, 6001)
    total = 0.0
    for e0, de0 in ((1.0, 0.2 - 5.0), (1.0 - 5.0, -0.1), (1.0, 0.1 - 5.0)):
        sol = solve_ivp(lambda _t, x: [x[1], -k2 * x[1] - k1 * x[0]], (0.0, t_end), [e0, de0],
                        t_eval=t, rtol=1e-10, atol=1e-12)
        total += float(np.sqrt(np.mean(sol.y[0] ** 2)))
    return total


@pytest.mark.slow
@pytest.mark.timeout(900)  # the fixture's 3 stiff runs on a loaded host
def test_table1_every_controller_tracks_the_section5_reference(table1_json):
    res = table1_json
    assert res["window_s"] == [0.0, 6.0] and res["perturbation"]["relative"] == 0.5
    assert res["headline_placement"] == "plant"
    # Bound: the ideal translational response of each controller's own gains (EHGO (12):
    # kx1 = 7, kx2 = 3; DOB-CSMC: s = e' + 2 e, s' = -2 s, i.e. e'' + 4 e' + 4 e) is 1.42 and
    # 1.61 over 0-6 s; the observers start from wrong estimates (Section 5's X_hat(0) = 0,
    # sigma(0) = 0) and add their own transient, so the margin is 1.6x (EHGO) and 2x
    # (DOB-CSMC, whose ESO converges at 15 rad/s). A vehicle that stays put scores ~11.
    bounds = {"ehgo-rls-di": 1.6 * _ideal_translational_rmse(7.0, 3.0, 6.0),
              "ehgo-fl": 1.6 * _ideal_translational_rmse(7.0, 3.0, 6.0),
              "dob-csmc": 2.0 * _ideal_translational_rmse(4.0, 4.0, 6.0)}
    for name, bound in bounds.items():
        c = res["controllers"][name]
        assert c["status"] == "ok" and c["diverged"] is False, (name, c["reason"])
        assert c["rmse"] < bound, (name, c["rmse"], bound)
        # ...and converged to the reference after the transient
        # (DOB-CSMC's observer, 15 rad/s translational, converges more slowly)
        assert c["windows"]["3-6"] < (0.15 if name.startswith("ehgo") else 1.5), name


@pytest.mark.slow
@pytest.mark.timeout(900)  # the fixture's 3 stiff runs on a loaded host
def test_table1_rls_di_versus_fl_under_the_plant_perturbation(table1_json):
    """The paper: EHGO-RLS-DI 15.78 % better than EHGO-FL. With D in the plant's B_d (the
    headline reading) both EHGOs book the mismatch D tau into sigma_Theta_hat, and the DI's
    root U* = -B_d^-1 a of (8) is FL's torque: offboard/repro/perturbed.py predicts the same
    angular-acceleration gain (1) for both, so they tie to the solver's accuracy (rtol = atol
    = 1e-3 changes an RMSe by < 1e-4 relative, config/reproduce/table1.yaml)."""
    c = table1_json["controllers"]
    rls, fl = c["ehgo-rls-di"]["rmse"], c["ehgo-fl"]["rmse"]
    assert c["ehgo-rls-di"]["predicted_rotational_gain"] == 1.0
    assert c["ehgo-fl"]["predicted_rotational_gain"] == 1.0
    assert abs(table1_json["improvement_pct"]) < 0.05
    assert table1_json["improvement_pct"] == pytest.approx(100 * (fl - rls) / fl)
    # Table 1's other claim holds: DOB-CSMC is the worst of the three
    assert c["dob-csmc"]["rmse"] > 1.1 * max(rls, fl)
    assert table1_json["paper"]["improvement_pct"] == 15.78


def _placement(res, name):
    b = res["placements"][name]
    return {c: d["rmse"] for c, d in b["controllers"].items()}


@pytest.mark.slow
@pytest.mark.timeout(900)  # 10 stiff runs: ~30 s idle, 5 min on a loaded 2-core host
def test_table1_controller_placement_rls_di_washes_out_fl_keeps_the_gain_error(placements_res):
    """D in the controllers' own Jacobian terms, plant and observer nominal: RLS-DI's residual
    (8) uses the nominal model, so its root does not depend on the perturbed P0 and P' = -P^T P
    washes P0 out; FL inverts B_d + D for ever (predicted gain 1 / (1 + p))."""
    res = placements_res
    nominal = {c: v["rmse"] for c, v in res["sweep"][0].items() if isinstance(v, dict)}
    assert res["sweep"][0]["relative"] == 0.0
    ctl = _placement(res, "controller")
    b = res["placements"]["controller"]
    for c in ("ehgo-rls-di", "ehgo-fl"):
        assert b["controllers"][c]["status"] == "ok", b["controllers"][c]["reason"]
    assert b["controllers"]["ehgo-fl"]["predicted_rotational_gain"] == pytest.approx(1 / 1.5)
    d_rls = abs(ctl["ehgo-rls-di"] - nominal["ehgo-rls-di"])
    d_fl = abs(ctl["ehgo-fl"] - nominal["ehgo-fl"])
    assert d_rls < 1e-3 * nominal["ehgo-rls-di"]  # the nominal run, to solver accuracy
    assert d_fl > 5 * d_rls  # FL's gain error shows, whichever way it moves the RMSe
    # P(t): diagonal P0 follows P0 / (1 + P0 t); the perturbed P0 = 1 / (1 + p) ("inverse"
    # rule) and the nominal P0 = 1 approach each other
    pn = res["placements"]["plant"]["controllers"]["ehgo-rls-di"]["P_diag"]
    pc = b["controllers"]["ehgo-rls-di"]["P_diag"]
    T = pc["t_s"][1]
    assert pc["start"] == pytest.approx([1 / 1.5] * 3)
    assert pc["end"] == pytest.approx([(1 / 1.5) / (1 + T / 1.5)] * 3, rel=1e-3)
    gap0 = abs(pc["start"][0] - pn["start"][0]) / pn["start"][0]
    gap1 = abs(pc["end"][0] - pn["end"][0]) / pn["end"][0]
    assert gap1 < 0.5 * gap0


@pytest.mark.slow
@pytest.mark.timeout(900)  # 10 stiff runs: ~30 s idle, 5 min on a loaded 2-core host
def test_table1_both_and_observer_placements_follow_the_predicted_gains(placements_res):
    """"both": plant and controllers perturbed, observer nominal. The EHGO books the plant's
    D tau, RLS-DI's root is then exact (gain 1) and equal to the plant reading's, FL's gain is
    (1 + p) / (1 + 2 p). "controller_obs": the observer also models B_d + D, so it books
    -D tau: FL's gain is restored (1), RLS-DI's root over-drives (1 / (1 - p)): the observer
    model moves RLS-DI where the nominal observer left it at the nominal run."""
    res = placements_res
    plant, both = _placement(res, "plant"), _placement(res, "both")
    g = res["placements"]["both"]["controllers"]
    assert g["ehgo-fl"]["predicted_rotational_gain"] == pytest.approx(1.5 / 2.0)
    assert g["ehgo-rls-di"]["predicted_rotational_gain"] == 1.0
    d_rls = abs(both["ehgo-rls-di"] - plant["ehgo-rls-di"])
    d_fl = abs(both["ehgo-fl"] - plant["ehgo-fl"])
    assert d_rls < 1e-3 * plant["ehgo-rls-di"] and d_fl > 5 * d_rls
    nominal = res["sweep"][0]["ehgo-rls-di"]["rmse"]
    obs = res["placements"]["controller_obs"]["controllers"]
    assert obs["ehgo-rls-di"]["predicted_rotational_gain"] == pytest.approx(2.0)
    assert obs["ehgo-fl"]["predicted_rotational_gain"] == 1.0
    assert obs["ehgo-rls-di"]["status"] == "ok"
    ctl = _placement(res, "controller")["ehgo-rls-di"]
    assert abs(obs["ehgo-rls-di"]["rmse"] - nominal) > 5 * abs(ctl - nominal)
    # every placement is in the text output beside the paper's numbers
    from offboard.repro.table1 import format_table1

    text = format_table1(res)
    for name in QUICK_PLACEMENTS:
        assert f"\n{name} " in text
    assert "3.1233" in text and "3.7084" in text and "15.78%" in text
    assert "sweep, placement controller" in text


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


@pytest.mark.slow
def test_pid_flies_the_section5_reference_bounded():
    """The PX4-style cascade (offboard.control.pid) cannot follow z_r = 5 sin t (5 m/s
    vertical) with PX4's MPC_Z_VEL_MAX_UP/DN = 3 / 1.5 m/s. Bases: z against the best a
    vehicle with those speed limits can do (a kinematic follower that moves towards the
    reference at up to 3 m/s up / 1.5 m/s down: 2.75 over 0-10 s), within 15 %; x and y
    (not speed-limited) below 60 % of what a vehicle staying at its start would score."""
    from offboard.control import build_controller
    from offboard.simulate import simulate

    r = simulate(build_controller("pid", "paper_sim"), "paper_sim", "paper_sim", "paper_sim",
                 t_end=10.0)
    assert not r.diverged, r.reason
    a = r.arrays
    h = float(a["t"][1] - a["t"][0])
    zr = a["zr"]
    z = np.empty_like(zr)
    z[0] = a["z"][0]
    for k in range(zr.size - 1):  # NED: up is -z
        z[k + 1] = z[k] + np.clip(zr[k + 1] - z[k], -3.0 * h, 1.5 * h)
    z_best = float(np.sqrt(np.mean((z - zr) ** 2)))
    assert r.rmse["z"] == pytest.approx(z_best, rel=0.15)
    for ax in ("x", "y"):
        stay = float(np.sqrt(np.mean((a[ax][0] - a[ax + "r"]) ** 2)))
        assert r.rmse[ax] < 0.6 * stay, (ax, r.rmse[ax], stay)


@pytest.mark.slow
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
    (["table1", "--placements", "plant,nowhere"], "--placements: expected names from plant,"),
    (["table1", "--placement-sweep", "-1"], "--placement-sweep: expected numbers > -1"),
    (["hardware", "--settings", "no_such_settings"], "no_such_settings: file not found"),
    (["hardware", "--jobs", "0"], "--jobs: expected an integer >= 1"),
    (["table1", "--settings", "no_such_settings"], "no_such_settings: file not found"),
    (["discrete", "--settings", "no_such_settings"], "no_such_settings: file not found"),
])
def test_reproduce_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    from offboard.cli import main

    assert main(["reproduce", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err


@pytest.mark.slow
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


# ---------------------------------------------------------------- hardware comparison


HW_TINY = """
airframe: paper_hw
sim: windy
seed: 7
output: rotors
missions: [hold_circle_hold]
t_end: 3.0
pairs:
  ekf: {rls: paper_hw_ekf, fl: paper_hw_ekf}
  ekf_dynamic_di: {rls: paper_hw_ekf_scaled, fl: paper_hw_ekf}
differences:
  baseline: {}
  jac_ctrl_+50: {jacobian_error: 0.5, jacobian_placement: controller}
paper:
  ehgo-rls-di: {x: 0.1664, y: 0.1497, z: 0.1399, psi: 0.0215, total: 0.4776}
  ehgo-fl: {x: 0.2999, y: 0.2130, z: 0.2198, psi: 0.0387, total: 0.7714}
"""


@pytest.mark.slow
def test_reproduce_hardware_tiny_study_table_has_what_it_claims(tmp_path):
    """`offboard reproduce hardware --json` on a 3 s version: one row per (mission, pair,
    difference) with both controllers' per-axis RMSe and (FL - RLS-DI) / FL per axis computed
    from them; the FL flight shared by the two pairs is flown once; the text shows the same."""
    import json
    import subprocess
    import sys

    p = tmp_path / "hw.yaml"
    p.write_text(HW_TINY)
    out = subprocess.run([sys.executable, "-m", "offboard", "reproduce", "hardware", "--json",
                          "--settings", str(p), "--jobs", "1"], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["flights"] == 6  # 2 RLS-DI gains x 2 differences + 1 FL gains x 2 differences
    rows = res["rows"]
    assert [(r["pair"], r["difference"]) for r in rows] == [
        ("ekf", "baseline"), ("ekf", "jac_ctrl_+50"),
        ("ekf_dynamic_di", "baseline"), ("ekf_dynamic_di", "jac_ctrl_+50")]
    for r in rows:
        a, b = r["ehgo-rls-di"], r["ehgo-fl"]
        assert a["status"] == "ok" and b["status"] == "ok", (a["reason"], b["reason"])
        # a flight held at the start of the mission, 3 s: tracking within 0.1 m per axis
        assert all(0.0 <= a["rmse"][k] < 0.1 for k in ("x", "y", "z", "psi"))
        assert a["rmse"]["total"] == pytest.approx(sum(a["rmse"][k] for k in
                                                       ("x", "y", "z", "psi")))
        for k in ("x", "y", "z", "psi", "total"):
            assert r["improvement_pct"][k] == pytest.approx(
                100 * (b["rmse"][k] - a["rmse"][k]) / b["rmse"][k])
    # the FL flight is the same in both pairs (flown once); RLS-DI differs between the pairs
    # only by its DI (substep vs the scaled-P0 literal (27))
    assert rows[0]["ehgo-fl"] == rows[2]["ehgo-fl"]
    # the controller-side Jacobian error changes FL's torque (it inverts (1 + e) B_d)
    assert rows[1]["ehgo-fl"]["rmse"] != rows[0]["ehgo-fl"]["rmse"]
    assert res["paper"]["improvement_pct"]["total"] == pytest.approx(38.1, abs=0.05)
    from offboard.repro.hardware import format_hardware

    text = format_hardware(res)
    assert "paper (hardware)" in text and "0.4776" in text and "0.7714" in text
    assert text.count("jac_ctrl_+50") == 2 and "pair ekf_dynamic_di" in text


def test_hardware_settings_bad_difference_is_one_line(tmp_path):
    from offboard.repro.hardware import load_hardware

    p = tmp_path / "hw.yaml"
    p.write_text(HW_TINY.replace("{jacobian_error: 0.5,", "{jacobian_eror: 0.5,"))
    with pytest.raises(ConfigError) as e:
        load_hardware(p)
    msg = str(e.value)
    assert "differences.jac_ctrl_+50: unknown Scenario keyword(s) jacobian_eror" in msg
    assert str(p) in msg and "\n" not in msg
    p.write_text(HW_TINY.replace("delay_periods", "x").replace("{}", "{delay_periods: -1}"))
    with pytest.raises(ConfigError, match="differences.baseline: delay_periods"):
        load_hardware(p)
    load_hardware("hardware")  # the bundled study loads
