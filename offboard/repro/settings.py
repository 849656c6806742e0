"""Reproduction settings: config/reproduce/table1.yaml and discrete.yaml, validated through
offboard.config.Section (one-line errors naming file, key and rule)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard.config import CONFIG_DIR, Section, resolve
from offboard.control.factory import CONTROLLERS
from offboard.repro.continuous import SolverSettings
from offboard.repro.perturbed import (
    JACOBIAN_PLACEMENTS,
    OBSERVER_MODELS,
    P0_RULES,
    PLANT,
    Placement,
)

REPRO_DIR = CONFIG_DIR / "reproduce"


def _window(s: Section, key: str, w) -> tuple[float, float]:
    ok = (isinstance(w, (list, tuple)) and len(w) == 2
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in w)
          and 0 <= w[0] < w[1])
    s.check(key, ok, f"expected [t0, t1] with 0 <= t0 < t1, got {w!r}")
    return float(w[0]), float(w[1])


@dataclass
class Table1Settings:
    """See config/reproduce/table1.yaml for the meaning and the reasons of every value."""

    file: str
    airframe: str
    gains: str
    sim: str
    mission: str
    controllers: list[str]
    perturbation: float
    sweep: list[float]
    t_end: float
    window: tuple[float, float]
    extra_windows: list[tuple[float, float]]
    sweep_t_end: float
    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    euler_rates: np.ndarray
    solver: SolverSettings
    paper: dict[str, float | str] = field(default_factory=dict)
    #: readings of where the perturbation sits (offboard/repro/perturbed.py), by name; the
    #: first is the headline ("plant" in the bundled file)
    placements: dict[str, Placement] = field(default_factory=lambda: {"plant": PLANT})
    default_placements: list[str] = field(default_factory=lambda: ["plant"])
    #: sweep of every placement but the first (which uses `sweep`), fewer points for runtime
    placement_sweep: list[float] = field(default_factory=list)


def load_table1(path: str | Path = "table1") -> Table1Settings:
    p = resolve(path, REPRO_DIR)
    s = Section.from_file(p)
    ctrls = s.raw("controllers")
    s.check("controllers", isinstance(ctrls, list) and ctrls and all(c in CONTROLLERS
            for c in ctrls), f"expected a non-empty list from {', '.join(CONTROLLERS)}")
    pert = s.number("perturbation", min=-0.99)
    sweep = s.raw("sweep")
    s.check("sweep", isinstance(sweep, list) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and v > -1 for v in sweep),
        "expected a list of numbers > -1")
    t_end = s.number("t_end", positive=True)
    window = _window(s, "window", s.raw("window"))
    s.check("window", window[1] <= t_end + 1e-9, f"expected the window inside [0, t_end={t_end}]")
    extra = s.raw("extra_windows", [])
    s.check("extra_windows", isinstance(extra, list), "expected a list of [t0, t1]")
    extra_w = [_window(s, f"extra_windows[{i}]", w) for i, w in enumerate(extra)]
    for i, w in enumerate(extra_w):
        s.check(f"extra_windows[{i}]", w[1] <= t_end + 1e-9, f"expected inside [0, {t_end}]")
    sweep_t_end = s.number("sweep_t_end", t_end, positive=True)
    s.check("sweep_t_end", sweep_t_end >= window[1] and sweep_t_end <= t_end,
            "expected window end <= sweep_t_end <= t_end")
    ic = s.section("initial_state")
    pos = np.array(ic.vector("position", 3))
    vel = np.array(ic.vector("velocity", 3))
    eul = np.array(ic.vector("euler", 3))
    eul_r = np.array(ic.vector("euler_rates", 3, [0.0, 0.0, 0.0]))
    ic.check("euler", bool(np.all(np.abs(eul) < np.pi / 2)), "expected |angle| < pi/2")
    ic.done()
    so = s.section("solver", {})
    method = so.string("method", "Radau", choices=("Radau", "BDF", "LSODA"))
    solver = SolverSettings(
        method=method, rtol=so.number("rtol", 1e-6, positive=True),
        atol=so.number("atol", 1e-6, positive=True),
        max_step=so.number("max_step", 0.05, positive=True),
        sample_dt=so.number("sample_dt", 0.002, positive=True),
        wall_budget_s=so.number("wall_budget_s", 60.0, positive=True),
        max_evals=so.number("max_evals", 80_000, integer=True, min=1000),
        divergence_m=so.number("divergence_m", 50.0, positive=True))
    so.done()
    paper_s = s.section("paper", {})
    paper = {k: paper_s.raw(k) for k in list(paper_s.data)}
    placements, default_pl, pl_sweep = _placements(s)
    out = Table1Settings(
        file=str(p), airframe=s.string("airframe"), gains=s.string("gains"), sim=s.string("sim"),
        mission=s.string("mission"), controllers=list(ctrls), perturbation=pert,
        sweep=[float(v) for v in sweep], t_end=t_end, window=window, extra_windows=extra_w,
        sweep_t_end=sweep_t_end, position=pos, velocity=vel, euler=eul, euler_rates=eul_r,
        solver=solver, paper=paper, placements=placements, default_placements=default_pl,
        placement_sweep=pl_sweep)
    s.done()
    return out


def _numbers(s: Section, key: str, default) -> list[float]:
    v = s.raw(key, default)
    s.check(key, isinstance(v, list) and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and x > -1 for x in v),
        "expected a list of numbers > -1")
    return [float(x) for x in v]


def _placements(s: Section) -> tuple[dict[str, Placement], list[str], list[float]]:
    """placements: {name: {jacobian, observer_model, p0_rule}}, default_placements: [names],
    placement_sweep: [p, ...] (all optional: the plant reading alone)."""
    if not s.has("placements"):
        return {"plant": PLANT}, ["plant"], []
    sec = s.section("placements")
    out: dict[str, Placement] = {}
    for name in list(sec.data):
        e = sec.section(name)
        out[name] = Placement(
            name=str(name), jacobian=e.string("jacobian", choices=JACOBIAN_PLACEMENTS),
            observer_model=e.string("observer_model", "nominal", choices=OBSERVER_MODELS),
            p0_rule=e.string("p0_rule", "inverse", choices=P0_RULES))
        e.done()
    sec.done()
    s.check("placements", bool(out), "expected at least one placement")
    dflt = s.raw("default_placements", list(out))
    s.check("default_placements", isinstance(dflt, list) and dflt and all(
        d in out for d in dflt), f"expected a non-empty list from {', '.join(out)}")
    return out, [str(d) for d in dflt], _numbers(s, "placement_sweep", [])


@dataclass
class DiscreteSettings:
    """See config/reproduce/discrete.yaml."""

    file: str
    gains: str
    literal_gains: str
    airframe: str
    sim: str
    dt: float
    physics_dt: float
    t_end: float
    t_step: float
    hover_altitude: float
    steps: dict[str, np.ndarray]
    settling_band: float
    paper: dict[str, float]


def load_discrete(path: str | Path = "discrete") -> DiscreteSettings:
    p = resolve(path, REPRO_DIR)
    s = Section.from_file(p)
    dt = s.number("dt", positive=True)
    phys = s.number("physics_dt", positive=True)
    s.check("physics_dt", phys <= dt and abs(dt / phys - round(dt / phys)) < 1e-9,
            f"expected a divisor of dt = {dt}")
    st = s.section("steps")
    steps = {k: np.array(st.vector(k, 3)) for k in list(st.data)}
    for k, v in steps.items():
        st.check(k, float(np.linalg.norm(v)) > 0, "expected a non-zero step")
    st.done()
    s.check("steps", bool(steps), "expected at least one step")
    paper_s = s.section("paper")
    paper = {k: paper_s.number(k, positive=True) for k in ("rise_s", "peak_s", "settling_s")}
    paper_s.done()
    out = DiscreteSettings(
        file=str(p), gains=s.string("gains"), literal_gains=s.string("literal_gains", ""),
        airframe=s.string("airframe"), sim=s.string("sim"), dt=dt, physics_dt=phys,
        t_end=s.number("t_end", positive=True), t_step=s.number("t_step", 0.5, min=0.0),
        hover_altitude=s.number("hover_altitude", positive=True), steps=steps,
        settling_band=s.number("settling_band", positive=True, max=0.5), paper=paper)
    s.done()
    return out
