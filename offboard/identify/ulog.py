"""A PX4 ULog -> the identification fits (offboard.identify.fit): which topics, which window.

Topics: vehicle_torque_setpoint (the rate loop's normalised torque, at its publication time:
that is when it acts), vehicle_angular_velocity (gyro rate, at its sample time), actuator_motors
(rotor commands, relative thrust), vehicle_acceleration (body specific force), vehicle_attitude
and vehicle_local_position (body-z velocity for the drag term), vehicle_status (the window),
hover_thrust_estimate (PX4's own hover thrust, reported beside ours as a check). PX4's default
log profile writes the torque setpoint at 50 Hz and the motors at 10 Hz in SITL (logger
logged_topics.cpp), too coarse for a 50 ms motor lag: the identification flight needs
SDLOG_PROFILE bit 3 (system identification: these topics at full rate), and identify refuses
with that advice otherwise.

Torque input: the torque the rotors were asked for, rebuilt from actuator_motors through PX4's
quad-X allocation (QUAD_X_TORQUE: per unit of roll or pitch each rotor moves by 1/sqrt(2), per
unit of yaw by 1; rotor order and signs of PX4's quad X, as SIH's sih.cpp applies them), not
vehicle_torque_setpoint: when the allocator saturates (a yaw doublet on a heavy quad asked 0.77
and the rotors gave 0.42) the setpoint overstates the torque and the authority comes out low.
Without actuator_motors at full rate the setpoint is used.

Gyro filter: vehicle_angular_velocity is the gyro through PX4's second-order low-pass
(IMU_GYRO_CUTOFF, 40 Hz by default: 5.6 ms of lag at low frequency). The rate fit applies the
same filter to its model (fit.butterworth2, designed on the fit's 2 ms grid), searches delays
down to MIN_DELAY, and smooths with SMOOTH; each axis's delay is then reported with the
filter's group delay added back, as the delay a controller on that rate sees. Notch filters
(IMU_GYRO_NF*, IMU_GYRO_DNF_EN) are not modelled: the header says so when one is on.

Closed loop: PX4's rate loop turns gyro noise into torque, so the logged torque is correlated
with the rate's noise and ordinary least squares reads the motor lag low (light SIH quad,
doublet flight: 25.0 ms for SIH's 27.95). The fit uses vehicle_rates_setpoint (the app's
rate command, which that noise barely reaches) as its instrument: two-stage least squares
(fit.fit_rate_axis). On seven PX4 SITL logs of three SIH quads this gave 26.3-28.3 ms (light),
46.5-46.9 (default, 47.97) and 75.6-81.2 (heavy, 77.98) per axis, and a delay of -1.3 to -4.7 ms
before the filter's, where SIH's ground-truth rate gives -1.9 ms (docs/identify.md).

Window: the longest stretch in OFFBOARD (nav_state 14), else the longest airborne stretch
(vehicle_land_detected), less `trim` s at each end; or the caller's (t0, t1) boot time s.

PX4's thrust model: actuator_motors carries relative thrust; with THR_MDL_FAC = k0 > 0 PX4
outputs the signal s with k0 s^2 + (1 - k0) s = that thrust, and the vehicle's real curve is
fitted against s, so the curvature found is the vehicle's, whatever k0 PX4 had.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from offboard.identify.fit import (
    AXES,
    AxisFit,
    Estimate,
    NotExcited,
    ThrustFit,
    butterworth2,
    butterworth2_delay,
    fit_axes,
    fit_thrust,
)
from offboard.ulog import load, topic

H = 0.002  # s, the uniform grid the fits run on
OFFBOARD = 14  # vehicle_status.nav_state NAVIGATION_STATE_OFFBOARD
TOPICS = ("vehicle_torque_setpoint", "vehicle_angular_velocity", "actuator_motors",
          "vehicle_acceleration", "vehicle_attitude", "vehicle_local_position", "vehicle_status",
          "vehicle_land_detected", "hover_thrust_estimate", "vehicle_rates_setpoint")
#: normalised (roll, pitch, yaw) torque from the four rotor commands of a PX4 quad X (rows)
QUAD_X_TORQUE = np.array([[-1.0, 1.0, 1.0, -1.0], [1.0, -1.0, 1.0, -1.0],
                          [1.0, 1.0, -1.0, -1.0]]) * np.array([[2 ** 0.5 / 4], [2 ** 0.5 / 4],
                                                               [0.25]])
MAX_PERIOD = 0.006  # s: a topic logged slower than ~170 Hz cannot resolve the motor lag
MAX_SETPOINT_PERIOD = 0.05  # s: the rate setpoint is an instrument, not a regressor: 20 Hz will
#                             do (PX4 logs it at 50 Hz)
MIN_DELAY = -0.010  # s: SIH's commands act about 2 ms before their actuator_motors timestamp
SMOOTH = 0.016  # s, Gaussian sigma: 8 ms left 19-24 ms of the light quad's roll lag (noise fed
#                 back by PX4's rate loop biases the fit); 16 and 24 ms gave 27-29 ms


@dataclass(frozen=True)
class Identification:
    """Everything offboard identify found in one log: the window (boot time s), the fits
    (None where refused, with the reason in `refused`), PX4's parameters of interest."""

    log: str
    window: tuple[float, float]
    axes: dict[str, AxisFit]
    thrust: ThrustFit | None
    refused: dict[str, str]
    px4_hover: float | None
    params: dict[str, float]
    notes: tuple[str, ...] = ()

    @property
    def motor_tau(self) -> tuple[float, float]:
        """Motor time constant s and its error: the rate axes' estimates weighted by 1/sigma^2."""
        return _combine([f.tau for f in self.axes.values()])

    @property
    def delay(self) -> tuple[float, float]:
        """Delay command to rotor s and its error, combined like motor_tau."""
        return _combine([f.delay for f in self.axes.values()])


