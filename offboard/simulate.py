"""Offline closed loop: a controller flies a mission against the sim/ plant, as fast as it can.

One function, simulate(), used by `offboard simulate` (offboard/commands/simulate.py), the
reproduction, the benchmark, the offline comparison and the tests. Each control period dt (4 ms):
    meas = plant.measurement(t)            (noise per the environment)
    ref  = mission.reference(t)
    cmd  = controller.update(meas, ref)
    record the row; stop if diverged
    plant.step(t, dt, cmd)                 (RK4 substeps of physics_dt = 1 ms, command held)
Output "wrench": the controller's (u1, tau) act on the body directly (the environment may still
put it through the rotors with rotor_level); "rotors": the wrench goes through the mixer (28)
with the rotor limits and the motor lag of the airframe.

Starting state (documented decision):
- relative missions (hold_circle_hold, ...): the mission is anchored at x_init = (0, 0,
  -start_altitude) NED with yaw 0 (Mission.with_origin, as the app does when tracking starts)
  and the vehicle starts at rest on its t = 0 reference (x_init for every bundled mission),
  rotors at hover thrust.
- absolute missions (paper_sim): at rest at the reference position of t = 0 with the reference
  yaw, unless `initial` gives the state (position, velocity, euler, body_rates), e.g. the
  paper's Section 5 initial conditions (the reproduction passes those).
RMSe: the paper's definition (offboard.metrics.rmse) over the whole flight [0, t_end] unless
rmse_window says otherwise; on the measured values (what the app logs) and on the truth.
Divergence: the run stops early and is flagged when a command or state is not finite, or the
position error exceeds `diverge_bound` m, or the tilt exceeds 90 deg.

Scenario (model mismatch between the vehicle and the controller, see the Scenario class): a
`scenario=Scenario(...)` changes the world (wind, plant input Jacobian, motor lag, sensor noise),
the start (heading and position error), the loop (a control delay of whole periods) and the
controller's own model (mass, inertia, input Jacobian / P0), on top of airframe / env. The
plant always keeps the true airframe; only the controller is built from the erroneous one.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard.log import FIXED_COLUMNS, FlightLog
from offboard.metrics import rmse as paper_rmse
from offboard.rotation import wrap_angle


class SimOutput(str, enum.Enum):
    """What the controller's command drives in the offline loop."""

    WRENCH = "wrench"  # (u1, tau) act on the body directly
    ROTORS = "rotors"  # through the mixer (28), rotor limits and motor lag


SIM_OUTPUTS = tuple(o.value for o in SimOutput)

#: columns of SimResult.arrays beyond the flight-log ones: the plant's truth
TRUTH_COLUMNS = ("x_true", "y_true", "z_true", "phi_true", "theta_true", "psi_true",
                 "vx_true", "vy_true", "vz_true", "wind_x", "wind_y", "wind_z")


def _divergence(t: float, thrust: float, torque, position, euler, velocity, ref_position,
                bound: float) -> str:
    """Why the offline flight counts as diverged at t s, or "": a non-finite command (N, N m)
    or true state, a true position more than `bound` m from the reference on an axis, or a
    true roll / pitch beyond 90 deg (flipped over)."""
    values = (thrust, *torque, *position, *euler, *velocity)
    if not all(math.isfinite(float(v)) for v in values):
        return f"non-finite command or state at t = {t:.3f} s"
    err = max(abs(float(a) - float(b)) for a, b in zip(position, ref_position, strict=True))
    if err > bound:
        return f"position error {err:.1f} m > {bound:g} m at t = {t:.3f} s"
    if abs(euler[0]) > math.pi / 2 or abs(euler[1]) > math.pi / 2 - 1e-6:
        return f"tilt beyond 90 deg at t = {t:.3f} s"
    return ""
_NUM_COLUMNS = tuple(c for c in FIXED_COLUMNS if c != "segment") + TRUTH_COLUMNS

