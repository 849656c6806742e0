"""Continuous-time closed loop: plant state and controller state integrated together.

The Section 5 controllers are ODEs (EHGO (3), RLS-DI (7), ...) whose fastest modes are near
5e4 1/s (observer, eps3 = 1e-4) and 1e5 1/s (DI loop, eps2 = 1e-3 with B_d ~ 1/Ixx ~ 100), while
the trajectory evolves on a 1 s scale. An explicit method would need a step of a few
microseconds; we integrate z = [plant state, controller state] with an implicit stiff method
(scipy.integrate.solve_ivp, Radau by default: L-stable, order 5, copes with the non-smooth
saturations (11) better than BDF in our checks) and verify accuracy by halving the tolerances
(see offboard/repro/table1.py and the tolerance study in config/reproduce/table1.yaml).

The plant is sim.plant (written independently of offboard/model.py), reached through the
small `ContinuousPlant` adapter so this module does not depend on its internals.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.integrate import BDF, LSODA, Radau

from offboard.types import Command, Measurement, Reference


class ContinuousPlant(Protocol):
    """What the closed loop needs from a plant, for any state vector x (not just the current)."""

    n: int  # state dimension

    def rhs(self, t: float, x: np.ndarray, thrust: float, torque: np.ndarray) -> np.ndarray:
        """dx/dt for collective thrust (N, up) and body torque (N m, FRD)."""
        ...

    def measure(self, t: float, x: np.ndarray) -> Measurement:
        """Exact output (position NED m, Euler rad, plus velocity / body rates) of state x."""
        ...

    def disturbances(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The true (sigma_X m/s^2, sigma_Theta rad/s^2) acting at t, as the paper defines them
        (sigma_Theta is the Euler-angle acceleration), for comparison with the estimates."""
        ...

    # Optional: failure(t, x) -> str | None, a reason to stop (e.g. "flipped over"); checked
    # after every accepted solver step.


class ContinuousController(Protocol):
    name: str

    def reset(self, meas: Measurement, ref: Reference) -> None: ...

    def initial_state(self) -> np.ndarray: ...

    def derivative(
        self, t: float, xc: np.ndarray, meas: Measurement, ref: Reference
    ) -> tuple[np.ndarray, Command]: ...


@dataclass
class SolverSettings:
    """method: a solve_ivp method name (Radau, BDF, LSODA); rtol, atol: tolerances;
    max_step s; sample_dt s: output grid (RMSe and plots are computed on it);
    max_evals: right-hand-side evaluations (Jacobian columns included) after which a run is
    stopped and reported as unfinished: a sustained fast oscillation drives the step size
    to microseconds (a well-behaved 10 s run needs 10-35k); counted, so the verdict does not
    depend on the machine's load; wall_budget_s: the same in wall-clock seconds, a backstop;
    divergence_m: stop when the position error exceeds it."""

    method: str = "Radau"
    rtol: float = 1e-6
    atol: float = 1e-6
    max_step: float = 0.05
    sample_dt: float = 0.002
    wall_budget_s: float = 60.0
    max_evals: int = 80_000
    divergence_m: float = 50.0


@dataclass
class Trajectory:
    """One closed-loop run, sampled on a uniform grid t (s). Arrays are (n,) or (n, 3)."""

    name: str
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    body_rates: np.ndarray
    ref_position: np.ndarray
    ref_velocity: np.ndarray
    ref_yaw: np.ndarray
    thrust: np.ndarray
    torque: np.ndarray
    attitude_sp: np.ndarray
    sigma_X: np.ndarray
    sigma_Theta: np.ndarray
    estimates: dict[str, np.ndarray] = field(default_factory=dict)
    euler_rates: np.ndarray | None = None
    diverged: bool = False
    reason: str = ""
    unfinished: bool = False  # stopped by the wall-clock budget, not by a divergence test
    nfev: int = 0
    wall_s: float = 0.0


METHODS = {"Radau": Radau, "BDF": BDF, "LSODA": LSODA}