def _combine(ests) -> tuple[float, float]:
    if not ests:
        return math.nan, math.nan
    w = np.array([1.0 / max(e.sigma, 1e-4) ** 2 for e in ests])
    v = np.array([e.value for e in ests])
    mean = float(np.sum(w * v) / np.sum(w))
    # spread between axes counts too: the axes share the motors
    sd = max(float(1.0 / math.sqrt(np.sum(w))), float(np.std(v)))
    return mean, sd


def _window(ul, trim: float) -> tuple[float, float]:
    def longest(t: np.ndarray, on: np.ndarray, t_end: float) -> tuple[float, float] | None:
        best, start = None, None
        for ti, o in zip(t.tolist() + [t_end], on.tolist() + [False], strict=True):
            if o and start is None:
                start = ti
            elif not o and start is not None:
                if best is None or ti - start > best[1] - best[0]:
                    best = (start, ti)
                start = None
        return best

    t_end = ul.last_timestamp * 1e-6
    try:
        st = topic(ul, "vehicle_status")
        w = longest(st["t"], st["nav_state"] == OFFBOARD, t_end)
    except KeyError:
        w = None
    if w is None:
        ld = topic(ul, "vehicle_land_detected")
        w = longest(ld["t"], ld["landed"] == 0, t_end)
    if w is None:
        raise NotExcited("the log has no offboard or airborne stretch to identify from")
    return w[0] + trim, w[1] - trim


def _need(ul, name: str) -> dict[str, np.ndarray]:
    try:
        d = topic(ul, name)
    except KeyError:
        raise NotExcited(f"the log has no {name}: log it (SDLOG_PROFILE bit 3, system "
                         f"identification)") from None
    return d


def _rate_check(name: str, t: np.ndarray, t0: float, t1: float,
                max_period: float = MAX_PERIOD) -> None:
    sel = (t >= t0) & (t <= t1)
    if np.count_nonzero(sel) < 10:
        raise NotExcited(f"{name}: fewer than 10 samples in the window {t0:.1f}-{t1:.1f} s")
    period = float(np.median(np.diff(t[sel])))
    if period > max_period:
        raise NotExcited(f"{name} is logged at {1 / period:.0f} Hz: need >= "
                         f"{1 / max_period:.0f} Hz (set SDLOG_PROFILE bit 3, system "
                         f"identification, e.g. 9, before the flight)")


def _grid(t_src: np.ndarray, v: np.ndarray, tg: np.ndarray, hold: bool) -> np.ndarray:
    if hold:  # a command acts from its publication until the next
        i = np.clip(np.searchsorted(t_src, tg, side="right") - 1, 0, len(t_src) - 1)
        return v[i]
    return np.interp(tg, t_src, v)


def _body_z_velocity(q: dict, lp: dict, tg: np.ndarray) -> np.ndarray:
    """Body-z velocity m/s: the NED velocity projected on the body z axis (third column of R)."""
    qw, qx, qy, qz = (_grid(q["t"], q[f"q[{i}]"], tg, False) for i in range(4))
    v = [_grid(lp["t"], lp[k], tg, False) for k in ("vx", "vy", "vz")]
    zx = 2 * (qx * qz + qw * qy)
    zy = 2 * (qy * qz - qw * qx)
    zz = 1 - 2 * (qx * qx + qy * qy)
    return zx * v[0] + zy * v[1] + zz * v[2]


