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

from offboard.control.factory import EHGO_CONTROLLERS
from offboard.repro.continuous import SolverSettings, Trajectory, rmse_terms, simulate_continuous
from offboard.repro.perturbed import PLANT, Placement, build_perturbed, rotational_gain
from offboard.repro.plant_adapter import PlantAdapter
from offboard.repro.settings import Table1Settings


def perturbation_vector(airframe, p: float) -> np.ndarray:
    """The diagonal D (1/(kg m^2)) added to the true B_d for relative size p: D = p / I."""
    return p / np.asarray(airframe.inertia, dtype=float)


def run_one(settings: Table1Settings, name: str, p: float, t_end: float,
            solver: SolverSettings | None = None, placement: Placement = PLANT) -> Trajectory:
    """One closed-loop continuous run of controller `name` with relative perturbation p,
    placed as `placement` says (offboard/repro/perturbed.py)."""
    from offboard.airframe import load_airframe
    from offboard.control.gains import load_gains
    from offboard.mission import load_mission
    from sim.environment import load_environment

    airframe = load_airframe(settings.airframe)
    env = load_environment(settings.sim)
    D = perturbation_vector(airframe, p)
    env = env.replace(perturbation=tuple(D) if placement.in_plant else (0.0, 0.0, 0.0))
    gains = load_gains(settings.gains) if name in EHGO_CONTROLLERS else None
    ctrl = build_perturbed(name, airframe, gains, D, p, placement)
    mission = load_mission(settings.mission)
    plant = PlantAdapter(airframe, env)
    x0 = plant.initial_state(settings.position, settings.velocity, settings.euler,
                             settings.euler_rates)
    traj = simulate_continuous(ctrl, plant, x0, mission.reference, t_end,
                               solver or settings.solver)
    traj.name = name
    return traj


def _run_job(args) -> tuple[tuple, Trajectory]:
    key, settings, name, p, t_end, solver, placement = args
    return key, run_one(settings, name, p, t_end, solver, placement)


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


def _improvement(a: dict | None, b: dict | None) -> float | None:
    """(FL - RLS-DI) / FL in % from two summaries (None when either has no RMSe)."""
    if a and b and a.get("rmse") is not None and b.get("rmse") is not None:
        return 100.0 * (b["rmse"] - a["rmse"]) / b["rmse"]
    return None


def _axis_improvement(a: dict | None, b: dict | None) -> dict[str, float | None]:
    """The same per RMSe term (x, y, z, psi, total)."""
    out: dict[str, float | None] = {}
    for k in ("x", "y", "z", "psi", "total"):
        ra = a["rmse_terms"][k] if a and a.get("rmse") is not None else None
        rb = b["rmse_terms"][k] if b and b.get("rmse") is not None else None
        out[k] = 100.0 * (rb - ra) / rb if ra is not None and rb else None
    return out


def selected_placements(settings: Table1Settings, names: list[str] | None) -> list[Placement]:
    """The placements to run: `names` (validated by the caller) or the settings' default."""
    return [settings.placements[n] for n in (names or settings.default_placements)]


