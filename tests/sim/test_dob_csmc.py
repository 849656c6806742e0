"""DOB-CSMC baseline: hover, step, disturbance observer, Section 5 tracking, continuous form,
and config validation. The plant here is the nominal Euler-angle model (offboard.model)
integrated with RK4 at 1 kHz, plus the disturbances and an optional input-Jacobian factor."""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from offboard import model
from offboard.airframe import load_airframe
from offboard.config import ConfigError
from offboard.control.dob_csmc import DEFAULT_GAINS, build, load_gains
from offboard.rotation import wrap_angle
from offboard.types import Measurement, Reference

HW = load_airframe("paper_hw")
SIM = load_airframe("paper_sim")
ZERO = np.zeros(3)


def plant_rhs(af, s, u1, tau, sx=ZERO, st=ZERO, jac=1.0):
    """s = (position NED, velocity, Euler, Euler rates); the paper's (2) with disturbances."""
    acc = model.translational_accel(s[6:9], u1, af.mass, af.g) + sx
    ra = (model.rotational_drift(s[6:9], s[9:12], af.inertia)
          + jac * model.input_jacobian(s[6:9], af.inertia) @ tau + st)
    return np.concatenate([s[3:6], acc, s[9:12], ra])


def fly(af, ref_fn, t_end, x0, sx=lambda t: ZERO, st=lambda t: ZERO, jac=1.0, dt=0.004):
    ctl = build(af, None, dt)
    s = np.asarray(x0, dtype=float)
    ctl.reset(Measurement(0.0, s[:3], s[6:9]), ref_fn(0.0))
    ts, states, cmds = [], [], []
    h = dt / 4
    for k in range(int(round(t_end / dt))):
        t = k * dt
        cmd = ctl.update(Measurement(t, s[:3], s[6:9]), ref_fn(t))
        for j in range(4):
            tt = t + j * h

            def f(tq, x, cmd=cmd):
                return plant_rhs(af, x, cmd.thrust, cmd.torque, sx(tq), st(tq), jac)

            k1 = f(tt, s)
            k2 = f(tt + h / 2, s + h / 2 * k1)
            k3 = f(tt + h / 2, s + h / 2 * k2)
            k4 = f(tt + h, s + h * k3)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ts.append(t + dt)
        states.append(s.copy())
        cmds.append(cmd)
    return np.array(ts), np.array(states), cmds


def start(pos, euler=(0, 0, 0)):
    return np.r_[pos, ZERO, euler, ZERO]


def test_default_gains_load():
    g = load_gains(None, 0.004)
    assert g.translational.bandwidth * 0.004 < 1
    assert g.rotational.lam[0] > g.translational.lam[0]  # rotational loop is the faster one
    assert DEFAULT_GAINS.is_file()


def test_hover_equilibrium_and_hold():
    ref = Reference([0.0, 0.0, -2.0])
    ts, xs, cmds = fly(HW, lambda t: ref, 6.0, start([0.3, -0.2, -1.7]))
    assert np.abs(xs[-1, :3] - ref.position).max() < 0.01
    assert np.abs(xs[-1, 6:9]).max() < 1e-3
    assert cmds[-1].thrust == pytest.approx(HW.mass * HW.g, rel=1e-3)
    assert np.abs(cmds[-1].torque).max() < 1e-4
    assert np.abs(cmds[-1].body_rates).max() < 1e-3


def test_step_response_settles_without_large_overshoot():
    ref = Reference([1.0, 0.0, -2.0])
    ts, xs, _ = fly(HW, lambda t: ref, 8.0, start([0.0, 0.0, -2.0]))
    x = xs[:, 0]
    assert x.max() < 1.10                      # overshoot < 10 %
    settled = np.abs(x - 1.0) < 0.02
    assert settled[ts > 4.0].all()             # within 2 cm after 4 s
    assert np.abs(xs[:, 1:3] - [0.0, -2.0]).max() < 0.05  # other axes barely move


