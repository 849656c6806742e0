"""`offboard reproduce hardware`: which vehicle-vs-model differences separate RLS-DI from FL.

Table 2 (Section 6.4, outdoor flight) reports EHGO-RLS-DI 38.1 % better than EHGO-FL (0.4776
against 0.7714). On our bundled plant the two fly the Table 2 setting alike (the DI with the
paper's gains reaches FL's root within each period, offboard/control/rls_di.py). This study flies
both on the Table 2 setting (config/reproduce/hardware.yaml) with one realistic difference
between the vehicle and the controller's model at a time (offboard.simulate.Scenario: mass and
inertia model error, motor lag, rate-loop / actuator delay, sensor noise, input-Jacobian error in
each placement) and for each gains pair (the flight's paper_hw_ekf, and the scaled-P0 (27) that
makes the DI genuinely dynamic), and reports per-axis RMSe and (FL - RLS-DI) / FL in %.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from offboard.config import CONFIG_DIR, ConfigError, Section, resolve
from offboard.simulate import SIM_OUTPUTS

REPRO_DIR = CONFIG_DIR / "reproduce"
AXES = ("x", "y", "z", "psi", "total")
RLS, FL = "ehgo-rls-di", "ehgo-fl"


@dataclass(frozen=True)
class HardwareSettings:
    """See config/reproduce/hardware.yaml. pairs: name -> (RLS-DI gains, FL gains);
    differences: name -> Scenario keywords; t_end s or None (the mission's duration)."""

    file: str
    airframe: str
    sim: str
    seed: int
    output: str
    missions: list[str]
    t_end: float | None
    pairs: dict[str, tuple[str, str]]
    differences: dict[str, dict]
    paper: dict[str, dict[str, float]]


def load_hardware(path: str | Path = "hardware") -> HardwareSettings:
    """Load and validate the study's settings (one-line ConfigError naming file and key)."""
    from offboard.control.gains import load_gains
    from offboard.simulate import Scenario

    p = resolve(path, REPRO_DIR)
    s = Section.from_file(p)
    missions = s.raw("missions")
    s.check("missions", isinstance(missions, list) and missions and all(
        isinstance(m, str) for m in missions), "expected a non-empty list of mission names")
    t_end = s.raw("t_end", None)
    s.check("t_end", t_end is None or (isinstance(t_end, (int, float))
                                       and not isinstance(t_end, bool) and t_end > 0),
            "expected null or a number of seconds > 0")
    ps = s.section("pairs")
    pairs = {}
    for name in list(ps.data):
        e = ps.section(name)
        pairs[str(name)] = (e.string("rls"), e.string("fl"))
        for k, g in zip(("rls", "fl"), pairs[str(name)], strict=True):
            try:
                load_gains(g)
            except ConfigError as err:
                e.check(k, False, f"expected a gains file in config/gains ({err})")
        e.done()
    ps.done()
    s.check("pairs", bool(pairs), "expected at least one pair")
    ds = s.section("differences")
    diffs = {}
    fields = {f.name for f in dataclasses.fields(Scenario)}
    for name in list(ds.data):
        kw = ds.raw(name)
        ds.check(name, isinstance(kw, dict), "expected a mapping of Scenario keywords")
        bad = sorted(set(kw) - fields)
        ds.check(name, not bad, f"unknown Scenario keyword(s) {', '.join(bad)}; expected "
                                f"from {', '.join(sorted(fields))}")
        try:
            Scenario(**kw)
        except (TypeError, ValueError) as err:
            ds.check(name, False, str(err))
        diffs[str(name)] = dict(kw)
    ds.done()
    s.check("differences", bool(diffs), "expected at least one difference")
    paper = s.raw("paper", {})
    out = HardwareSettings(
        file=str(p), airframe=s.string("airframe"), sim=s.string("sim"),
        seed=int(s.number("seed", 0, integer=True, min=0)),
        output=s.string("output", "rotors", choices=SIM_OUTPUTS),
        missions=[str(m) for m in missions], t_end=None if t_end is None else float(t_end),
        pairs=pairs, differences=diffs, paper=paper if isinstance(paper, dict) else {})
    s.done()
    return out


def _fly(job: tuple) -> tuple[tuple, dict]:
    """One offline flight; returns (key, {rmse per axis, diverged, reason})."""
    key, settings, mission, controller, gains, kw = job
    from offboard.simulate import Scenario, simulate

    try:
        r = simulate(controller, mission, settings.airframe, settings.sim, t_end=settings.t_end,
                     seed=settings.seed, output=settings.output, gains=gains,
                     scenario=Scenario(**kw))
    except (ConfigError, ValueError) as err:  # e.g. a DI that cannot contract with this P0
        return key, {"rmse": None, "diverged": False, "status": "refused", "reason": str(err)}
    return key, {"rmse": {k: float(r.rmse[k]) for k in AXES} if not r.diverged else None,
                 "rmse_partial": {k: float(r.rmse[k]) for k in AXES},
                 "diverged": bool(r.diverged), "status": "diverged" if r.diverged else "ok",
                 "reason": r.reason or ""}


def _diff_pct(rls: dict, fl: dict) -> dict[str, float | None]:
    """(FL - RLS-DI) / FL in % per axis (positive: RLS-DI better)."""
    a, b = rls.get("rmse"), fl.get("rmse")
    if not a or not b:
        return dict.fromkeys(AXES)
    return {k: (100.0 * (b[k] - a[k]) / b[k] if b[k] else None) for k in AXES}


def run_hardware(settings: HardwareSettings, jobs: int | None = None) -> dict:
    """Fly every (mission, pair, difference) for both controllers; FL flights shared by two
    pairs with the same FL gains are flown once. Returns the JSON-ready result."""
    jobs = jobs or min(2, os.cpu_count() or 1)
    tasks: dict[tuple, tuple] = {}
    for m in settings.missions:
        for rls_g, fl_g in settings.pairs.values():
            for d, kw in settings.differences.items():
                for c, g in ((RLS, rls_g), (FL, fl_g)):
                    key = (m, c, g, d)
                    tasks.setdefault(key, (key, settings, m, c, g, kw))
    todo = list(tasks.values())
    if jobs > 1 and len(todo) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            flights = dict(ex.map(_fly, todo))
    else:
        flights = dict(_fly(t) for t in todo)
    rows = []
    for m in settings.missions:
        for pname, (rls_g, fl_g) in settings.pairs.items():
            for d, kw in settings.differences.items():
                a, b = flights[(m, RLS, rls_g, d)], flights[(m, FL, fl_g, d)]
                rows.append({"mission": m, "pair": pname, "rls_gains": rls_g, "fl_gains": fl_g,
                             "difference": d, "scenario": kw, RLS: a, FL: b,
                             "improvement_pct": _diff_pct(a, b)})
    paper = settings.paper
    pa, pb = paper.get(RLS), paper.get(FL)
    paper_imp = ({k: 100.0 * (pb[k] - pa[k]) / pb[k] for k in AXES}
                 if isinstance(pa, dict) and isinstance(pb, dict) else None)
    return {"setup": {"airframe": settings.airframe, "sim": settings.sim,
                      "seed": settings.seed, "output": settings.output,
                      "t_end_s": settings.t_end, "settings": settings.file},
            "paper": {**paper, "improvement_pct": paper_imp},
            "rows": rows, "flights": len(todo),
            "summary": _summary(rows)}


def _summary(rows: list[dict]) -> dict:
    """The difference with the largest and the smallest total improvement, per pair."""
    out: dict = {}
    for r in rows:
        v = r["improvement_pct"]["total"]
        if v is None:
            continue
        o = out.setdefault(f"{r['mission']}/{r['pair']}", {"max": None, "min": None})
        if o["max"] is None or v > o["max"][1]:
            o["max"] = (r["difference"], v)
        if o["min"] is None or v < o["min"][1]:
            o["min"] = (r["difference"], v)
    return out


def _terms(d: dict) -> str:
    r = d.get("rmse")
    if not r:
        return f"{d['status']:>34}"
    return "".join(f"{r[k]:>7.4f}" for k in AXES[:4]) + f"{r['total']:>8.4f}"


def _pcts(v: dict) -> str:
    return "".join("      -" if v[k] is None else f"{v[k]:>+7.1f}" for k in AXES)


def format_hardware(res: dict) -> str:
    """Text table: per mission and pair, RLS-DI and FL per-axis RMSe and the difference."""
    s = res["setup"]
    lines = [f"Hardware comparison, Table 2 setting offline: sim {s['sim']}, seed {s['seed']}, "
             f"output {s['output']}, airframe {s['airframe']}"
             + (f", t_end {s['t_end_s']:g} s" if s["t_end_s"] else ""),
             "RMSe x / y / z / psi / total (m, rad); diff % = (FL - RLS-DI) / FL per axis "
             "(positive: RLS-DI better)", ""]
    hdr = (f"{'difference':<18}{'RLS-DI  x      y      z    psi   total':>38}"
           f"{'FL  x      y      z    psi   total':>38}{'diff %  x   y   z  psi total':>38}")
    p = res["paper"]
    if isinstance(p.get(RLS), dict) and isinstance(p.get(FL), dict):
        lines.append(hdr)
        lines.append(f"{'paper (hardware)':<18}    {_terms({'rmse': p[RLS]})}    "
                     f"{_terms({'rmse': p[FL]})}   {_pcts(p['improvement_pct'])}")
    key = None
    for r in res["rows"]:
        if (r["mission"], r["pair"]) != key:
            key = (r["mission"], r["pair"])
            lines += ["", f"{r['mission']}, pair {r['pair']} (RLS-DI {r['rls_gains']}, "
                      f"FL {r['fl_gains']}):", hdr]
        note = ""
        for c in (RLS, FL):
            if r[c]["status"] != "ok":
                note += f"  [{c}: {r[c]['reason']}]"
        lines.append(f"{r['difference']:<18}    {_terms(r[RLS])}    {_terms(r[FL])}   "
                     f"{_pcts(r['improvement_pct'])}{note}")
    return "\n".join(lines)
