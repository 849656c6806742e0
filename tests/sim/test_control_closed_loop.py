"""Closed loop against the independent rigid-body plant (sim/plant.py): hover, the Section 5
reference at 250 Hz, hold/circle/hold in wind, and the continuous form under a stiff solver.
(The paper's tables themselves are reproduced by offboard reproduce, not here.)"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from offboard.airframe import load_airframe
from offboard.control import build_controller, load_gains
from offboard.mission import load_mission
from offboard.rotation import euler_from_quat
from offboard.types import Measurement, Reference
from sim.environment import load_environment
from sim.plant import Plant


def fly(controller, gains, airframe, env, mission, duration, start=(0.0, 0.0, -5.0),
        dt=0.004, seed=0):
    """Fly `mission` (relative missions start at `start`) for `duration` s; return the errors
    (x, y, z, psi) per period and the last command."""
    af = load_airframe(airframe)
    plant = Plant(af, load_environment(env), seed, position=start)
    m = load_mission(mission)
    if m.frame == "relative":
        m = m.with_origin(np.array(start), 0.0)
    c = build_controller(controller, af, gains, dt)
    c.reset(plant.measurement(0.0), m.reference(0.0))
    err = []
    cmd = None
    for k in range(int(round(duration / dt))):
        t = k * dt
        ref = m.reference(t)
        cmd = c.update(plant.measurement(t), ref)
        assert cmd.is_finite(), f"non-finite command at t = {t}"
        plant.step(t, dt, thrust=cmd.thrust, torque=cmd.torque)
        e = plant.position - ref.position
        err.append([*e, math.remainder(float(plant.euler[2]) - ref.yaw, 2 * math.pi)])
    return np.array(err), cmd


def rmse(err, t0=0.0, dt=0.004):
    r = np.sqrt(np.mean(err[int(t0 / dt):] ** 2, axis=0))
    return {"x": r[0], "y": r[1], "z": r[2], "psi": r[3], "total": float(r.sum())}


@pytest.mark.parametrize("controller", ["ehgo-rls-di", "ehgo-fl"])
def test_holds_hover(controller):
    af = load_airframe("paper_hw")
    plant = Plant(af, None, 0, position=(1.0, -2.0, -5.0))
    c = build_controller(controller, af)
    meas = plant.measurement(0.0)
    ref = Reference([1.0, -2.0, -5.0], yaw=0.0)
    c.reset(meas, ref)
    for k in range(1250):  # 5 s
        cmd = c.update(plant.measurement(k * 0.004), ref)
        plant.step(k * 0.004, 0.004, thrust=cmd.thrust, torque=cmd.torque)
    assert np.allclose(plant.position, [1.0, -2.0, -5.0], atol=1e-6)
    assert cmd.thrust == pytest.approx(af.mass * af.g, rel=1e-6)
    assert np.allclose(cmd.torque, 0.0, atol=1e-9)


@pytest.mark.parametrize("controller", ["ehgo-rls-di", "ehgo-fl"])
def test_tracks_section5_reference_at_250hz(controller):
    """Section 5's reference and disturbances with the Section 6.1 (discrete) gains."""
    err, _ = fly(controller, "paper_discrete", "paper_sim", "paper_sim", "paper_sim", 12.0,
                 start=(1.0, 1.0, 1.0))
    r = rmse(err, t0=2.0)
    assert r["total"] < 0.2, r
    assert np.max(np.abs(err[int(2.0 / 0.004):, :3])) < 0.15


