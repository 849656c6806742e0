"""Controller step time and offline closed-loop simulation speed (what `offboard bench` prints).

What is measured (all in one process, one run, so the ratios are comparable):
- step_us: wall time of one `Controller.update(meas, ref)` call (the full discrete step: for
  EHGO-RLS-DI observer (26) + translational FL (12) + RLS-DI (27)) at the 250 Hz parameters
  (config/gains/paper_hw.yaml for the EHGO controllers, each baseline's default file), with the
  paper_hw airframe, fed a hover-and-circle measurement sequence so no branch is trivially
  skipped. Median and 99th percentile over `--steps` calls after a warm-up, in microseconds,
  time.perf_counter_ns, garbage collector left on (as in the real-time loop).
- sim_steps_per_s and mission_realtime_factor: offboard.simulate flying EHGO-RLS-DI on
  missions/hold_circle_hold.yaml (70 s, 17,500 control steps at 4 ms, physics at 1 kHz) in the
  environment given by --sim (default: windy, the paper's outdoor conditions: Dryden gusts,
  rotor-level plant, sensor noise). steps/s = control steps / wall s; real-time factor =
  simulated s / wall s.
- shadow_decode: the Python cost per control cycle of a shadow flight's two 250 Hz PX4 streams
  (offboard.app.bench_shadow), and its ratio to EHGO-RLS-DI's step_us median of the same run.
Numbers are reported as measured; the targets (EHGO-RLS-DI <= 25 us median, >= 10,000 closed-loop
steps/s) are printed beside them, never asserted.
"""

from __future__ import annotations

import math
import time

import numpy as np

from offboard.control.factory import EHGO_CONTROLLERS
from offboard.types import Measurement, Reference

TARGET_STEP_US = 25.0
TARGET_STEPS_PER_S = 10_000.0


def measurement_sequence(n: int, dt: float, hover_z: float = -5.0):
    """A hover-then-circle measurement/reference sequence with small attitude motion."""
    out = []
    for k in range(n):
        t = k * dt
        w = 2 * math.pi / 20.0
        ref = Reference(position=np.array([2.5 * math.cos(w * t), 2.5 * math.sin(w * t), hover_z]),
                        velocity=np.array([-2.5 * w * math.sin(w * t), 2.5 * w * math.cos(w * t),
                                           0.0]),
                        acceleration=np.array([-2.5 * w * w * math.cos(w * t),
                                               -2.5 * w * w * math.sin(w * t), 0.0]))
        pos = ref.position + 0.05 * np.array([math.sin(3 * t), math.cos(2 * t), math.sin(t)])
        eul = np.array([0.02 * math.sin(5 * t), 0.02 * math.cos(4 * t), 0.01 * math.sin(t)])
        meas = Measurement(t=t, position=pos, euler=eul, velocity=ref.velocity.copy(),
                           body_rates=np.array([0.1 * math.cos(5 * t), -0.08 * math.sin(4 * t),
                                                0.01 * math.cos(t)]))
        out.append((meas, ref))
    return out


def time_controller(name: str, airframe, gains: str | None, steps: int = 5000,
                    dt: float = 0.004, warmup: int = 500) -> dict[str, float]:
    """Median and p99 microseconds of controller.update() over `steps` calls."""
    from offboard.control import build_controller

    ctrl = build_controller(name, airframe, gains=gains if name in EHGO_CONTROLLERS else None,
                            dt=dt)
    seq = measurement_sequence(steps + warmup, dt)
    ctrl.reset(*seq[0])
    ns = np.empty(steps)
    clock = time.perf_counter_ns
    update = ctrl.update
    for k, (m, r) in enumerate(seq):
        t0 = clock()
        cmd = update(m, r)
        t1 = clock()
        if k >= warmup:
            ns[k - warmup] = t1 - t0
    if not cmd.is_finite():
        raise RuntimeError(f"{name}: non-finite command during the benchmark")
    us = ns / 1000.0
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99)),
            "mean": float(np.mean(us))}


def time_simulation(airframe, gains: str, mission_name: str, sim_name: str) -> dict[str, float]:
    """Fly EHGO-RLS-DI over the whole mission offline; steps/s and real-time factor."""
    from offboard.control import build_controller
    from offboard.mission import load_mission
    from offboard.simulate import simulate
    from sim.environment import load_environment

    mission = load_mission(mission_name)
    env = load_environment(sim_name)
    ctrl = build_controller("ehgo-rls-di", airframe, gains=gains, dt=0.004)
    res = simulate(ctrl, mission, airframe, env, dt=0.004, physics_dt=0.001, seed=0)
    # SimResult times only the loop (plant + controller + mission + recording), not the setup.
    t = np.asarray(res.arrays["t"], dtype=float)
    out = {"sim_steps_per_s": res.steps_per_s, "mission_realtime_factor": res.realtime_factor,
           "sim_s": float(t[-1] - t[0]) if t.size > 1 else 0.0, "wall_s": res.wall_s,
           "control_steps": res.steps, "diverged": bool(res.diverged),
           "rmse_total": res.rmse.get("total")}
    out["components_us"] = _components(airframe, env, mission)
    out["components_us"]["loop_total"] = 1e6 / res.steps_per_s if res.steps_per_s else None
    return out


def _components(airframe, env, mission, n: int = 2000) -> dict[str, float]:
    """Median us of the pieces of one closed-loop step besides the controller: the plant's
    4 ms step (RK4 substeps at 1 kHz), its measurement, and the mission reference."""
    from sim.plant import Plant

    plant = Plant(airframe, env, rng_seed=0, position=(0.0, 0.0, -5.0))
    hover = airframe.mass * airframe.g
    clock = time.perf_counter_ns
    tq = np.zeros(3)
    pieces = {"plant_step": lambda k: plant.step(k * 0.004, 0.004, thrust=hover, torque=tq,
                                                 max_substep=0.001),
              "measurement": lambda k: plant.measurement(k * 0.004),
              "reference": lambda k: mission.reference((k * 0.004) % max(mission.duration, 1.0))}
    out = {}
    for name, fn in pieces.items():
        fn(0)  # warm (numba dispatch, caches)
        ns = np.empty(n)
        for k in range(n):
            t0 = clock()
            fn(k)
            ns[k] = clock() - t0
        out[name] = float(np.median(ns) / 1000.0)
    return out