#: Table 1 of the paper (Section 5, total RMSe under the Jacobian perturbation).
PAPER_TABLE1 = {"ehgo-rls-di": 3.1233, "ehgo-fl": 3.7084, "dob-csmc": "degraded"}


@dataclass
class SimResult:
    """arrays: column -> (n,) numpy array (the FlightLog columns + TRUTH_COLUMNS; "segment" as
    str). rmse / rmse_true: the paper's RMSe over rmse_window (s) on measured / true values.
    diverged: stopped early (reason says why). steps: control periods flown; wall_s: run time;
    steps_per_s: control steps per wall second."""

    arrays: dict[str, np.ndarray]
    rmse: dict[str, float]
    rmse_true: dict[str, float]
    rmse_window: tuple[float, float]
    diverged: bool
    reason: str
    steps: int
    wall_s: float
    controller: str = ""
    mission: str = ""
    environment: str = ""
    seed: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def realtime_factor(self) -> float:
        t = self.arrays["t"]
        return float(t[-1] - t[0]) / self.wall_s if len(t) > 1 and self.wall_s > 0 else 0.0

    def as_dict(self) -> dict:
        return {
            "controller": self.controller, "mission": self.mission,
            "environment": self.environment, "seed": self.seed,
            "rmse": self.rmse, "rmse_true": self.rmse_true,
            "window_s": list(self.rmse_window), "diverged": self.diverged,
            "reason": self.reason or None, "steps": self.steps,
            "sim_time_s": float(self.arrays["t"][-1]) if self.steps else 0.0,
            "wall_s": self.wall_s, "steps_per_s": self.steps_per_s,
            "realtime_factor": self.realtime_factor, **self.meta,
        }


JACOBIAN_PLACEMENTS = ("plant", "controller", "both")