def run_table1(settings: Table1Settings, *, sweep: bool = True, check_accuracy: bool = False,
               jobs: int | None = None, placements: list[str] | None = None,
               placement_sweep: list[float] | None = None
               ) -> tuple[dict, dict[str, Trajectory]]:
    """Run the headline case and (optionally) the sweep for every selected placement (the
    first is the headline of the top-level keys; it sweeps `settings.sweep`, the others
    `placement_sweep`, default settings.placement_sweep). Returns (result dict for JSON /
    printing, headline trajectories of the first placement by controller name)."""
    jobs = jobs or min(2, os.cpu_count() or 1)
    pls = selected_placements(settings, placements)
    other_sweep = settings.placement_sweep if placement_sweep is None else placement_sweep
    ctrls = settings.controllers
    P = settings.perturbation
    reuse = settings.sweep_t_end == settings.t_end
    tasks: list[tuple] = []
    sweeps: dict[str, list[float]] = {}
    for i, pl in enumerate(pls):
        tasks += [((pl.name, "head", P, c), settings, c, P, settings.t_end, None, pl)
                  for c in ctrls]
        ps = (settings.sweep if i == 0 else other_sweep) if sweep else []
        sweeps[pl.name] = ps
        # a sweep point equal to the headline (same p, same length) reuses the headline runs
        tasks += [((pl.name, "sweep", p, c), settings, c, p, settings.sweep_t_end, None, pl)
                  for p in ps if not (reuse and p == P) for c in ctrls]
    if check_accuracy:
        half = replace(settings.solver, rtol=settings.solver.rtol / 2,
                       atol=settings.solver.atol / 2)
        tasks += [((pls[0].name, "acc", P, c), settings, c, P, settings.window[1], half, pls[0])
                  for c in ctrls]
    results: dict[tuple, Trajectory] = {}
    if jobs > 1:
        # largest perturbations first: they are the slow ones (long oscillatory transients),
        # so starting them early keeps both workers busy until the end
        order = sorted(range(len(tasks)), key=lambda i: -abs(tasks[i][3]))
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            futs = [ex.submit(_run_job, tasks[i]) for i in order]
            results = dict(f.result() for f in futs)
    else:
        results = dict(_run_job(t) for t in tasks)

    from offboard.airframe import load_airframe

    af = load_airframe(settings.airframe)
    blocks = {pl.name: _placement_block(settings, pl, results, sweeps[pl.name], reuse)
              for pl in pls}
    head = blocks[pls[0].name]
    out: dict = {
        "window_s": list(settings.window),
        "t_end_s": settings.t_end,
        "perturbation": {
            "relative": P,
            "added_to_B_d": [round(float(v), 6) for v in perturbation_vector(af, P)],
            "meaning": "D = relative * diag(I^-1) 1/(kg m^2); where it is added: see "
                       "placements (the headline: " + pls[0].describe() + ")",
        },
        "headline_placement": pls[0].name,
        "controllers": head["controllers"],
        "improvement_pct": head["improvement_pct"],
        "placements": blocks,
        "paper": dict(settings.paper),
        "setup": {"airframe": settings.airframe, "gains": settings.gains, "sim": settings.sim,
                  "mission": settings.mission, "settings": settings.file},
        "solver": {"method": settings.solver.method, "rtol": settings.solver.rtol,
                   "atol": settings.solver.atol, "max_step": settings.solver.max_step},
    }
    if sweep:
        out["sweep"] = head["sweep"]
    if check_accuracy:
        acc = {}
        for c in ctrls:
            fine = _summary(results[(pls[0].name, "acc", P, c)], settings.window)["rmse"]
            base = head["controllers"][c]["rmse"]
            rel = (abs(fine - base) / abs(base) * 100.0 if fine is not None and base
                   else None)
            acc[c] = {"rmse_half_tol": fine, "change_pct": rel}
        out["accuracy"] = {"rtol": settings.solver.rtol / 2, "atol": settings.solver.atol / 2,
                           "controllers": acc}
    return out, {c: results[(pls[0].name, "head", P, c)] for c in ctrls}


def _placement_block(settings: Table1Settings, pl: Placement, results: dict[tuple, Trajectory],
                     ps: list[float], reuse: bool) -> dict:
    """Headline summaries, RLS-DI vs FL (total and per axis), predicted gains and sweep of
    one placement."""
    P = settings.perturbation
    controllers = {}
    for c in settings.controllers:
        tr = results[(pl.name, "head", P, c)]
        d = _summary(tr, settings.window)
        d["windows"] = {f"{w[0]:g}-{w[1]:g}": _summary(tr, w)["rmse"]
                        for w in settings.extra_windows}
        pv = settings.paper.get(c)
        d["vs_paper_pct"] = (100.0 * (d["rmse"] - pv) / pv if isinstance(pv, (int, float))
                             and not isinstance(pv, bool) and d["rmse"] is not None else None)
        if c in EHGO_CONTROLLERS:
            d["predicted_rotational_gain"] = rotational_gain(pl, P, c)
        if "P" in tr.estimates and tr.t.size:
            # RLS-DI's coefficient at the start and the end: P' = -P^T P washes P0 out
            Pd = np.diagonal(tr.estimates["P"], axis1=1, axis2=2)
            d["P_diag"] = {"t_s": [float(tr.t[0]), float(tr.t[-1])],
                           "start": Pd[0].tolist(), "end": Pd[-1].tolist()}
        controllers[c] = d
    a, b = controllers.get("ehgo-rls-di"), controllers.get("ehgo-fl")
    block = {"jacobian": pl.jacobian, "observer_model": pl.observer_model,
             "p0_rule": pl.p0_rule, "description": pl.describe(), "controllers": controllers,
             "improvement_pct": _improvement(a, b),
             "improvement_per_axis_pct": _axis_improvement(a, b), "sweep": []}
    for p in ps:
        kind = "head" if reuse and p == P else "sweep"
        row: dict = {"relative": p}
        for c in settings.controllers:
            s = _summary(results[(pl.name, kind, p, c)], settings.window)
            row[c] = {k: s[k] for k in ("rmse", "rmse_terms", "diverged", "status", "reason")}
        row["improvement_pct"] = _improvement(row.get("ehgo-rls-di"), row.get("ehgo-fl"))
        block["sweep"].append(row)
    return block