def identify_ulog(path: str | Path, window: tuple[float, float] | None = None,
                  trim: float = 1.0) -> Identification:
    """Run every fit on one PX4 ULog. A fit the window cannot support is left out with its
    one-line reason in .refused; a log that supports none raises NotExcited."""
    ul = load(path, TOPICS)
    params = {k: float(v) for k, v in ul.initial_parameters.items()
              if k.startswith(("SIH_", "THR_MDL_FAC", "MC_", "MPC_THR_HOVER", "SDLOG_", "IMU_"))}
    t0, t1 = window if window is not None else _window(ul, trim)
    tg = np.arange(t0, t1, H)
    refused: dict[str, str] = {}
    axes: dict[str, AxisFit] = {}
    notes: tuple[str, ...] = ()
    try:
        av = _need(ul, "vehicle_angular_velocity")
        _rate_check("vehicle_angular_velocity", av["t_sample"], t0, t1)
        try:
            am = topic(ul, "actuator_motors")
            _rate_check("actuator_motors", am["t"], t0, t1)
            rotors = np.column_stack([_grid(am["t"], am[f"control[{i}]"].astype(float), tg, True)
                                      for i in range(4)])
            torque = rotors @ QUAD_X_TORQUE.T
        except (KeyError, NotExcited):
            ts = _need(ul, "vehicle_torque_setpoint")
            _rate_check("vehicle_torque_setpoint", ts["t"], t0, t1)
            torque = np.column_stack([_grid(ts["t"], ts[f"xyz[{i}]"].astype(float), tg, True)
                                      for i in range(3)])
        w = np.column_stack([_grid(av["t_sample"], av[f"xyz[{i}]"].astype(float), tg, False)
                             for i in range(3)])
        cutoff, notes = _gyro_filter(params)
        setpoints, note = _rate_setpoints(ul, tg)
        notes += (note,)
        lp = None if cutoff is None else (lambda m: butterworth2(m, cutoff, H))
        axes, refused = fit_axes(H, torque, w, smooth=SMOOTH, min_delay=MIN_DELAY, measured=lp,
                                 setpoints=setpoints)
        if cutoff is not None:
            lag = butterworth2_delay(cutoff)
            axes = {k: replace(f, delay=Estimate(f.delay.value + lag, f.delay.sigma))
                    for k, f in axes.items()}
    except NotExcited as e:
        for ax in AXES:
            refused[ax] = str(e)
    thrust = None
    try:
        if not axes:
            raise NotExcited("thrust: needs the motor lag and delay of a rate-axis fit")
        tau, _ = _combine([f.tau for f in axes.values()])
        d, _ = _combine([f.delay for f in axes.values()])
        am = _need(ul, "actuator_motors")
        acc = _need(ul, "vehicle_acceleration")
        _rate_check("actuator_motors", am["t"], t0, t1)
        _rate_check("vehicle_acceleration", acc["t_sample"], t0, t1)
        motors = np.column_stack([_grid(am["t"], am[f"control[{i}]"].astype(float), tg, True)
                                  for i in range(4)])
        k0 = float(params.get("THR_MDL_FAC", 0.0))
        if k0 > 0:  # PX4's output signal for that relative thrust
            motors = (-(1 - k0) + np.sqrt((1 - k0) ** 2 + 4 * k0 * motors)) / (2 * k0)
        fz = _grid(acc["t_sample"], acc["xyz[2]"].astype(float), tg, False)
        vz = _body_z_velocity(_need(ul, "vehicle_attitude"),
                              _need(ul, "vehicle_local_position"), tg)
        thrust = fit_thrust(H, motors, fz, vz, tau, d)
    except NotExcited as e:
        refused["thrust"] = str(e)
    if not axes and thrust is None:
        raise NotExcited("; ".join(dict.fromkeys(refused.values())))
    px4_hover = None
    try:
        ht = topic(ul, "hover_thrust_estimate")
        ok = ht["valid"].astype(bool) & (ht["t"] >= t0) & (ht["t"] <= t1)
        if np.any(ok):
            px4_hover = float(np.median(ht["hover_thrust"][ok]))
    except KeyError:
        pass
    return Identification(str(path), (t0, t1), axes, thrust, refused, px4_hover, params, notes)


def _rate_setpoints(ul, tg: np.ndarray) -> tuple[np.ndarray | None, str]:
    """(the rate setpoints (N, 3) rad/s on the grid, or None; a header note)."""
    try:
        rs = topic(ul, "vehicle_rates_setpoint")
        _rate_check("vehicle_rates_setpoint", rs["t"], float(tg[0]), float(tg[-1]),
                    max_period=MAX_SETPOINT_PERIOD)
    except (KeyError, NotExcited):
        return None, ("no vehicle_rates_setpoint at 20 Hz or more: ordinary least squares, "
                      "which PX4's rate loop biases (motor lag reads low)")
    r = np.column_stack([_grid(rs["t"], rs[k].astype(float), tg, False)
                         for k in ("roll", "pitch", "yaw")])
    return r, "rate fits: two-stage least squares on the rate setpoints' lags (0-0.6 s)"


def _gyro_filter(params: dict[str, float]) -> tuple[float | None, tuple[str, ...]]:
    """(the gyro low-pass cutoff Hz the fit models, or None; header notes)."""
    fc = params.get("IMU_GYRO_CUTOFF", 0.0)
    cutoff = fc if 0.0 < fc < 0.5 / H else None
    notes = [f"gyro low-pass IMU_GYRO_CUTOFF {fc:g} Hz modelled in the rate fits; its "
             f"{1e3 * butterworth2_delay(fc):.1f} ms is in each delay" if cutoff else
             "no gyro low-pass in the log's parameters (IMU_GYRO_CUTOFF): none modelled"]
    on = [k for k in ("IMU_GYRO_NF0_FRQ", "IMU_GYRO_NF1_FRQ", "IMU_GYRO_DNF_EN")
          if params.get(k, 0.0) > 0]
    if on:
        notes.append(f"gyro notch filter(s) on ({', '.join(on)}): not modelled, their lag is "
                     "read as motor lag and delay")
    return cutoff, tuple(notes)