@dataclass(frozen=True)
class Scenario:
    """How the simulated vehicle differs from the controller's model (all default: no change).

    World and vehicle (the truth):
      wind: mean wind speed m/s (W20) replacing the environment's; None keeps it. gusts: Dryden
        gusts with that wind (True as in the paper's outdoor test). wind_direction_deg: where it
        comes from, deg clockwise from north; None keeps the environment's.
      jacobian_error e and jacobian_placement, Section 5's input-Jacobian perturbation:
        "plant": the vehicle's torque effectiveness is (1+e) times the model's (the plant's
          B_d gets D = e I^-1 added, see sim/plant.py; the controllers stay nominal);
        "controller": the controller's own input-Jacobian term is (1+e) times the truth while
          the plant and the EHGO observer stay nominal: the B_d that EHGO-FL and DOB-CSMC
          invert (their inertia model / (1+e)), the P0 of RLS-DI's (7) (P0 (1+e)), PID's
          torque per normalised unit (its rate-loop torque scale / (1+e));
        "both": both at once.
      jacobian_observer: also give the EHGO observer's model the controller's (1+e) B_d (the
        EHGO controllers only; the others have no separate observer model of B_d).
      motor_time_constant: s, the vehicle's first-order rotor lag; setting it flies the plant
        through the rotors (rotor level, thrust limits; 0 = rotors without lag). None keeps the
        airframe's and the environment's choice.
      noise_scale: multiplies every measurement-noise std of the environment (0 = ideal
        sensors). Scaling an environment without noise is refused (it would do nothing).
    Controller's model: mass_error, inertia_error: the controller is built from an airframe
      with mass (1+mass_error) and inertia (1+inertia_error) times the truth (-0.3 = 30 % low).
    Loop: delay_periods: the plant receives the command computed that many control periods
      earlier (transport / actuator delay in whole periods; hover wrench before the first).
    Start: heading_error_deg: the vehicle starts turned by this much from the reference
      heading; position_error_m: the vehicle starts this far from the t = 0 reference, a
      number (north offset) or an (north, east, down) vector, m.
    """

    wind: float | None = None
    gusts: bool = True
    wind_direction_deg: float | None = None
    jacobian_error: float = 0.0
    jacobian_placement: str = "plant"
    jacobian_observer: bool = False
    mass_error: float = 0.0
    inertia_error: float = 0.0
    motor_time_constant: float | None = None
    noise_scale: float = 1.0
    delay_periods: int = 0
    heading_error_deg: float = 0.0
    position_error_m: float | tuple[float, float, float] = 0.0

    def __post_init__(self) -> None:
        if self.jacobian_placement not in JACOBIAN_PLACEMENTS:
            raise ValueError(f"jacobian_placement: expected one of "
                             f"{', '.join(JACOBIAN_PLACEMENTS)}, got {self.jacobian_placement!r}")
        for k in ("jacobian_error", "mass_error", "inertia_error"):
            if not getattr(self, k) > -1.0:
                raise ValueError(f"{k}: expected a relative error > -1, got {getattr(self, k)}")
        if self.wind is not None and not 0.0 <= self.wind <= 30.0:
            raise ValueError(f"wind: expected a mean speed in [0, 30] m/s, got {self.wind}")
        if self.motor_time_constant is not None and not self.motor_time_constant >= 0.0:
            raise ValueError(f"motor_time_constant: expected >= 0 s, got "
                             f"{self.motor_time_constant}")
        if not self.noise_scale >= 0.0:
            raise ValueError(f"noise_scale: expected >= 0, got {self.noise_scale}")
        if int(self.delay_periods) != self.delay_periods or self.delay_periods < 0:
            raise ValueError(f"delay_periods: expected a whole number >= 0, got "
                             f"{self.delay_periods}")

    @property
    def position_offset(self) -> np.ndarray:
        """Initial position error as an NED vector, m."""
        p = self.position_error_m
        if isinstance(p, (int, float)):
            return np.array([float(p), 0.0, 0.0])
        return np.asarray(p, dtype=float).reshape(3)

    @property
    def plant_jacobian(self) -> float:
        return self.jacobian_error if self.jacobian_placement in ("plant", "both") else 0.0

    @property
    def controller_jacobian(self) -> float:
        return self.jacobian_error if self.jacobian_placement in ("controller", "both") else 0.0

    @property
    def changes_controller(self) -> bool:
        """The controller must be built here (from a name) to carry the model errors."""
        return bool(self.mass_error or self.inertia_error or self.controller_jacobian
                    or (self.jacobian_observer and self.jacobian_error))

    def environment(self, env, airframe):
        """The true world: env with this scenario's wind, plant Jacobian, rotors and noise."""
        if self.wind is not None or self.wind_direction_deg is not None:
            w = env.wind
            env = env.replace(wind=dataclasses.replace(
                w, mean_speed=w.mean_speed if self.wind is None else float(self.wind),
                gusts=bool(self.gusts) if self.wind is not None else w.gusts,
                direction_deg=(w.direction_deg if self.wind_direction_deg is None
                               else float(self.wind_direction_deg))))
        e = self.plant_jacobian
        if e:
            d = np.asarray(env.perturbation) + e / np.asarray(airframe.inertia, dtype=float)
            env = env.replace(perturbation=tuple(float(v) for v in d))
        if self.motor_time_constant is not None:
            env = env.replace(rotor_level=True, motor_lag=self.motor_time_constant > 0)
        if self.noise_scale != 1.0:
            if not env.noise.any and self.noise_scale > 0:
                raise ValueError(f"noise_scale {self.noise_scale:g}: environment "
                                 f"{env.name!r} has no sensor noise to scale")
            n = env.noise
            env = env.replace(noise=dataclasses.replace(
                n, **{k: getattr(n, k) * self.noise_scale
                      for k in ("position", "euler", "velocity", "body_rates")}))
        return env

    def plant_airframe(self, airframe):
        """The true vehicle: the airframe with this scenario's motor time constant."""
        if self.motor_time_constant is None:
            return airframe
        return dataclasses.replace(airframe, motor_time_constant=float(self.motor_time_constant))

    def model_airframe(self, airframe):
        """The controller's airframe: mass and inertia off by mass_error / inertia_error."""
        if not (self.mass_error or self.inertia_error):
            return airframe
        return dataclasses.replace(airframe, mass=airframe.mass * (1.0 + self.mass_error),
                                   inertia=np.asarray(airframe.inertia, dtype=float)
                                   * (1.0 + self.inertia_error))

    def build_controller(self, name: str, airframe, gains, dt: float):
        """Build controller `name` with this scenario's model errors (see the class docstring
        for what the input-Jacobian error changes in each controller)."""
        from offboard.control import build_controller

        model = self.model_airframe(airframe)
        ec = self.controller_jacobian
        if name == "ehgo-rls-di" and ec:
            from offboard.control.factory import DEFAULT_GAINS
            from offboard.control.gains import Gains, load_gains

            g = gains if isinstance(gains, Gains) else load_gains(gains or DEFAULT_GAINS)
            gains = dataclasses.replace(g, rls=dataclasses.replace(g.rls,
                                                                    P0=g.rls.P0 * (1.0 + ec)))
        if name == "dob-csmc" and ec:
            model = dataclasses.replace(model, inertia=np.asarray(model.inertia) / (1.0 + ec))
        ctrl = build_controller(name, model, gains, dt)
        if name == "ehgo-fl" and ec:
            # only the inverted B_d = Psi I^-1: the observer keeps its own copy of the inertia
            # (f_theta1's gyroscopic terms depend on inertia ratios, unchanged by a scale)
            ctrl.inertia = tuple(v / (1.0 + ec) for v in ctrl.inertia)
        if name == "pid" and ec:
            ctrl.rate.torque_scale = ctrl.rate.torque_scale / (1.0 + ec)
        if self.jacobian_observer and self.jacobian_error and hasattr(ctrl, "obs"):
            ctrl.obs.inertia = tuple(v / (1.0 + self.jacobian_error)
                                     for v in ctrl.obs.inertia)
        return ctrl

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        if not isinstance(self.position_error_m, (int, float)):
            d["position_error_m"] = [float(v) for v in self.position_error_m]
        return d