def test_flies_hold_circle_hold_in_wind():
    """paper_hw at 250 Hz, mean wind 3.2 m/s + Dryden gusts, rotors with lag, sensor noise;
    the first 25 s (hold, then the circle with the paper's jump at t = 15 s)."""
    err, _ = fly("ehgo-rls-di", "paper_hw", "paper_hw", "windy", "hold_circle_hold", 25.0)
    hold = rmse(err[: int(15 / 0.004)])
    assert hold["total"] < 1.0, hold
    assert np.max(np.abs(err[int(20 / 0.004):, :3])) < 1.5


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # scipy's num_jac
def test_continuous_form_under_a_stiff_solver():
    """Plant (sim.plant.derivative) and controller (derivative) integrated together by Radau
    for the first T s of Section 5 (paper_sim gains and initial conditions)."""
    T = 2.0
    af = load_airframe("paper_sim")
    plant = Plant(af, load_environment("paper_sim"), 0, position=(1, 1, 1),
                  velocity=(0.2, -0.1, 0.1))
    m = load_mission("paper_sim")
    c = build_controller("ehgo-rls-di", af, "paper_sim")
    x0p = plant.state.copy()
    c.reset(plant.measurement(0.0), m.reference(0.0))
    xc0 = c.initial_state()
    n_p = x0p.size

    def meas_of(t, xp):
        plant.set_state(xp, t)
        return Measurement(t, xp[0:3], euler_from_quat(xp[6:10]))

    def rhs(t, z):
        meas = meas_of(t, z[:n_p])
        dxc, cmd = c.derivative(t, z[n_p:], meas, m.reference(t))
        u = np.array([cmd.thrust, *cmd.torque])
        return np.concatenate([plant.derivative(t, z[:n_p], u), dxc])

    sol = solve_ivp(rhs, (0.0, T), np.concatenate([x0p, xc0]), method="Radau",
                    rtol=1e-5, atol=1e-7)
    assert sol.success
    zT = sol.y[:, -1]
    e0 = np.linalg.norm(x0p[0:3] - m.reference(0.0).position)
    eT = np.linalg.norm(zT[0:3] - m.reference(T).position)
    assert eT < 0.3 * e0, (e0, eT)
    # the observer has converged to the true position
    assert np.allclose(zT[n_p + np.array([0, 2, 4])], zT[0:3], atol=1e-3)


def _hold_in_wind(gains, seconds=20.0):
    af = load_airframe("paper_hw")
    plant = Plant(af, load_environment("windy"), 0, position=(0.0, 0.0, -5.0))
    c = build_controller("ehgo-rls-di", af, gains)
    ref = Reference([0.0, 0.0, -5.0])
    c.reset(plant.measurement(0.0), ref)
    err, sig = [], []
    for k in range(int(seconds / 0.004)):
        t = k * 0.004
        cmd = c.update(plant.measurement(t), ref)
        plant.step(t, 0.004, thrust=cmd.thrust, torque=cmd.torque)
        if t > seconds / 2:
            err.append(plant.position - ref.position)
            sig.append(cmd.estimates["sigma_X"].copy())
    return np.mean(err, axis=0), np.mean(sig, axis=0)


def test_the_two_section_6_4_readings_in_mean_wind():
    """paper_hw_ekf (velocity, sigma) rejects the mean drag of a 3.2 m/s wind; paper_hw
    (position, velocity; no sigma) holds with the offset its steady state predicts:
    velocity-estimate bias eps3 a1/a2 sigma, so offset = sigma (1 + kx2 eps3 a1/a2) / kx1."""
    e_ekf, sigma = _hold_in_wind("paper_hw_ekf")
    assert np.all(np.abs(e_ekf) < 0.03), e_ekf
    e_pos, _ = _hold_in_wind("paper_hw")
    g = load_gains("paper_hw")
    a1, a2 = g.observer.alpha_translational
    gain = (1.0 + np.array(g.kx2) * g.eps3 * a1 / a2) / np.array(g.kx1)
    predicted = gain * sigma  # error = x - x_r is along the disturbance
    assert abs(predicted[1]) > 0.2
    assert e_pos[1] == pytest.approx(predicted[1], rel=0.2), (e_pos, predicted)


def test_px4_sih_gains_beat_the_papers_and_keep_its_delay_tolerance():
    """config/gains/px4_sih.yaml's claim, offline (rotors with the SIH's 50 ms lag, calm air,
    the link-fault mission): its (s + 2)(s + 4) position gains track better than the paper's,
    and with a 32 ms control delay it still flies (measured 0.094; an (s + 8)^2 attitude loop,
    tried and rejected, diverges there)."""
    from offboard.simulate import Scenario, simulate

    def total(gains, delay=0):
        r = simulate("ehgo-rls-di", "linkfault", airframe="px4_sih", env="default",
                     gains=gains, output="rotors", scenario=Scenario(delay_periods=delay))
        assert not r.diverged, (gains, delay, r.reason)
        return r.rmse["total"]

    ours, paper = total("px4_sih"), total("px4_sih_paper")
    assert ours < 0.6 * paper, (ours, paper)  # measured 0.040 against 0.093
    assert total("px4_sih", delay=8) < 0.2