def test_yaw_step_takes_the_short_way():
    # Start at psi = 3.0, reference -3.0: the short way is +0.28 rad through pi.
    ref = Reference([0.0, 0.0, -2.0], yaw=-3.0)
    ts, xs, _ = fly(HW, lambda t: ref, 4.0, start([0.0, 0.0, -2.0], (0, 0, 3.0)))
    assert xs[:, 8].max() > 3.0                  # moved up through pi
    assert abs(wrap_angle(xs[-1, 8] + 3.0)) < 0.01


def test_disturbance_observer_converges_to_constant():
    sx, st = np.array([1.0, -0.5, 0.8]), np.array([2.0, -1.0, 0.5])
    ref = Reference([0.0, 0.0, -2.0])
    ts, xs, cmds = fly(HW, lambda t: ref, 6.0, start([0.0, 0.0, -2.0]),
                       sx=lambda t: sx, st=lambda t: st)
    est = cmds[-1].estimates
    assert np.allclose(est["sigma_X"], sx, atol=1e-3)
    assert np.allclose(est["sigma_Theta"], st, atol=1e-3)
    assert np.abs(xs[-1, :3] - ref.position).max() < 1e-3  # disturbance rejected
    # velocity estimate is the observer's own (no velocity was measured)
    assert np.allclose(est["X_hat"][[1, 3, 5]], xs[-1, 3:6], atol=1e-3)


def section5_ref(t):
    s, c = np.sin(t), np.cos(t)
    return Reference([5 * s, 5 * c, 5 * s], [5 * c, -5 * s, 5 * c], [-5 * s, -5 * c, -5 * s])


@pytest.mark.slow
def test_tracks_section5_reference_with_paper_disturbances():
    ts, xs, _ = fly(SIM, section5_ref, 12.0, np.r_[1, 1, 1, 0.2, -0.1, 0.1, np.zeros(6)],
                    sx=lambda t: -3 * np.sin(2 * t) * np.ones(3),
                    st=lambda t: np.cos(t) * np.ones(3))
    refs = np.array([section5_ref(t).position for t in ts])
    late = ts > 5.0
    rms = np.sqrt(np.mean((xs[late, :3] - refs[late]) ** 2, axis=0))
    # regression pin, not an independent bound: measured 0.82 (x, y, z summed) with the
    # default gains, 1.5x margin; the paper gives no DOB-CSMC number (Table 1: "degraded")
    assert rms.sum() < 1.2, rms
    assert np.all(np.isfinite(xs))


def test_continuous_form_converges_with_stiff_solver():
    """derivative() integrated together with the plant by Radau: the same law as update()."""
    ctl = build(HW, None, 0.004)
    sx, st = np.array([0.5, 0.0, -0.4]), np.array([0.0, 1.0, 0.0])
    ref = Reference([0.5, 0.0, -2.0])
    s0 = start([0.0, 0.0, -2.0])
    ctl.reset(Measurement(0.0, s0[:3], s0[6:9]), ref)
    xc0 = ctl.initial_state()
    assert xc0.shape == (18,)

    def rhs(t, z):
        s, xc = z[:12], z[12:]
        dxc, cmd = ctl.derivative(t, xc, Measurement(t, s[:3], s[6:9]), ref)
        return np.concatenate([plant_rhs(HW, s, cmd.thrust, cmd.torque, sx, st), dxc])

    sol = solve_ivp(rhs, (0.0, 6.0), np.r_[s0, xc0], method="Radau", rtol=1e-6, atol=1e-8)
    assert sol.success
    zf = sol.y[:, -1]
    assert np.abs(zf[:3] - ref.position).max() < 0.01
    assert np.allclose(zf[12:21].reshape(3, 3)[:, 2], sx, atol=1e-3)
    assert np.allclose(zf[21:].reshape(3, 3)[:, 2], st, atol=1e-3)