class _Stop(Exception):
    """Raised from the right-hand side to abort a run that blew up or ran out of time."""

    def __init__(self, reason: str, budget: bool = False) -> None:
        super().__init__(reason)
        self.budget = budget


def simulate_continuous(
    controller: ContinuousController,
    plant: ContinuousPlant,
    x0: np.ndarray,
    reference: Callable[[float], Reference],
    t_end: float,
    solver: SolverSettings | None = None,
) -> Trajectory:
    """Integrate plant and controller from plant state x0 over [0, t_end] s.

    The controller is reset on the first measurement and reference, then its
    initial_state() is used (the Section 5 gains file carries the paper's initial U_R and
    observer estimates, which the controller applies in reset/initial_state)."""
    s = solver or SolverSettings()
    x0 = np.asarray(x0, dtype=float)
    n_p = plant.n
    meas0 = plant.measure(0.0, x0)
    ref0 = reference(0.0)
    controller.reset(meas0, ref0)
    xc0 = np.asarray(controller.initial_state(), dtype=float)
    z0 = np.concatenate([x0, xc0])
    nfev = 0
    start = time.perf_counter()
    memo: list = [None, None]

    def ref_at(t: float) -> Reference:
        # the solver evaluates many trial states at one t (a Jacobian is n columns at the
        # same t): the reference depends on t only, so compute it once per t
        if memo[0] != t:
            memo[0], memo[1] = t, reference(t)
        return memo[1]

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        nonlocal nfev
        nfev += 1
        if not np.all(np.isfinite(z)):
            raise _Stop(f"non-finite state at t = {t:.4f} s")
        if nfev > s.max_evals:
            raise _Stop(f"{s.max_evals} evaluations used up at t = {t:.4f} s", budget=True)
        if nfev % 256 == 0 and time.perf_counter() - start > s.wall_budget_s:
            raise _Stop(f"solver budget {s.wall_budget_s:g} s exceeded at t = {t:.4f} s",
                        budget=True)
        xp = z[:n_p]
        meas = plant.measure(t, xp)
        ref = ref_at(t)
        dxc, cmd = controller.derivative(t, z[n_p:], meas, ref)
        dxp = plant.rhs(t, xp, cmd.thrust, cmd.torque)
        return np.concatenate([dxp, dxc])

    failure = getattr(plant, "failure", None)
    n_s = int(round(t_end / s.sample_dt)) + 1
    t_eval = np.linspace(0.0, t_end, n_s)
    # Step the solver ourselves (instead of solve_ivp) so that a run which blows up keeps its
    # samples up to the last good step: the plot of a diverging controller shows how it went.
    ode = METHODS[s.method](rhs, 0.0, z0, t_end, rtol=s.rtol, atol=s.atol, max_step=s.max_step)
    out_t: list[float] = []
    out_z: list[np.ndarray] = []
    k = 0
    diverged, reason, unfinished = False, "", False
    while ode.status == "running":
        try:
            msg = ode.step()
        except _Stop as e:
            diverged, unfinished, reason = not e.budget, e.budget, str(e)
            if e.budget and ode.step_size is not None:
                reason += f" (step size down to {ode.step_size:.1e} s: a fast oscillation)"
            break
        if ode.status == "failed":
            diverged, reason = True, f"solver failed at t = {ode.t:.4f} s: {msg}"
            break
        dense = ode.dense_output()
        while k < n_s and t_eval[k] <= ode.t + 1e-12:
            out_t.append(float(t_eval[k]))
            out_z.append(dense(t_eval[k]))
            k += 1
        err = float(np.linalg.norm(ode.y[:3] - reference(ode.t).position))
        if not np.isfinite(err) or err > s.divergence_m:
            diverged = True
            reason = f"position error > {s.divergence_m:g} m at t = {ode.t:.3f} s"
            break
        bad = failure(ode.t, ode.y[:n_p]) if failure is not None else None
        if bad:
            diverged, reason = True, f"{bad} at t = {ode.t:.3f} s"
            break
    ts = np.array(out_t)
    zs = np.array(out_z).reshape(len(out_t), z0.size)
    wall = time.perf_counter() - start
    traj = _sample(controller, plant, reference, ts, zs, n_p)
    traj.diverged, traj.reason, traj.nfev, traj.wall_s = diverged, reason, nfev, wall
    traj.unfinished = unfinished
    return traj