def _resolve_inputs(controller, mission, airframe, env, gains, dt, scenario=None):
    from offboard.airframe import Airframe, load_airframe
    from sim.environment import Environment, load_environment

    if not isinstance(airframe, Airframe):
        airframe = load_airframe(airframe if airframe is not None else "paper_hw")
    if isinstance(mission, (str, Path)):
        from offboard.mission import load_mission

        mission = load_mission(mission)
    if env is None:
        env = load_environment("paper_sim" if mission.frame == "absolute" else "default")
    elif not isinstance(env, Environment):
        env = load_environment(env)
    if isinstance(controller, str):
        from offboard.config import ConfigError
        from offboard.control import CONTROLLERS, build_controller

        if controller == "px4-native":  # the autopilot's own controller: no offline form
            raise ConfigError(f"--controller: expected one of {', '.join(CONTROLLERS)} offline, "
                              f"got {controller!r} (px4-native flies only on a vehicle)")
        if scenario is not None:
            controller = scenario.build_controller(controller, airframe, gains, dt)
        else:
            controller = build_controller(controller, airframe, gains, dt)
    elif scenario is not None and scenario.changes_controller:
        raise ValueError("a scenario with controller model errors needs the controller by "
                         "name (it builds the controller from the erroneous model)")
    if scenario is not None:
        env = scenario.environment(env, airframe)
        airframe = scenario.plant_airframe(airframe)
    return controller, mission, airframe, env