def test_discrete_update_is_euler_step_of_derivative():
    ctl = build(HW, None, 0.004)
    ref = Reference([0.2, -0.1, -2.0], yaw=0.1)
    m0 = Measurement(0.0, [0.0, 0.0, -2.0], [0.0, 0.0, 0.0])
    ctl.reset(m0, ref)
    ctl.update(m0, ref)                 # h = 0: law only, stores the applied input
    x_prev = ctl.initial_state()
    u_prev = ctl._u1, ctl._tau.copy()
    m1 = Measurement(0.004, [0.01, 0.0, -2.0], [0.01, -0.02, 0.0])
    expect = x_prev + 0.004 * ctl._observer_rhs(x_prev, m1, *u_prev)
    cmd = ctl.update(m1, ref)
    assert np.allclose(ctl.initial_state(), expect)
    _, cmd_c = ctl.derivative(0.004, ctl.initial_state(), m1, ref)
    assert cmd_c.thrust == pytest.approx(cmd.thrust)
    assert np.allclose(cmd_c.torque, cmd.torque)


def test_input_jacobian_perturbation_degrades_gracefully():
    """Moderate perturbation (x2) is absorbed by the DOB; the paper calls DOB-CSMC degraded."""
    ref = Reference([0.5, 0.5, -2.0])
    _, xs, _ = fly(HW, lambda t: ref, 5.0, start([0.0, 0.0, -2.0]), jac=2.0)
    assert np.abs(xs[-1, :3] - ref.position).max() < 0.01


# -- configuration errors: one line naming file, key and rule ---------------------------------

GOOD = DEFAULT_GAINS.read_text()


def _bad(tmp_path: Path, text: str) -> str:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as ei:
        load_gains(p, 0.004)
    msg = str(ei.value)
    assert "\n" not in msg and str(p) in msg
    return msg


def test_rejects_unknown_key(tmp_path):
    msg = _bad(tmp_path, GOOD.replace("translational:\n", "translational:\n  lamda: 2.0\n", 1))
    assert "translational.lamda" in msg and "unknown key" in msg


def test_rejects_missing_key(tmp_path):
    msg = _bad(tmp_path, GOOD.replace("  observer_bandwidth: 60.0", "  # removed", 1))
    assert "rotational.observer_bandwidth" in msg and "missing" in msg


def test_rejects_non_positive_and_wrong_type(tmp_path):
    msg = _bad(tmp_path, GOOD.replace("lambda: 2.0", "lambda: -2.0", 1))
    assert "translational.lambda[0]" in msg and "> 0" in msg
    msg = _bad(tmp_path, GOOD.replace("phi: [1.0, 1.0, 1.0]", "phi: [1.0, a, 1.0]", 1))
    assert "rotational.phi[1]" in msg
    msg = _bad(tmp_path, GOOD.replace("eta: 1.0", "eta: [1.0, 1.0]", 1))
    assert "translational.eta" in msg and "list of 3" in msg


def test_rejects_observer_unstable_at_period(tmp_path):
    msg = _bad(tmp_path, GOOD.replace("observer_bandwidth: 60.0", "observer_bandwidth: 400", 1))
    assert "rotational.observer_bandwidth" in msg and "T = 0.004" in msg
    # the same file is fine for a faster control period
    p = tmp_path / "bad.yaml"
    assert load_gains(p, 0.001).rotational.bandwidth == 400


def test_build_by_bare_name_and_bad_path():
    assert build(HW, "dob-csmc", 0.004).name == "dob-csmc"
    with pytest.raises(ConfigError, match="file not found"):
        build(HW, "no-such-gains", 0.004)


# -- against the independent rigid-body plant (sim/plant.py), built through the factory -------


