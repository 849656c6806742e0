"""The "pid" baseline: the PX4-style cascade a user would otherwise fly.

    position P -> velocity PID (+ reference velocity / acceleration feedforward)
      -> thrust vector -> attitude setpoint (reference yaw) -> attitude P (+ yaw-rate ff)
      -> body-rate PID -> torques

Every loop is offboard/control/cascade.py, the same code the bundled vehicle's autopilot runs.
Gains: config/controllers/pid.yaml, PX4 parameter names and PX4 v1.14 default values
(MPC_THR_HOVER defaults to the airframe's m g / (4 f_max)). The rate loop's PX4-normalised
torque is scaled to N m by offboard.allocation.Normalizer (1 unit = the largest torque at
hover), the same scale the vehicle uses for actuator setpoints.

State feedback, unlike the EHGO controllers: PX4's EKF gives the cascade velocity and body
rates, so this controller uses Measurement.velocity and Measurement.body_rates when present.
When absent (pure position + attitude telemetry) it derives them: velocity as the backward
difference of position, body rates from the backward difference of the Euler angles mapped
through the ZYX kinematics (p = phi' - sin(theta) psi', ...), each through a first-order
low-pass (estimator.velocity_cutoff / rate_cutoff Hz). That adds lag the EKF would not.

Command: thrust N (collective), torque N m, attitude = (phi_v, theta_v, psi_r) of the attitude
setpoint, body_rates = the attitude loop's rate setpoint (what the "rates" output sends; the
vehicle's own rate loop then tracks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard.airframe import Airframe
from offboard.allocation import Mixer, Normalizer
from offboard.config import CONFIG_DIR, ConfigError, Section, resolve
from offboard.control.cascade import (
    POSITION_PARAMS,
    RATE_AXES,
    AttitudeController,
    PositionController,
    RateController,
    gains_from_params,
    thrust_to_attitude,
)
from offboard.control.timing import MAX_STEP_PERIODS, sample_interval
from offboard.rotation import euler_from_quat, quat_from_euler, wrap_angle
from offboard.types import Command, Measurement, Reference

CONTROLLERS_DIR = CONFIG_DIR / "controllers"
DEFAULT_GAINS = "pid"

# Every PX4 name pid.yaml may set: (min, max) of what is accepted.
_ANGLE_PARAMS = {"MPC_TILTMAX_AIR": (1.0, 89.0), "MC_ROLLRATE_MAX": (1.0, 1800.0),
                 "MC_PITCHRATE_MAX": (1.0, 1800.0), "MC_YAWRATE_MAX": (1.0, 1800.0)}
_ATT_PARAMS = ("MC_ROLL_P", "MC_PITCH_P", "MC_YAW_P", "MC_YAW_WEIGHT")


def _known_params() -> dict[str, tuple[float, float]]:
    known: dict[str, tuple[float, float]] = {n: (0.0, math.inf) for n in POSITION_PARAMS}
    known.update({"MPC_THR_MIN": (0.0, 1.0), "MPC_THR_MAX": (0.0, 1.0),
                  "MPC_THR_HOVER": (0.01, 0.99), "MPC_THR_XY_MARG": (0.0, 0.5),
                  "MPC_ACC_DECOUPLE": (0.0, 1.0)})
    known.update(_ANGLE_PARAMS)
    known.update({n: (0.0, math.inf) for n in _ATT_PARAMS})
    known["MC_YAW_WEIGHT"] = (0.0, 1.0)
    for pre, lim in RATE_AXES:
        for suffix in ("_P", "_I", "_D", "_FF", "_K"):
            known[pre + suffix] = (0.0, math.inf)
        known[lim + "_INT_LIM"] = (0.0, 1.0)
    return known


@dataclass
class PidGains:
    """Validated pid.yaml: PX4-named params, estimator cutoffs (Hz), the source file."""

    params: dict[str, float]
    velocity_cutoff: float = 10.0
    rate_cutoff: float = 30.0
    file: str = ""


def load_gains(path: str | Path | None = None, airframe: Airframe | None = None) -> PidGains:
    """Load config/controllers/pid.yaml (or a path / bare name); one-line ConfigError on any
    unknown key, non-number or out-of-range value."""
    return _load(path, airframe, depth=0)


def _load(path: str | Path | None, airframe: Airframe | None, depth: int) -> PidGains:
    p = resolve(path or DEFAULT_GAINS, CONTROLLERS_DIR)
    s = Section.from_file(p)
    s.string("name", "pid")
    s.string("source", "")
    params: dict[str, float] = {}
    if s.has("extends"):
        # `extends: pid` starts from another pid gains file and overrides some of its params
        base = s.string("extends")
        base_path, itself = None, False
        for d in (p.parent, CONTROLLERS_DIR):  # beside this file first, then the bundled ones
            try:
                cand = resolve(base, d)
            except ConfigError:
                continue
            if cand.resolve() == p.resolve():
                itself = True  # a user's pid.yaml saying `extends: pid` means the bundled one
                continue
            base_path = cand
            break
        if base_path is None:
            raise s.error("extends", "expected another pid gains file (no cycles)" if itself
                          else f"no gains file {base!r}")
        s.check("extends", depth < 4, "expected at most 4 levels of extends")
        params.update(_load(base_path, None, depth + 1).params)
    ps = s.section("params")
    known = _known_params()
    for name in ps.data:
        if name not in known:
            raise ps.error(str(name), "unknown key (misspelt?)")
        lo, hi = known[name]
        params[name] = ps.number(name, min=lo, max=None if math.isinf(hi) else hi)
    ps.done()
    if "MPC_THR_HOVER" not in params and airframe is not None:
        params["MPC_THR_HOVER"] = airframe.hover_thrust
    thr_min = params.get("MPC_THR_MIN", 0.12)
    thr_max = params.get("MPC_THR_MAX", 1.0)
    ps.check("MPC_THR_MIN", thr_min < thr_max, f"expected MPC_THR_MIN < MPC_THR_MAX ({thr_max})")
    hover = params.get("MPC_THR_HOVER", 0.5)
    ps.check("MPC_THR_HOVER", thr_min < hover < thr_max,
             f"expected MPC_THR_MIN < MPC_THR_HOVER < MPC_THR_MAX, got {hover:g}")
    est = s.section("estimator", {})
    vc = est.number("velocity_cutoff", 10.0, positive=True)
    rc = est.number("rate_cutoff", 30.0, positive=True)
    est.done()
    s.done()
    return PidGains(params, vc, rc, str(p))


def _lowpass(prev: np.ndarray | None, new: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    if prev is None:
        return new
    a = dt / (1.0 / (2.0 * math.pi * cutoff_hz) + dt)
    return prev + a * (new - prev)


class PidController:
    """PX4-style cascade behind the Controller protocol (name "pid"); dt control period, s."""

    name = "pid"

    def __init__(self, airframe: Airframe, gains: PidGains, dt: float = 0.004) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.airframe = airframe
        self.gains = gains
        self.dt = float(dt)
        pos, att, rate = gains_from_params(gains.params)
        self.normalizer = Normalizer(airframe)
        self.mixer = Mixer(airframe)
        self.pos = PositionController(pos, airframe.g)
        self.att = AttitudeController(att)
        self.rate = RateController(rate, self.normalizer.torque_scale)
        self.max_thrust = airframe.max_total_thrust
        self._prev: Measurement | None = None
        self._vel: np.ndarray | None = None
        self._rates: np.ndarray | None = None
        self._sat = (np.zeros(3, bool), np.zeros(3, bool))

    def reset(self, meas: Measurement, ref: Reference) -> None:
        self.pos.reset()
        self.att.reset()
        self.rate.reset()
        self._prev = meas
        self._vel = None if meas.velocity is None else meas.velocity.copy()
        self._rates = None if meas.body_rates is None else meas.body_rates.copy()
        self._sat = (np.zeros(3, bool), np.zeros(3, bool))

    def _estimate(self, meas: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """Velocity (NED m/s) and body rates (FRD rad/s): measured, or differenced + filtered."""
        prev = self._prev
        h = meas.t - prev.t if prev is not None else 0.0
        if meas.velocity is not None:
            vel = meas.velocity
        elif prev is None or not h > 0:
            vel = self._vel if self._vel is not None else np.zeros(3)
        else:
            vel = _lowpass(self._vel, (meas.position - prev.position) / h, h,
                           self.gains.velocity_cutoff)
        if meas.body_rates is not None:
            rates = meas.body_rates
        elif prev is None or not h > 0:
            rates = self._rates if self._rates is not None else np.zeros(3)
        else:
            d = meas.euler - prev.euler
            d[2] = wrap_angle(d[2])  # psi wraps at +-pi
            phi, theta = meas.euler[0], meas.euler[1]
            dphi, dtheta, dpsi = d / h
            raw = np.array([
                dphi - math.sin(theta) * dpsi,
                math.cos(phi) * dtheta + math.sin(phi) * math.cos(theta) * dpsi,
                -math.sin(phi) * dtheta + math.cos(phi) * math.cos(theta) * dpsi,
            ])
            rates = _lowpass(self._rates, raw, h, self.gains.rate_cutoff)
        self._vel, self._rates = vel, rates
        return vel, rates

    def update(self, meas: Measurement, ref: Reference) -> Command:
        if self._prev is None:
            self.reset(meas, ref)
        vel, rates = self._estimate(meas)
        # integrate over the true sample interval (offboard.control.timing)
        dt = sample_interval(meas.t, None if self._prev is meas else self._prev.t, self.dt,
                             MAX_STEP_PERIODS * self.dt)
        self._prev = meas
        q = quat_from_euler(meas.euler)
        thr = self.pos.update(dt, meas.position, vel, ref.position, ref.velocity,
                              ref.acceleration)
        q_sp, collective = thrust_to_attitude(thr, ref.yaw)
        rates_sp = self.att.update(q, q_sp, ref.yaw_rate)
        torque = self.rate.update(dt, rates, rates_sp, *self._sat)
        thrust = collective * self.max_thrust
        # actuator saturation (as the vehicle's mixer would clip) freezes the rate integrators
        _, tau_out = self.mixer.saturate_wrench(thrust, torque)
        self._sat = (tau_out + 1e-9 < torque, tau_out - 1e-9 > torque)
        att = euler_from_quat(q_sp)
        att[2] = ref.yaw
        return Command(
            thrust=thrust,
            torque=torque,
            attitude=att,
            body_rates=rates_sp,
            estimates={"velocity": np.array(vel, dtype=float),
                       "body_rates": np.array(rates, dtype=float),
                       "vel_int": self.pos.vel_int.copy(),
                       "rate_int": self.rate.integral.copy()},
        )


def build(airframe: Airframe, gains: str | Path | None = None, dt: float = 0.004
          ) -> PidController:
    """Factory hook used by offboard.control.build_controller("pid", ...)."""
    return PidController(airframe, load_gains(gains, airframe), dt)
