"""Section 5 / Table 1: EHGO-RLS-DI vs EHGO-FL vs DOB-CSMC with the continuous-time controllers.

Setup (all in config/reproduce/table1.yaml, with reasons): the paper's airframe, gains,
disturbances (sigma_X = -3 sin 2t, sigma_Theta = cos t on every axis), reference
[5 sin t, 5 cos t, 5 sin t], psi_d = 0, and initial conditions; one diagonal perturbation of the
input Jacobian shared by all controllers, D = p * diag(B_d(0)) added to the plant's true B_d
(sim/plant.py), i.e. the real torque effectiveness is (1 + p) times the nominal one; RMSe as
the paper defines it over a stated window; then the same for every p of the sweep.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from offboard.repro.continuous import SolverSettings, Trajectory, rmse_terms, simulate_continuous
from offboard.repro.plant_adapter import PlantAdapter
from offboard.repro.settings import Table1Settings

EHGO_CONTROLLERS = ("ehgo-rls-di", "ehgo-fl")


def perturbation_vector(airframe, p: float) -> np.ndarray:
    """The diagonal D (1/(kg m^2)) added to the true B_d for relative size p: D = p / I."""
    return p / np.asarray(airframe.inertia, dtype=float)


def run_one(settings: Table1Settings, name: str, p: float, t_end: float,
            solver: SolverSettings | None = None) -> Trajectory:
    """One closed-loop continuous run of controller `name` with relative perturbation p."""
    from offboard.airframe import load_airframe
    from offboard.control import build_controller
    from offboard.mission import load_mission
    from sim.environment import load_environment

    airframe = load_airframe(settings.airframe)
    env = load_environment(settings.sim)
    env = env.replace(perturbation=tuple(perturbation_vector(airframe, p)))
    gains = settings.gains if name in EHGO_CONTROLLERS else None
    ctrl = build_controller(name, airframe, gains=gains)
    mission = load_mission(settings.mission)
    plant = PlantAdapter(airframe, env)
    x0 = plant.initial_state(settings.position, settings.velocity, settings.euler,
                             settings.euler_rates)
    traj = simulate_continuous(ctrl, plant, x0, mission.reference, t_end,
                               solver or settings.solver)
    traj.name = name
    return traj


def _run_job(args) -> tuple[str, float, Trajectory]:
    settings, name, p, t_end, solver = args
    return name, p, run_one(settings, name, p, t_end, solver)


def _summary(traj: Trajectory, window) -> dict:
    """RMSe of one run over `window`, and its status: "ok", "diverged" (position error,
    non-finite state or flipped over) or "unfinished" (the solver budget ran out first)."""
    r = rmse_terms(traj, *window)
    complete = traj.t.size > 0 and traj.t[-1] >= window[1] - 1e-9
    status = "diverged" if traj.diverged else ("unfinished" if traj.unfinished or not complete
                                               else "ok")
    # A run that stopped before the end of the window did not track the reference over it:
    # no RMSe is reported for it (its partial terms stay in rmse_terms for information).
    return {
        "rmse": r["total"] if status == "ok" else None,
        "rmse_terms": r,
        "diverged": status == "diverged",
        "status": status,
        "reason": traj.reason,
        "wall_s": round(traj.wall_s, 3),
        "nfev": traj.nfev,
    }


def run_table1(settings: Table1Settings, *, sweep: bool = True, check_accuracy: bool = False,
               jobs: int | None = None) -> tuple[dict, dict[str, Trajectory]]:
    """Run the headline case and (optionally) the sweep. Returns (result dict for JSON /
    printing, headline trajectories by controller name for plotting)."""
    jobs = jobs or min(2, os.cpu_count() or 1)
    tasks = [(settings, c, settings.perturbation, settings.t_end, None)
             for c in settings.controllers]
    # a sweep point equal to the headline (same p, same length) reuses the headline runs
    reuse = settings.sweep_t_end == settings.t_end
    sweep_new = [p for p in settings.sweep if not (reuse and p == settings.perturbation)]
    if sweep:
        tasks += [(settings, c, p, settings.sweep_t_end, None)
                  for p in sweep_new for c in settings.controllers]
    if check_accuracy:
        half = replace(settings.solver, rtol=settings.solver.rtol / 2,
                       atol=settings.solver.atol / 2)
        tasks += [(settings, c, settings.perturbation, settings.window[1], half)
                  for c in settings.controllers]
    results: list[tuple[str, float, Trajectory]] = []
    if jobs > 1:
        # largest perturbations first: they are the slow ones (long oscillatory transients),
        # so starting them early keeps both workers busy until the end
        order = sorted(range(len(tasks)), key=lambda i: -abs(tasks[i][2]))
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            futs = {i: ex.submit(_run_job, tasks[i]) for i in order}
            results = [futs[i].result() for i in range(len(tasks))]
    else:
        results = [_run_job(t) for t in tasks]
    n_c = len(settings.controllers)
    head = results[:n_c]
    rest = results[n_c:]
    sweep_res = rest[: len(sweep_new) * n_c] if sweep else []
    acc_res = rest[len(sweep_res):]

    controllers = {}
    for name, _, tr in head:
        d = _summary(tr, settings.window)
        d["windows"] = {f"{w[0]:g}-{w[1]:g}": _summary(tr, w)["rmse"]
                        for w in settings.extra_windows}
        controllers[name] = d
    out: dict = {
        "window_s": list(settings.window),
        "t_end_s": settings.t_end,
        "perturbation": {
            "relative": settings.perturbation,
            "added_to_B_d": None,
            "meaning": "true torque effectiveness = (1 + relative) x nominal on every axis; "
                       "D = relative * diag(I^-1) added to the plant's B_d",
        },
        "controllers": controllers,
        "paper": dict(settings.paper),
        "setup": {"airframe": settings.airframe, "gains": settings.gains, "sim": settings.sim,
                  "mission": settings.mission, "settings": settings.file},
        "solver": {"method": settings.solver.method, "rtol": settings.solver.rtol,
                   "atol": settings.solver.atol, "max_step": settings.solver.max_step},
    }
    from offboard.airframe import load_airframe

    af = load_airframe(settings.airframe)
    out["perturbation"]["added_to_B_d"] = [round(float(v), 6) for v in
                                           perturbation_vector(af, settings.perturbation)]
    for name, d in controllers.items():
        pv = settings.paper.get(name)
        d["vs_paper_pct"] = (100.0 * (d["rmse"] - pv) / pv if isinstance(pv, (int, float))
                             and not isinstance(pv, bool) and d["rmse"] is not None else None)
    a, b = controllers.get("ehgo-rls-di"), controllers.get("ehgo-fl")
    if a and b and a["rmse"] is not None and b["rmse"] is not None:
        out["improvement_pct"] = 100.0 * (b["rmse"] - a["rmse"]) / b["rmse"]
    else:
        out["improvement_pct"] = None
    if sweep:
        by_p = {p: sweep_res[i * n_c:(i + 1) * n_c] for i, p in enumerate(sweep_new)}
        rows = []
        for p in settings.sweep:
            row = {"relative": p}
            for name, _, tr in by_p.get(p, head):
                s = _summary(tr, settings.window)
                row[name] = {k: s[k] for k in ("rmse", "diverged", "status", "reason")}
            rows.append(row)
        out["sweep"] = rows
    if check_accuracy:
        acc = {}
        for name, _, tr in acc_res:
            fine = _summary(tr, settings.window)["rmse"]
            base = controllers[name]["rmse"]
            rel = (abs(fine - base) / abs(base) * 100.0 if fine is not None and base
                   else None)
            acc[name] = {"rmse_half_tol": fine, "change_pct": rel}
        out["accuracy"] = {"rtol": settings.solver.rtol / 2, "atol": settings.solver.atol / 2,
                           "controllers": acc}
    return out, {name: tr for name, _, tr in head}


def _fmt(v, nd: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    return f"{v:.{nd}f}"


def format_table1(res: dict) -> str:
    """Human-readable report: paper vs ours, improvement, sweep."""
    w = res["window_s"]
    p = res["perturbation"]
    lines = [
        "Table 1 (Section 5): RMSe = rms(x1-xr) + rms(y1-yr) + rms(z1-zr) + rms(psi_r-psi1)",
        f"window {w[0]:g}-{w[1]:g} s; input-Jacobian perturbation: true torque effectiveness "
        f"x{1 + p['relative']:g} (D = {p['added_to_B_d']} 1/(kg m^2) added to B_d)",
        f"airframe {res['setup']['airframe']}, EHGO gains {res['setup']['gains']}, "
        f"sim {res['setup']['sim']}, mission {res['setup']['mission']}",
        "",
        f"{'controller':<13}{'paper':>10}{'ours':>10}{'diff':>9}   x / y / z / psi terms",
    ]
    paper = res["paper"]
    for name, d in res["controllers"].items():
        pv = paper.get(name)
        ours = d["rmse"]
        if ours is None:
            ours_s = d["status"]
        else:
            ours_s = _fmt(ours)
        if isinstance(pv, (int, float)) and ours is not None:
            diff = f"{100 * (ours - pv) / pv:+.1f}%"
        else:
            diff = "-"
        t = d["rmse_terms"]
        terms = " / ".join(_fmt(t[k], 3) for k in ("x", "y", "z", "psi"))
        extra = f"  ({d['reason']})" if d["status"] != "ok" and d["reason"] else ""
        lines.append(f"{name:<13}{_fmt(pv):>10}{ours_s:>10}{diff:>9}   {terms}{extra}")
    imp = res.get("improvement_pct")
    lines.append("")
    lines.append(f"EHGO-RLS-DI improvement over EHGO-FL: paper "
                 f"{_fmt(paper.get('improvement_pct'), 2)} %, ours {_fmt(imp, 2)} %")
    wins = {k: d.get("windows", {}) for k, d in res["controllers"].items()}
    if any(wins.values()):
        keys = list(next(iter(wins.values())).keys())
        lines.append("")
        lines.append("RMSe over other windows (s): " + ", ".join(keys))
        for name, ws in wins.items():
            lines.append(f"  {name:<13}" + "  ".join(_fmt(ws.get(k)) for k in keys))
    if "accuracy" in res:
        a = res["accuracy"]
        lines.append("")
        lines.append(f"accuracy check (rtol {a['rtol']:g}, atol {a['atol']:g}):")
        for name, d in a["controllers"].items():
            lines.append(f"  {name:<13} RMSe {_fmt(d['rmse_half_tol'])}  change "
                         f"{_fmt(d['change_pct'], 3)} %")
    if "sweep" in res:
        names = list(res["controllers"])
        lines.append("")
        lines.append(f"sweep: RMSe over {w[0]:g}-{w[1]:g} s vs perturbation "
                     "(effectiveness factor 1 + p)")
        lines.append(f"{'p':>7}{'factor':>8}" + "".join(f"{n:>14}" for n in names))
        for row in res["sweep"]:
            cells = []
            for n in names:
                c = row[n]
                cells.append(f"{c['status'] if c['status'] != 'ok' else _fmt(c['rmse']):>14}")
            lines.append(f"{row['relative']:>7g}{1 + row['relative']:>8g}" + "".join(cells))
    return "\n".join(lines)
