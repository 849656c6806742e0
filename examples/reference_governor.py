"""An experiment, not a feature: does a reference governor help on the literal mission?

hold_circle_hold (Section 6.4 taken literally) steps the reference 2.5 m in y at 15 s and
back at 55 s. No vehicle follows a step; the question is whether the app should hand the
controller a feasible path to the step instead of the step itself. This script plans one (a
3-D "sqrt" governor: a virtual double integrator that closes on the mission reference at
sqrt(2 a_b d), acceleration and jerk limited, equal to the mission wherever it is feasible),
flies EHGO-RLS-DI on it offline against the PX4 SIH airframe (rotors, 20 ms control delay:
the offline stand-in that reproduces PX4 SITL within a few percent, see docs/results.md), and
scores the flight against the mission's own reference, as `offboard compare` does.

    .venv/bin/python examples/reference_governor.py      # about 10 s

Result (2026-12-17): no variant beats flying the step itself; the limit is the attitude loop
(the paper's roll/pitch gains behind PX4's rate loop and the delay), not the reference path.
"""

from __future__ import annotations

import math

import numpy as np

from offboard.metrics import rmse
from offboard.mission import load_mission
from offboard.simulate import Scenario, simulate
from offboard.types import Reference


def plan(mission, dt: float = 0.001, a_xy: float = 7.0, a_z: float = 5.0, jerk: float = 60.0,
         kp: float = 3.0, kv: float = 8.0, brake: float = 0.8):
    """Governed path of `mission` over [0, duration]: times s, positions m, velocities m/s,
    accelerations m/s^2 (NED, (n, 3)). a_xy: horizontal acceleration limit m/s^2; a_z:
    vertical m/s^2; jerk m/s^3; the path closes on the reference at sqrt(2 brake a_xy d)
    (linear with kp 1/s near it) with a velocity loop of kv 1/s."""
    ts = np.arange(int(round(mission.duration / dt)) + 1) * dt
    out = np.zeros((3, len(ts), 3))
    r0 = mission.reference(0.0)
    p, v, a = r0.position.copy(), r0.velocity.copy(), r0.acceleration.copy()
    ab = brake * a_xy
    d_lin = 2.0 * ab / kp**2
    for k, t in enumerate(ts):
        r = mission.reference(t)
        e = r.position - p
        d = float(np.linalg.norm(e))
        closing = e / d * math.sqrt(2.0 * ab * (d - d_lin / 2.0)) if d > d_lin else kp * e
        ad = r.acceleration + kv * (r.velocity + closing - v)
        h = math.hypot(ad[0], ad[1])
        if h > a_xy:
            ad[:2] *= a_xy / h
        ad[2] = min(max(ad[2], -a_z), a_z)
        step = ad - a
        n = float(np.linalg.norm(step))
        if n > jerk * dt:
            step *= jerk * dt / n
        a = a + step
        out[:, k] = p, v, a
        p = p + v * dt + 0.5 * a * dt * dt
        v = v + a * dt
    return ts, out[0], out[1], out[2]


class Governed:
    """The mission with the governed path in place of its positions (yaw unchanged)."""

    def __init__(self, mission, **limits) -> None:
        self.mission, self.limits = mission, limits
        self.name, self.frame = mission.name, mission.frame
        self.start_altitude, self.duration = mission.start_altitude, mission.duration
        self.ts, self.p, self.v, self.a = plan(mission, **limits)
        self.dt = float(self.ts[1] - self.ts[0])

    def with_origin(self, origin, yaw0=None) -> Governed:
        """Placed at `origin` (as simulate() places a relative mission); already there: itself,
        so the path is planned once."""
        if (tuple(float(c) for c in origin) == self.mission.origin
                and yaw0 == self.mission.yaw0):
            return self
        return Governed(self.mission.with_origin(origin, yaw0), **self.limits)

    def segment_at(self, t: float) -> str:
        return self.mission.segment_at(t)

    def reference(self, t: float) -> Reference:
        r = self.mission.reference(t)
        if not 0.0 <= t < self.duration:
            return r
        k = min(int(t / self.dt), len(self.ts) - 1)
        return Reference(self.p[k].copy(), self.v[k].copy(), self.a[k].copy(), r.yaw,
                         r.yaw_rate, r.yaw_accel)


def main() -> None:
    mission = load_mission("hold_circle_hold")
    placed = mission.with_origin((0.0, 0.0, -mission.start_altitude), 0.0)
    variants = {"the step itself (as the app flies)": None,
                "governor 7 m/s^2, 60 m/s^3": {"a_xy": 7.0, "jerk": 60.0},
                "governor 9 m/s^2, 120 m/s^3": {"a_xy": 9.0, "jerk": 120.0},
                "governor 9 m/s^2, 30 m/s^3": {"a_xy": 9.0, "jerk": 30.0}}
    print(f"{'EHGO-RLS-DI, px4_sih, 20 ms delay':<38}{'x':>8}{'y':>8}{'z':>8}{'psi':>8}"
          f"{'total':>8}   path alone: y")
    for label, limits in variants.items():
        flown = mission if limits is None else Governed(placed, **limits)
        res = simulate("ehgo-rls-di", flown, airframe="px4_sih", env="default",
                       gains="px4_sih", output="rotors", scenario=Scenario(delay_periods=5))
        arr = dict(res.arrays)
        ref = np.array([placed.reference(t).position for t in arr["t"]])
        arr["xr"], arr["yr"], arr["zr"] = ref.T
        r = rmse(arr, 0.0, mission.duration)
        alone = ""
        if limits is not None:
            y_ref = np.array([placed.reference(t).position[1] for t in flown.ts])
            alone = f"{math.sqrt(np.mean((flown.p[:, 1] - y_ref) ** 2)):.3f}"
        flag = " (diverged)" if res.diverged else ""
        print(f"{label:<38}" + "".join(f"{r[k]:8.3f}" for k in ("x", "y", "z", "psi", "total"))
              + f"   {alone}{flag}")


if __name__ == "__main__":
    main()