def _start_state(mission, airframe, env, seed: int, initial: dict | None, scenario):
    """(the mission placed for the start, the plant in its start state, the control delay in
    periods): see the module docstring's starting state, with the scenario's start errors."""
    from sim.plant import Plant

    init = dict(initial or {})
    if mission.frame == "relative":
        origin = np.array([0.0, 0.0, -float(mission.start_altitude)])
        mission = mission.with_origin(origin, 0.0)
    r0 = mission.reference(0.0)  # x_init for relative missions
    init.setdefault("position", r0.position)
    init.setdefault("euler", (0.0, 0.0, float(r0.yaw)))
    delay = 0
    if scenario is not None:
        init["position"] = np.asarray(init["position"], dtype=float) + scenario.position_offset
        e0 = np.asarray(init["euler"], dtype=float).copy()
        e0[2] = wrap_angle(e0[2] + math.radians(scenario.heading_error_deg))
        init["euler"] = e0
        delay = int(scenario.delay_periods)
    plant = Plant(airframe, env, rng_seed=seed, position=init["position"],
                  velocity=init.get("velocity", (0.0, 0.0, 0.0)), euler=init["euler"],
                  body_rates=init.get("body_rates", (0.0, 0.0, 0.0)))
    return mission, plant, delay


def _closed_loop(plant, controller, mission, airframe, log, n: int, dt: float,
                 physics_dt: float, delay: int, diverge_bound: float):
    """Fly n + 1 control periods of dt s (fewer if diverged): (rows of _NUM_COLUMNS, segment
    names, why it diverged or "", wall time s)."""
    log_truth = log is not None and "x_true" in log.columns
    rows: list[tuple] = []
    segs: list[str] = []
    reason = ""
    meas = plant.measurement(0.0)
    controller.reset(meas, mission.reference(0.0))
    # control delay: the plant flies the command of `delay` periods ago (hover before that)
    pending: collections.deque = collections.deque(
        [(airframe.mass * airframe.g, np.zeros(3))] * delay)
    wall0 = time.perf_counter()
    for k in range(n + 1):
        t = k * dt
        meas = plant.measurement(t)
        ref = mission.reference(t)
        cmd = controller.update(meas, ref)
        rp = ref.position
        x = plant.x
        etrue = plant.euler
        thrust = float(cmd.thrust)
        tq = cmd.torque
        truth = [*x[0:3].tolist(), *etrue.tolist(), *x[3:6].tolist(), *plant.wind(t).tolist()]
        row = [t, *meas.position.tolist(), *rp.tolist(), *ref.velocity.tolist(),
               *meas.euler.tolist(), float(ref.yaw), thrust, *tq.tolist(),
               *cmd.attitude[:2].tolist(), *cmd.body_rates.tolist(), *truth]
        rows.append(row)
        seg = mission.segment_at(t)
        segs.append(seg)
        if log is not None:
            if log_truth:
                log.write(meas, ref, cmd, seg, **dict(zip(TRUTH_COLUMNS, truth, strict=True)))
            else:
                log.write(meas, ref, cmd, seg)
        reason = _divergence(t, thrust, tq, x[0:3], etrue, x[3:6], rp, diverge_bound)
        if reason or k == n:
            break
        if delay:
            pending.append((thrust, np.array(tq, dtype=float)))
            thrust, tq = pending.popleft()
        plant.step(t, dt, thrust=thrust, torque=tq, max_substep=physics_dt)
    return rows, segs, reason, time.perf_counter() - wall0