def _fmt(v, nd: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    return f"{v:.{nd}f}"


def format_table1(res: dict) -> str:
    """Human-readable report: paper vs ours (headline placement), every placement side by
    side, improvement, sweeps."""
    w = res["window_s"]
    p = res["perturbation"]
    head = res.get("headline_placement", "plant")
    desc = res.get("placements", {}).get(head, {}).get("description", "D in the plant's B_d")
    lines = [
        "Table 1 (Section 5): RMSe = rms(x1-xr) + rms(y1-yr) + rms(z1-zr) + rms(psi_r-psi1)",
        f"window {w[0]:g}-{w[1]:g} s; input-Jacobian perturbation p = {p['relative']:g} "
        f"(D = {p['added_to_B_d']} 1/(kg m^2)); headline placement {head}: {desc}",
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
    lines += _format_placements(res)
    for pname, block in res.get("placements", {}).items():
        if block["sweep"]:
            lines += _format_sweep(res, pname, block)
    return "\n".join(lines)


def _pct(v) -> str:
    return "-" if v is None else f"{v:+.2f}%"


def _format_placements(res: dict) -> list[str]:
    """Every placement side by side at the headline p, paper first, with per-axis terms."""
    blocks = res.get("placements", {})
    if not blocks:
        return []
    paper = res["paper"]
    names = [n for n in ("ehgo-rls-di", "ehgo-fl", "dob-csmc") if n in res["controllers"]]
    p = res["perturbation"]["relative"]
    lines = ["", f"Where the perturbation sits (p = {p:g}; RMSe {res['window_s'][0]:g}-"
             f"{res['window_s'][1]:g} s; g = predicted angular-acceleration gain, 1 = exact; "
             "RLS vs FL = (FL - RLS-DI) / FL):",
             f"{'placement':<22}{'jacobian':<11}{'observer':<10}"
             + "".join(f"{n:>13}" for n in names) + f"{'RLS vs FL':>11}{'g RLS':>8}{'g FL':>8}",
             f"{'paper (Table 1)':<43}" + "".join(f"{_fmt(paper.get(n)):>13}" for n in names)
             + f"{_fmt(paper.get('improvement_pct'), 2) + '%':>11}"]
    for pname, b in blocks.items():
        c = b["controllers"]
        cells = "".join(f"{_fmt(c[n]['rmse'] if c[n]['rmse'] is not None else c[n]['status']):>13}"
                        for n in names)
        g = [c.get(n, {}).get("predicted_rotational_gain") for n in ("ehgo-rls-di", "ehgo-fl")]
        lines.append(f"{pname:<22}{b['jacobian']:<11}{b['observer_model']:<10}{cells}"
                     f"{_pct(b['improvement_pct']):>11}{_fmt(g[0], 3):>8}{_fmt(g[1], 3):>8}")
        axes = ("x", "y", "z", "psi")
        per = "  ".join(f"{n}: " + "/".join(_fmt(c[n]["rmse_terms"][k], 3) for k in axes)
                        for n in names)
        ax = b["improvement_per_axis_pct"]
        lines.append(f"{'':<4}x/y/z/psi  {per}  RLS vs FL: "
                     + "/".join(_pct(ax[k]) for k in axes))
    return lines


def _format_sweep(res: dict, pname: str, block: dict) -> list[str]:
    names = list(res["controllers"])
    w = res["window_s"]
    lines = ["", f"sweep, placement {pname} ({block['description']}): RMSe over {w[0]:g}-"
             f"{w[1]:g} s vs perturbation (effectiveness factor 1 + p)",
             f"{'p':>7}{'factor':>8}" + "".join(f"{n:>14}" for n in names)
             + f"{'RLS vs FL':>11}"]
    for row in block["sweep"]:
        cells = []
        for n in names:
            c = row[n]
            cells.append(f"{c['status'] if c['status'] != 'ok' else _fmt(c['rmse']):>14}")
        lines.append(f"{row['relative']:>7g}{1 + row['relative']:>8g}" + "".join(cells)
                     + f"{_pct(row['improvement_pct']):>11}")
    return lines