def _sample(controller, plant, reference, ts, zs, n_p) -> Trajectory:
    """Re-evaluate measurements, references, commands and estimates on the output grid."""
    rows: dict[str, list] = {k: [] for k in (
        "position", "velocity", "euler", "body_rates", "ref_position", "ref_velocity", "ref_yaw",
        "thrust", "torque", "attitude_sp", "sigma_X", "sigma_Theta")}
    est: dict[str, list] = {}
    for t, z in zip(ts, zs, strict=True):
        xp = z[:n_p]
        meas = plant.measure(t, xp)
        ref = reference(t)
        _, cmd = controller.derivative(t, z[n_p:], meas, ref)
        sx, st = plant.disturbances(t, xp)
        rows["position"].append(meas.position)
        rows["velocity"].append(meas.velocity if meas.velocity is not None else np.full(3, np.nan))
        rows["euler"].append(meas.euler)
        rows["body_rates"].append(
            meas.body_rates if meas.body_rates is not None else np.full(3, np.nan))
        rows["ref_position"].append(ref.position)
        rows["ref_velocity"].append(ref.velocity)
        rows["ref_yaw"].append(ref.yaw)
        rows["thrust"].append(cmd.thrust)
        rows["torque"].append(cmd.torque)
        rows["attitude_sp"].append(cmd.attitude)
        rows["sigma_X"].append(sx)
        rows["sigma_Theta"].append(st)
        for k, v in cmd.estimates.items():
            est.setdefault(k, []).append(np.asarray(v, dtype=float))
    def arr(k: str, shape: tuple[int, ...]) -> np.ndarray:
        return np.array(rows[k], dtype=float).reshape((len(ts), *shape))

    euler = arr("euler", (3,))
    rates = arr("body_rates", (3,))
    er = getattr(plant, "euler_rates", None)
    euler_rates = (np.array([er(e, w) for e, w in zip(euler, rates, strict=True)])
                   if er is not None and len(ts) else None)
    return Trajectory(
        name=getattr(controller, "name", "?"), t=np.asarray(ts, dtype=float),
        euler_rates=euler_rates,
        position=arr("position", (3,)), velocity=arr("velocity", (3,)),
        euler=arr("euler", (3,)), body_rates=arr("body_rates", (3,)),
        ref_position=arr("ref_position", (3,)), ref_velocity=arr("ref_velocity", (3,)),
        ref_yaw=arr("ref_yaw", ()), thrust=arr("thrust", ()), torque=arr("torque", (3,)),
        attitude_sp=arr("attitude_sp", (3,)), sigma_X=arr("sigma_X", (3,)),
        sigma_Theta=arr("sigma_Theta", (3,)),
        estimates={k: np.array(v) for k, v in est.items()},
    )


def log_arrays(traj: Trajectory) -> dict[str, np.ndarray]:
    """The flight-log columns offboard.metrics needs (t, x, y, z, xr, yr, zr, psi, psir)."""
    return {"t": traj.t, "x": traj.position[:, 0], "y": traj.position[:, 1],
            "z": traj.position[:, 2], "xr": traj.ref_position[:, 0],
            "yr": traj.ref_position[:, 1], "zr": traj.ref_position[:, 2],
            "psi": traj.euler[:, 2], "psir": traj.ref_yaw}


def rmse_terms(traj: Trajectory, t0: float, t1: float) -> dict[str, float]:
    """The paper's RMSe (offboard.metrics.rmse) on the uniform output grid over [t0, t1] s."""
    from offboard.metrics import rmse

    return rmse(log_arrays(traj), t0, t1)
