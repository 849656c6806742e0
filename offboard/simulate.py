"""Offline closed loop: a controller flies a mission against the sim/ plant, as fast as it can.

One function, simulate(), used by `offboard simulate`, the reproduction, the benchmark, the
offline comparison and the tests. Each control period dt (4 ms):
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
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard.log import FIXED_COLUMNS, FlightLog
from offboard.metrics import rmse as paper_rmse

#: columns of SimResult.arrays beyond the flight-log ones: the plant's truth
TRUTH_COLUMNS = ("x_true", "y_true", "z_true", "phi_true", "theta_true", "psi_true",
                 "vx_true", "vy_true", "vz_true", "wind_x", "wind_y", "wind_z")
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


def _resolve_inputs(controller, mission, airframe, env, gains, dt):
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
        controller = build_controller(controller, airframe, gains, dt)
    return controller, mission, airframe, env


def simulate(controller, mission, airframe=None, env=None, t_end: float | None = None,
             dt: float = 0.004, physics_dt: float = 0.001, seed: int = 0,
             output: str = "wrench", log: FlightLog | str | Path | None = None, *,
             gains=None, initial: dict | None = None,
             rmse_window: tuple[float | None, float | None] | None = None,
             diverge_bound: float = 50.0) -> SimResult:
    """Fly `mission` with `controller` against the plant; see the module docstring.

    controller: a Controller (its dt should equal dt) or a name for build_controller (with
    gains). mission: a Mission or a name / path. airframe: Airframe or name (default paper_hw).
    env: Environment, a name / path under config/sim, or None (default for relative missions,
    paper_sim for absolute ones). t_end: s (default: the mission duration). seed: wind gusts
    and sensor noise. output: "wrench" | "rotors". log: a FlightLog or a path to write one.
    initial: {"position", "velocity", "euler", "body_rates"} overrides the start state.
    """
    from sim.plant import Plant

    if output not in ("wrench", "rotors"):
        raise ValueError(f"output must be 'wrench' or 'rotors', got {output!r}")
    controller, mission, airframe, env = _resolve_inputs(controller, mission, airframe, env,
                                                         gains, dt)
    if output == "rotors" and not env.rotor_level:
        env = env.replace(rotor_level=True)
    if getattr(controller, "dt", dt) and abs(getattr(controller, "dt", dt) - dt) > 1e-12:
        raise ValueError(f"controller dt {controller.dt} s differs from the loop dt {dt} s")

    init = dict(initial or {})
    if mission.frame == "relative":
        origin = np.array([0.0, 0.0, -float(mission.start_altitude)])
        mission = mission.with_origin(origin, 0.0)
    r0 = mission.reference(0.0)  # x_init for relative missions
    init.setdefault("position", r0.position)
    init.setdefault("euler", (0.0, 0.0, float(r0.yaw)))
    plant = Plant(airframe, env, rng_seed=seed, position=init["position"],
                  velocity=init.get("velocity", (0.0, 0.0, 0.0)), euler=init["euler"],
                  body_rates=init.get("body_rates", (0.0, 0.0, 0.0)))

    t_end = float(mission.duration if t_end is None else t_end)
    n = int(round(t_end / dt))
    own_log = isinstance(log, (str, Path))
    if own_log:
        log = FlightLog(log, extra_columns=TRUTH_COLUMNS, meta={
            "source": "offboard simulate", "controller": getattr(controller, "name", "?"),
            "mission": mission.name, "environment": env.describe(), "seed": seed,
            "dt": dt, "physics_dt": physics_dt, "output": output})
    log_truth = log is not None and "x_true" in log.columns

    rows: list[tuple] = []
    segs: list[str] = []
    diverged, reason = False, ""
    meas = plant.measurement(0.0)
    controller.reset(meas, mission.reference(0.0))
    wall0 = time.perf_counter()
    try:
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
            row = [t, *meas.position.tolist(), *rp.tolist(), *ref.velocity.tolist(),
                   *meas.euler.tolist(), float(ref.yaw), thrust, *tq.tolist(),
                   *cmd.attitude[:2].tolist(), *cmd.body_rates.tolist(), *x[0:3].tolist(),
                   *etrue.tolist(), *x[3:6].tolist(), *plant.wind(t).tolist()]
            rows.append(row)
            seg = mission.segment_at(t)
            segs.append(seg)
            if log is not None:
                if log_truth:
                    log.write(meas, ref, cmd, seg, **dict(zip(TRUTH_COLUMNS, row[23:],
                                                              strict=True)))
                else:
                    log.write(meas, ref, cmd, seg)
            # divergence: non-finite numbers, runaway position, flipped over
            if not math.isfinite(sum(row[14:18]) + sum(row[23:32])):
                diverged, reason = True, f"non-finite command or state at t = {t:.3f} s"
                break
            err = max(abs(row[23] - row[4]), abs(row[24] - row[5]), abs(row[25] - row[6]))
            if err > diverge_bound:
                diverged, reason = True, (f"position error {err:.1f} m > {diverge_bound:g} m "
                                          f"at t = {t:.3f} s")
                break
            if abs(row[26]) > math.pi / 2 or abs(row[27]) > math.pi / 2 - 1e-6:
                diverged, reason = True, f"tilt beyond 90 deg at t = {t:.3f} s"
                break
            if k == n:
                break
            plant.step(t, dt, thrust=thrust, torque=tq, max_substep=physics_dt)
    finally:
        wall = time.perf_counter() - wall0
        if own_log:
            log.close()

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
    return SimResult(arrays, r, rt, (t0, t1), diverged, reason, len(rows), wall,
                     controller=getattr(controller, "name", "?"), mission=mission.name,
                     environment=env.describe(), seed=seed,
                     meta={"output": output, "dt": dt, "physics_dt": physics_dt})


# ---------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mission", required=True, help="missions/X.yaml or a bundled name")
    p.add_argument("--controller", required=True,
                   help="ehgo-rls-di | ehgo-fl | dob-csmc | pid")
    p.add_argument("--airframe", default="paper_hw", help="config/airframes file or name")
    p.add_argument("--gains", default=None, help="gains file or name (default: the controller's)")
    p.add_argument("--sim", default=None, metavar="FILE",
                   help="config/sim file or name (default: default, or paper_sim for absolute "
                        "missions)")
    p.add_argument("--wind", type=float, default=None, metavar="M/S",
                   help="mean wind speed (turns Dryden gusts on)")
    p.add_argument("--seed", type=int, default=0, help="wind and noise seed")
    p.add_argument("--output", choices=("wrench", "rotors"), default="wrench")
    p.add_argument("--t-end", type=float, default=None, help="s (default: mission duration)")
    p.add_argument("--dt", type=float, default=0.004, help="control period, s")
    p.add_argument("--window", default=None, metavar="T0:T1",
                   help="RMSe window in s (default: the whole flight, 0:t_end)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--log", default=None, metavar="FILE", help="write the flight log CSV")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="Fig. 6 style plot")


def _paper_values(controller: str, mission: str) -> dict | None:
    if mission.startswith("hold_circle_hold"):
        from offboard.report import PAPER_TABLE2

        return PAPER_TABLE2.get(controller)
    if mission == "paper_sim" and isinstance(PAPER_TABLE1.get(controller), float):
        return {"total": PAPER_TABLE1[controller]}
    return None


def _print_table(res: SimResult) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console()
    paper = _paper_values(res.controller, res.mission)
    title = f"{res.controller} on {res.mission}: RMSe over {res.rmse_window[0]:g}-" \
            f"{res.rmse_window[1]:g} s"
    tab = Table(title=title)
    tab.add_column("axis")
    tab.add_column("ours (measured)", justify="right")
    tab.add_column("ours (truth)", justify="right")
    if paper:
        tab.add_column("paper", justify="right", style="dim")
    for ax in ("x", "y", "z", "psi", "total"):
        unit = {"psi": " rad", "total": ""}.get(ax, " m")
        cells = [f"{ax}{unit}", f"{res.rmse[ax]:.4f}", f"{res.rmse_true[ax]:.4f}"]
        if paper:
            v = paper.get(ax)
            cells.append(f"{v:.4f}" if isinstance(v, float) else "")
        tab.add_row(*cells)
    con.print(tab)
    con.print(f"environment: {res.environment}; seed {res.seed}; output {res.meta['output']}")
    if res.diverged:
        con.print(f"[red]DIVERGED: {res.reason}[/]")
    con.print(f"{res.steps} control steps in {res.wall_s:.2f} s: {res.steps_per_s:,.0f} steps/s, "
              f"{res.realtime_factor:.0f}x real time")


def _json_safe(v):
    """NaN / inf -> null so the output is strict JSON."""
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def run(args) -> int:
    from offboard.cli import UserError
    from sim.environment import load_environment

    if args.wind is not None and args.wind < 0:
        raise UserError(f"--wind: expected a speed >= 0 m/s, got {args.wind}")
    if not args.dt > 0:
        raise UserError(f"--dt: expected a period > 0 s, got {args.dt}")
    from offboard.mission import load_mission

    window = None
    if args.window:
        try:
            a, b = args.window.split(":")
            window = (float(a) if a else None, float(b) if b else None)
        except ValueError:
            raise UserError(f"--window: expected T0:T1 in s, got {args.window!r}") from None
    mission = load_mission(args.mission)
    sim_name = args.sim or ("paper_sim" if mission.frame == "absolute" else "default")
    env = load_environment(sim_name, wind=args.wind, seed=None)
    try:
        res = simulate(args.controller, mission, args.airframe, env, t_end=args.t_end,
                       dt=args.dt, seed=args.seed, output=args.output, log=args.log,
                       gains=args.gains, rmse_window=window)
    except OSError as e:
        raise UserError(f"--log: cannot write {args.log}: {e.strerror}") from None
    if args.plot:
        from offboard.report import plot_flight

        plot_flight(res.arrays, args.plot, title=f"{res.controller} / {res.mission} (offline)")
    if args.json:
        d = res.as_dict()
        d["log"] = args.log
        d["plot"] = args.plot
        print(json.dumps(_json_safe(d)))
    else:
        _print_table(res)
        if args.log:
            print(f"log: {args.log}")
        if args.plot:
            print(f"plot: {args.plot}")
    return 1 if res.diverged else 0