def fly_plant(airframe, env, mission, duration, start, dt=0.004, seed=0):
    from offboard.control import build_controller
    from offboard.mission import load_mission
    from sim.environment import load_environment
    from sim.plant import Plant

    af = load_airframe(airframe)
    plant = Plant(af, load_environment(env) if env else None, seed, position=start)
    m = load_mission(mission)
    if m.frame == "relative":
        m = m.with_origin(np.array(start), 0.0)
    c = build_controller("dob-csmc", af, None, dt)
    assert c.name == "dob-csmc"
    c.reset(plant.measurement(0.0), m.reference(0.0))
    err = []
    for k in range(int(round(duration / dt))):
        t = k * dt
        ref = m.reference(t)
        meas = plant.measurement(t)
        cmd = c.update(Measurement(meas.t, meas.position, meas.euler), ref)
        assert cmd.is_finite(), f"non-finite command at t = {t}"
        plant.step(t, dt, thrust=cmd.thrust, torque=cmd.torque)
        err.append([*(plant.position - ref.position),
                    wrap_angle(float(plant.euler[2]) - ref.yaw)])
    return np.array(err)


def test_sim_plant_section5_at_250hz():
    err = fly_plant("paper_sim", "paper_sim", "paper_sim", 12.0, start=(1.0, 1.0, 1.0))
    late = err[int(5.0 / 0.004):]
    rms = np.sqrt(np.mean(late ** 2, axis=0))
    # regression pin (measured 0.88; 0.82 against the Euler model above): the two plants of
    # one law agree to 10 %, which is the independent part of this check
    assert rms.sum() < 1.2, rms


@pytest.mark.slow
def test_sim_plant_hold_circle_hold_in_wind():
    """paper_hw, mean wind 3.2 m/s + Dryden gusts, rotor lag, sensor noise (config/sim/windy):
    the hold and the first 10 s of the circle (the paper's jump at t = 15 s included)."""
    err = fly_plant("paper_hw", "windy", "hold_circle_hold", 25.0, start=(0.0, 0.0, -5.0))
    hold = np.sqrt(np.mean(err[: int(15 / 0.004)] ** 2, axis=0))
    # regression pins (measured 0.015 total, seed 0, and 0.014 m): 3x margin for seeds and
    # platforms; no paper number exists for DOB-CSMC on this plant
    assert hold.sum() < 0.05, hold
    assert np.max(np.abs(err[int(20 / 0.004):, :3])) < 0.05


def test_cli_bad_gains_is_one_line_exit_2(tmp_path, capsys):
    from offboard.cli import main

    p = tmp_path / "bad.yaml"
    p.write_text(GOOD.replace("observer_bandwidth: 15.0", "observer_bandwidth: fast", 1))
    rc = main(["simulate", "--mission", "hold_circle_hold", "--controller", "dob-csmc",
               "--gains", str(p), "--t-end", "0.1"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "translational.observer_bandwidth" in err and str(p) in err


@pytest.mark.slow
@pytest.mark.timeout(170)
def test_flies_hold_circle_hold_through_mavsdk_with_rates_output(tmp_path):
    """End to end: the app flies dob-csmc's body-rate setpoints (rate_lookahead) through
    MAVSDK into the bundled vehicle's PX4-like rate loop, lockstep, calm air.
    Measured: total 0.378 (rates) / 0.376 (actuator), y = 0.34 from the paper's jump at 15 s,
    before the vehicle modelled PX4's 2 Hz yaw torque filter (MC_YAW_TQ_CUTOFF). With it, psi
    is 0.07: DOB-CSMC's 60 rad/s rotational observer has no margin through that 80 ms lag (the
    paper's EHGO gains had none either; config/gains/px4_sih.yaml). A known limitation of this
    baseline on rates output, bounded here so it cannot grow unnoticed."""
    from app_support import fly_against, vehicle

    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission="hold_circle_hold", controller="dob-csmc",
                          output="rates")
    assert res.end == "complete" and res.failsafe is None
    r = res.rmse
    assert r["total"] <= 0.5 and r["x"] <= 0.05 and r["z"] <= 0.05 and r["psi"] <= 0.1, r
