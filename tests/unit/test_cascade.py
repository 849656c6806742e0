"""offboard/control/cascade.py loops and the "pid" baseline (offboard/control/pid.py).

Loop step responses run against a tiny rigid body written here (quaternion kinematics, Euler's
equations, thrust along -z body); the baseline flies sim/plant.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.allocation import Normalizer
from offboard.config import ConfigError
from offboard.control import build_controller
from offboard.control.cascade import (
    AttitudeController,
    AttitudeGains,
    PositionController,
    PositionGains,
    RateController,
    RateGains,
    gains_from_params,
    thrust_to_attitude,
)
from offboard.control.pid import load_gains
from offboard.rotation import (
    dcm_from_quat,
    euler_from_quat,
    quat_from_dcm,
    quat_from_euler,
    quat_mul,
)
from offboard.types import Measurement, Reference
from sim.environment import Environment
from sim.plant import Plant

AF = load_airframe("paper_hw")
DT = 0.004


class Body:
    """Rigid body: NED position/velocity, quaternion body->NED, FRD rates; semi-implicit Euler
    at 1 kHz. Input: collective thrust N (up along -z body) and torque N m."""

    def __init__(self, position=(0.0, 0.0, -5.0)) -> None:
        self.p = np.array(position, dtype=float)
        self.v = np.zeros(3)
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.w = np.zeros(3)

    def step(self, dt: float, thrust: float, torque, dist_torque=(0.0, 0.0, 0.0)) -> None:
        n = max(1, round(dt / 0.001))
        h = dt / n
        J = AF.inertia
        tau = np.asarray(torque, float) + np.asarray(dist_torque, float)
        for _ in range(n):
            acc = np.array([0.0, 0.0, AF.g]) + dcm_from_quat(self.q) @ [0.0, 0.0, -thrust / AF.mass]
            self.w = self.w + h * (tau - np.cross(self.w, J * self.w)) / J
            self.v = self.v + h * acc
            self.p = self.p + h * self.v
            self.q = self.q + h * 0.5 * quat_mul(self.q, np.array([0.0, *self.w]))
            self.q /= np.linalg.norm(self.q)


def loops():
    pos, att, rate = gains_from_params({"MPC_THR_HOVER": AF.hover_thrust})
    return (PositionController(pos, AF.g), AttitudeController(att),
            RateController(rate, Normalizer(AF).torque_scale))


# ------------------------------------------------------------------------- rotation helpers

def test_quaternion_euler_dcm_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(50):
        e = rng.uniform([-1.4, -1.4, -3.1], [1.4, 1.4, 3.1])
        q = quat_from_euler(e)
        assert np.allclose(euler_from_quat(q), e, atol=1e-9)
        assert np.allclose(quat_from_dcm(dcm_from_quat(q)) * np.sign(q[0]), q, atol=1e-9)
        R = dcm_from_quat(q)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)


def test_thrust_to_attitude_hover_yaw_and_tilt():
    q, c = thrust_to_attitude(np.array([0.0, 0.0, -0.4]), 0.7)
    assert c == pytest.approx(0.4)
    assert np.allclose(euler_from_quat(q), [0.0, 0.0, 0.7], atol=1e-12)
    # accelerate north: thrust tilts north, i.e. nose down (theta < 0 in FRD/NED)
    q, _ = thrust_to_attitude(np.array([0.1, 0.0, -0.4]), 0.0)
    phi, theta, psi = euler_from_quat(q)
    assert theta == pytest.approx(-math.atan2(0.1, 0.4)) and abs(phi) < 1e-12
    # and body z is exactly opposite the thrust vector
    assert np.allclose(dcm_from_quat(q)[:, 2], -np.array([0.1, 0, -0.4]) / math.hypot(0.1, 0.4))


# ------------------------------------------------------------------------------- position

def test_position_equilibrium_is_hover_thrust():
    pc = PositionController(PositionGains(thr_hover=0.3), 9.81)
    thr = pc.update(DT, np.array([1.0, 2.0, -3.0]), np.zeros(3), np.array([1.0, 2.0, -3.0]))
    assert np.allclose(thr, [0.0, 0.0, -0.3])


def test_tilt_and_thrust_limits():
    pc = PositionController(PositionGains(thr_hover=0.3, tilt_max=math.radians(30)), 9.81)
    for _ in range(50):
        thr = pc.update(DT, np.zeros(3), np.zeros(3), None, np.array([50.0, 0.0, -50.0]))
    tilt = math.acos(-thr[2] / np.linalg.norm(thr))
    assert tilt <= math.radians(30) + 1e-9
    assert np.linalg.norm(thr) <= 1.0 + 1e-9
    assert np.all(np.abs(pc.vel_int) < 10.0)  # anti-windup kept the integrator bounded


def test_velocity_loop_tracks_a_step():
    pc, ac, rc = loops()
    b = Body()
    vel_sp = np.array([1.0, -0.5, 0.0])
    for k in range(int(12.0 / DT)):
        thr = pc.update(DT, b.p, b.v, None, vel_sp)
        q_sp, coll = thrust_to_attitude(thr, 0.0)
        tau = rc.update(DT, b.w, ac.update(b.q, q_sp))
        b.step(DT, coll * AF.max_total_thrust, tau)
        if k * DT == pytest.approx(1.0):
            assert np.linalg.norm(b.v - vel_sp) < 0.4  # on its way after 1 s
    # PX4's default PI (P 1.8, I 0.4) has a slow pole at ~0.25 1/s: a small overshoot decays
    assert np.allclose(b.v, vel_sp, atol=0.02), b.v
    assert abs(b.p[2] + 5.0) < 0.1  # altitude held while accelerating


# ----------------------------------------------------------------------- attitude and rates

def test_yaw_torque_is_low_passed_like_px4():
    """MC_YAW_TQ_CUTOFF (2 Hz): a yaw-rate step gives a first-order rise of the yaw torque
    (63 % after 1 / (2 pi 2 Hz) = 80 ms), roll untouched."""
    scale = np.ones(3)
    filt = RateController(RateGains(), scale)
    raw = RateController(RateGains(yaw_torque_cutoff=0.0), scale)
    sp = np.array([1.0, 0.0, 1.0])
    n = int(round(0.0796 / DT))
    for _ in range(n):
        tf, tr = filt.update(DT, np.zeros(3), sp), raw.update(DT, np.zeros(3), sp)
    assert tf[0] == pytest.approx(tr[0])
    assert 0.55 < tf[2] / tr[2] < 0.72  # 1 - e^-1 = 0.63 of the unfiltered yaw torque

def test_rate_loop_settles_and_integrator_rejects_a_disturbance():
    # the PID alone: PX4's yaw torque low-pass (MC_YAW_TQ_CUTOFF) off, tested on its own below
    rc = RateController(RateGains(yaw_torque_cutoff=0.0), Normalizer(AF).torque_scale)
    b = Body()
    sp = np.array([1.0, -0.5, 0.3])
    for _ in range(int(0.3 / DT)):
        b.step(DT, AF.mass * AF.g, rc.update(DT, b.w, sp))
    # PX4 default gains on this airframe: ~20 rad/s roll/pitch, ~10 rad/s yaw bandwidth
    assert np.all(np.abs(b.w - sp) < 0.1 * np.abs(sp)), b.w
    # a constant disturbance torque (an off-centre payload): P alone leaves an error of
    # dist / (P * torque_scale) ~ 0.19 rad/s in roll; the I term removes it
    dist = (0.05, -0.03, 0.02)
    for k in range(int(6.0 / DT)):
        b.step(DT, AF.mass * AF.g, rc.update(DT, b.w, sp), dist_torque=dist)
        if k == int(0.3 / DT):
            assert abs(b.w[0] - sp[0]) > 0.1
    assert np.allclose(b.w, sp, atol=0.01), b.w
    assert np.all(np.abs(rc.integral) <= RateGains().int_lim + 1e-12)


def test_attitude_loop_converges_tilt_first():
    ac = AttitudeController(AttitudeGains())
    rc = RateController(RateGains(), Normalizer(AF).torque_scale)
    b = Body()
    target = np.array([0.35, -0.2, 1.0])
    q_sp = quat_from_euler(target)
    tilt_err_05 = yaw_err_05 = None
    for k in range(int(4.0 / DT)):
        tau = rc.update(DT, b.w, ac.update(b.q, q_sp))
        b.step(DT, AF.mass * AF.g, tau)
        if k == int(0.5 / DT):
            e = euler_from_quat(b.q) - target
            tilt_err_05, yaw_err_05 = np.abs(e[:2]).max(), abs(e[2])
    assert np.allclose(euler_from_quat(b.q), target, atol=0.01)
    # yaw weight 0.4: roll/pitch converge before yaw does
    assert tilt_err_05 < 0.1 and yaw_err_05 > tilt_err_05


def test_yaw_rate_feedforward_is_projected_into_body_axes():
    ac = AttitudeController(AttitudeGains())
    phi = 0.3
    q = quat_from_euler([phi, 0.0, 0.4])
    rates = ac.update(q, q, yaw_rate_ff=0.5)  # no attitude error: only the feedforward
    assert np.allclose(rates, [0.0, 0.5 * math.sin(phi), 0.5 * math.cos(phi)], atol=1e-12)


def test_rate_setpoints_are_limited():
    ac = AttitudeController(AttitudeGains())
    rates = ac.update(np.array([1.0, 0, 0, 0]), quat_from_euler([3.0, 0.0, 0.0]))
    assert np.all(np.abs(rates) <= AttitudeGains().rate_max + 1e-12)


# ------------------------------------------------------------------------ the pid baseline

def _fly_pid(ref_fn, seconds, measured_rates=True, position=(0.3, -0.2, -2.0)):
    plant = Plant(AF, Environment(), 1, position=position)
    ctl = build_controller("pid", AF)
    t = 0.0
    err = []
    m = plant.measurement(t)
    ctl.reset(m, ref_fn(0.0))
    while t < seconds - 1e-9:
        m = plant.measurement(t)
        if not measured_rates:
            m = Measurement(m.t, m.position, m.euler)
        r = ref_fn(t)
        cmd = ctl.update(m, r)
        assert cmd.is_finite()
        plant.step(t, DT, thrust=cmd.thrust, torque=cmd.torque)
        t += DT
        err.append(plant.position - ref_fn(t).position)
    return np.array(err), cmd


def test_pid_holds_hover_from_an_offset():
    err, cmd = _fly_pid(lambda t: Reference([0.0, 0.0, -2.5]), 8.0)
    assert np.abs(err[-1]).max() < 0.02
    assert cmd.thrust == pytest.approx(AF.mass * AF.g, rel=0.02)
    assert np.allclose(cmd.torque, 0.0, atol=1e-3)


def _circle(t, r=2.5, w=math.pi / 10):
    return Reference([r * math.cos(w * t) - r, r * math.sin(w * t), -2.5],
                     [-r * w * math.sin(w * t), r * w * math.cos(w * t), 0.0],
                     [-r * w * w * math.cos(w * t), -r * w * w * math.sin(w * t), 0.0])


@pytest.mark.parametrize("measured", [True, False], ids=["ekf-rates", "differenced"])
def test_pid_tracks_the_section_6_4_circle(measured):
    err, _ = _fly_pid(_circle, 25.0, measured_rates=measured, position=(0.0, 0.0, -2.5))
    rms = np.sqrt((err[int(5 / DT):] ** 2).mean(axis=0))
    assert np.all(rms < 0.06), rms


def test_pid_command_fields():
    ctl = build_controller("pid", AF)
    m = Measurement(0.0, [0, 0, -1.0], [0.0, 0.0, 0.2], np.zeros(3), np.zeros(3))
    cmd = ctl.update(m, Reference([1.0, 0, -1.0], yaw=0.2))
    assert ctl.name == "pid" and ctl.dt == 0.004
    assert cmd.attitude[2] == pytest.approx(0.2)
    assert cmd.attitude[1] < 0  # pitch down to go north
    assert cmd.body_rates[1] < 0
    assert {"velocity", "body_rates", "vel_int", "rate_int"} <= set(cmd.estimates)


def test_pid_gains_validation(tmp_path):
    g = load_gains(None, AF)
    assert g.params["MPC_THR_HOVER"] == pytest.approx(AF.hover_thrust)
    assert g.params["MC_ROLL_P"] == 6.5
    cases = {
        "params: {MPC_XY_PP: 1.0}\n": r"params.MPC_XY_PP: unknown key",
        "params: {MC_ROLL_P: -1}\n": r"params.MC_ROLL_P: expected a number >= 0",
        "params: {MC_ROLL_P: fast}\n": r"params.MC_ROLL_P: expected a number",
        "params: {MPC_THR_MIN: 0.5, MPC_THR_MAX: 0.4}\n": r"params.MPC_THR_MIN: expected",
        "params: {MPC_TILTMAX_AIR: 95}\n": r"params.MPC_TILTMAX_AIR: expected a number <= 89",
        "params: {}\nestimator: {velocity_cutoff: 0}\n": r"estimator.velocity_cutoff",
        "params: {}\nspare: 1\n": r"spare: unknown key",
        "extends: nope\nparams: {}\n": r"bad.yaml: extends: no gains file 'nope'",
        "extends: bad\nparams: {}\n": r"bad.yaml: extends: expected another pid gains file",
    }
    for text, msg in cases.items():
        f = tmp_path / "bad.yaml"
        f.write_text(text)
        with pytest.raises(ConfigError, match=msg) as e:
            build_controller("pid", AF, gains=f)
        assert "\n" not in str(e.value) and "bad.yaml" in str(e.value)
    # a file named like the bundled one may still build on it
    own = tmp_path / "pid.yaml"
    own.write_text("extends: pid\nparams: {MPC_XY_P: 1.2}\n")
    g = load_gains(own, AF)
    assert g.params["MPC_XY_P"] == 1.2 and g.params["MC_ROLL_P"] == 6.5


def _section5(t):
    s, c = math.sin(t), math.cos(t)
    return Reference([5 * s, 5 * c, 5 * s], [5 * c, -5 * s, 5 * c], [-5 * s, -5 * c, -5 * s])


def test_pid_tracks_the_section_5_reference_only_with_px4_limits_opened():
    af = load_airframe("paper_sim")
    rms = {}
    for gains in ("pid", "pid_agile"):
        plant = Plant(af, Environment(), 0, position=(0.0, 5.0, 0.0), velocity=(5.0, 0.0, 5.0))
        ctl = build_controller("pid", af, gains=gains)
        ctl.reset(plant.measurement(0.0), _section5(0.0))
        t, err = 0.0, []
        while t < 15.0 - 1e-9:
            cmd = ctl.update(plant.measurement(t), _section5(t))
            plant.step(t, DT, thrust=cmd.thrust, torque=cmd.torque)
            t += DT
            err.append(plant.position - _section5(t).position)
        rms[gains] = np.sqrt((np.array(err)[int(5 / DT):] ** 2).mean(axis=0))
    # stock PX4 clamps the climb/descent speed (3 / 1.5 m/s) below the reference's 5 m/s
    assert rms["pid"][2] > 2.0
    # opened limits + coupled tilt: it follows; what is left is the attitude loop's lag
    assert np.all(rms["pid_agile"] < 0.7), rms["pid_agile"]
    assert rms["pid_agile"][2] < 0.1