def _arrays_and_rmse(rows, segs, t_end: float, rmse_window, diverged: bool):
    """(column -> array, RMSe on the measured values, RMSe on the truth, window (t0, t1) s);
    NaN RMSe for a run that diverged."""
    arr = np.array(rows, dtype=float).reshape(-1, len(_NUM_COLUMNS))
    arrays = {c: arr[:, i] for i, c in enumerate(_NUM_COLUMNS)}
    arrays["segment"] = np.array(segs, dtype=str)
    t0, t1 = rmse_window if rmse_window is not None else (0.0, t_end)
    t0 = 0.0 if t0 is None else float(t0)
    t1 = t_end if t1 is None else float(t1)
    r = paper_rmse(arrays, t0, t1)
    truth = {"t": arrays["t"], "x": arrays["x_true"], "y": arrays["y_true"],
             "z": arrays["z_true"], "psi": arrays["psi_true"], "xr": arrays["xr"],
             "yr": arrays["yr"], "zr": arrays["zr"], "psir": arrays["psir"]}
    rt = paper_rmse(truth, t0, t1)
    if diverged:
        # an early stop does not cover the window: do not report a flattering number
        r = {k: float("nan") for k in r}
        rt = {k: float("nan") for k in rt}
    return arrays, r, rt, (t0, t1)


def simulate(controller, mission, airframe=None, env=None, t_end: float | None = None,
             dt: float = 0.004, physics_dt: float = 0.001, seed: int = 0,
             output: str = "wrench", log: FlightLog | str | Path | None = None, *,
             gains=None, initial: dict | None = None,
             rmse_window: tuple[float | None, float | None] | None = None,
             diverge_bound: float = 50.0, scenario: Scenario | None = None) -> SimResult:
    """Fly `mission` with `controller` against the plant; see the module docstring.

    controller: a Controller (its dt should equal dt) or a name for build_controller (with
    gains). mission: a Mission or a name / path. airframe: Airframe or name (default paper_hw).
    env: Environment, a name / path under config/sim, or None (default for relative missions,
    paper_sim for absolute ones). t_end: s (default: the mission duration). seed: wind gusts
    and sensor noise. output: "wrench" | "rotors". log: a FlightLog or a path to write one.
    initial: {"position", "velocity", "euler", "body_rates"} overrides the start state.
    scenario: a Scenario (vehicle / model mismatch, delay, start errors) applied on top of
    airframe and env; it is recorded in SimResult.meta["scenario"].
    """
    if output not in SIM_OUTPUTS:
        raise ValueError(f"output must be one of {', '.join(SIM_OUTPUTS)}, got {output!r}")
    controller, mission, airframe, env = _resolve_inputs(controller, mission, airframe, env,
                                                         gains, dt, scenario)
    if SimOutput(output) is SimOutput.ROTORS and not env.rotor_level:
        env = env.replace(rotor_level=True)
    if getattr(controller, "dt", dt) and abs(getattr(controller, "dt", dt) - dt) > 1e-12:
        raise ValueError(f"controller dt {controller.dt} s differs from the loop dt {dt} s")
    mission, plant, delay = _start_state(mission, airframe, env, seed, initial, scenario)
    t_end = float(mission.duration if t_end is None else t_end)
    own_log = isinstance(log, (str, Path))
    if own_log:
        log = FlightLog(log, extra_columns=TRUTH_COLUMNS, meta={
            "source": "offboard simulate", "controller": getattr(controller, "name", "?"),
            "mission": mission.name, "environment": env.describe(), "seed": seed,
            "dt": dt, "physics_dt": physics_dt, "output": output})
    try:
        rows, segs, reason, wall = _closed_loop(plant, controller, mission, airframe, log,
                                                int(round(t_end / dt)), dt, physics_dt,
                                                delay, diverge_bound)
    finally:
        if own_log:
            log.close()
    arrays, r, rt, window = _arrays_and_rmse(rows, segs, t_end, rmse_window, bool(reason))
    return SimResult(arrays, r, rt, window, bool(reason), reason, len(rows), wall,
                     controller=getattr(controller, "name", "?"), mission=mission.name,
                     environment=env.describe(), seed=seed,
                     meta={"output": output, "dt": dt, "physics_dt": physics_dt,
                           **({"scenario": scenario.as_dict()} if scenario else {})})
