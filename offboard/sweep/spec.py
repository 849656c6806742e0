"""Sweep specification: config/sweep/<name>.yaml -> SweepSpec -> the list of flights.

YAML keys (see config/sweep/default.yaml for a commented example):
  name, source              text
  mission                   missions/ name or path (default hold_circle_hold_smooth)
  t_end                     s, shorten every flight (default: the mission's duration)
  sim                       config/sim base environment (default windy: rotors, lag, noise)
  airframe                  config/airframes name (default paper_hw), the truth and the model
  output                    wrench | rotors
  controllers               non-empty list from ehgo-rls-di, ehgo-fl, dob-csmc, pid
  gains                     {controller: gains file} (optional; others use their default)
  seeds                     list of integers (wind gusts and sensor noise)
  grid                      {Scenario field: [values]}: full factorial (may be empty)
  fixed                     {Scenario field: value} held for every flight
  random                    {n, seed, ranges: {field: [lo, hi] or [choice, ...] for text}}:
                            n extra points drawn uniformly (optional)
  heatmap                   {x, y, facet (optional)}: grid fields of the PNG heat maps
  diverge_bound             m (default 50), simulate()'s position-error divergence bound
Scenario fields: offboard.simulate.Scenario (wind, gusts, wind_direction_deg, jacobian_error,
jacobian_placement, jacobian_observer, mass_error, inertia_error, motor_time_constant,
noise_scale, delay_periods, heading_error_deg, position_error_m). Every value is checked by
building the Scenario, so a bad value fails at load with the file and key, before any flight.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard.config import CONFIG_DIR, ConfigError, Section, resolve
from offboard.control import CONTROLLERS
from offboard.simulate import SIM_OUTPUTS, Scenario

SWEEP_DIR = CONFIG_DIR / "sweep"
#: Scenario fields a sweep may set, with their type
SCENARIO_FIELDS: dict[str, type] = {f.name: (bool if f.type in ("bool", bool) else
                                             str if f.name == "jacobian_placement" else float)
                                    for f in dataclasses.fields(Scenario)}
SCENARIO_FIELDS["delay_periods"] = int
SCENARIO_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Scenario)}


@dataclass(frozen=True)
class Flight:
    """One flight of a sweep: everything that determines it (its key hashes all of it)."""

    controller: str
    gains: str
    mission: str
    t_end: float | None
    sim: str
    airframe: str
    output: str
    seed: int
    diverge_bound: float
    scenario: dict
    #: gains-file keys over `gains` ({"eps2": 0.002, "translational": {"k1": [...]}}), as a
    #: file `extends: gains` would set them (offboard tune's candidates); {} for none
    gains_overrides: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        """Stable hash of every parameter (resume skips flights whose key is in the table)."""
        d = dataclasses.asdict(self)
        if not d["gains_overrides"]:
            del d["gains_overrides"]  # keys of plain sweep flights stay what they were
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def params(self) -> dict:
        """Flat row: the flight's parameters, every Scenario field as its own column."""
        d = {k: v for k, v in dataclasses.asdict(self).items()
             if k not in ("scenario", "gains_overrides")}
        full = {**SCENARIO_DEFAULTS, **self.scenario}
        return {"key": self.key, **d, **full}


@dataclass
class SweepSpec:
    """A loaded sweep file (see the module docstring)."""

    file: str
    name: str
    mission: str
    t_end: float | None
    sim: str
    airframe: str
    output: str
    controllers: list[str]
    gains: dict[str, str]
    seeds: list[int]
    grid: dict[str, list]
    fixed: dict
    random_n: int = 0
    random_seed: int = 0
    random_ranges: dict[str, list] = field(default_factory=dict)
    heatmap: dict[str, str | None] = field(default_factory=dict)
    diverge_bound: float = 50.0
    source: str = ""

    def points(self) -> list[dict]:
        """Scenario settings of every point: the grid's factorial product, then the random
        samples, each merged over `fixed`."""
        keys = list(self.grid)
        pts = [{**self.fixed, **dict(zip(keys, vals, strict=True))}
               for vals in itertools.product(*(self.grid[k] for k in keys))] if keys else []
        if self.random_n:
            rng = np.random.default_rng(self.random_seed)
            for _ in range(self.random_n):
                p = dict(self.fixed)
                for k, r in self.random_ranges.items():
                    if SCENARIO_FIELDS[k] is float:
                        p[k] = round(float(rng.uniform(r[0], r[1])), 6)
                    elif SCENARIO_FIELDS[k] is int:
                        p[k] = int(rng.integers(r[0], r[1] + 1))
                    else:
                        p[k] = r[int(rng.integers(len(r)))]
                pts.append(p)
        return pts

    def flights(self) -> list[Flight]:
        """Every flight: points x controllers x seeds (controller-major within a point, so the
        first results cover every controller)."""
        out = []
        for p in self.points():
            for seed in self.seeds:
                for c in self.controllers:
                    out.append(Flight(c, self.gains.get(c, ""), self.mission, self.t_end,
                                      self.sim, self.airframe, self.output, int(seed),
                                      self.diverge_bound, dict(sorted(p.items()))))
        return out


def _value(sec: Section, key: str, name: str, v):
    """Check one Scenario value of field `name` (type only; ranges by Scenario itself)."""
    t = SCENARIO_FIELDS[name]
    if t is bool:
        ok = isinstance(v, bool)
        want = "true or false"
    elif t is str:
        ok = isinstance(v, str)
        want = "a string"
    elif t is int:
        ok = isinstance(v, int) and not isinstance(v, bool)
        want = "an integer"
    else:
        ok = isinstance(v, (int, float)) and not isinstance(v, bool)
        want = "a number"
    if not ok:
        raise sec.error(key, f"expected {want}, got {v!r}")
    return float(v) if t is float else v


def _field_name(sec: Section, key: str) -> str:
    if key not in SCENARIO_FIELDS:
        raise sec.error(key, f"unknown scenario field; expected one of "
                             f"{', '.join(SCENARIO_FIELDS)}")
    return key


def load_sweep(path: str | Path = "default") -> SweepSpec:
    """Load and validate a sweep file by path or bare name in config/sweep/ (ConfigError with
    one line naming file, key and expectation)."""
    from offboard.mission import load_mission

    p = resolve(path, SWEEP_DIR)
    s = Section.from_file(p)
    name = s.string("name", p.stem)
    source = s.string("source", "")
    mission = s.string("mission", "hold_circle_hold_smooth")
    try:
        load_mission(mission)
    except ConfigError as e:
        raise s.error("mission", f"cannot load {mission!r} ({e})") from None
    t_end = s.raw("t_end", None)
    if t_end is not None:
        t_end = s.number("t_end", positive=True)
    sim = s.string("sim", "windy")
    airframe = s.string("airframe", "paper_hw")
    for k, v, d in (("sim", sim, CONFIG_DIR / "sim"), ("airframe", airframe,
                                                       CONFIG_DIR / "airframes")):
        try:
            resolve(v, d)
        except ConfigError:
            raise s.error(k, f"expected a file in {d.relative_to(CONFIG_DIR.parent)}/ or a "
                             f"path, got {v!r}") from None
    output = s.string("output", "wrench", choices=SIM_OUTPUTS)
    ctrls = s.raw("controllers", list(CONTROLLERS))
    s.check("controllers", isinstance(ctrls, list) and bool(ctrls)
            and all(c in CONTROLLERS for c in ctrls),
            f"expected a non-empty list from {', '.join(CONTROLLERS)}, got {ctrls!r}")
    gs = s.section("gains", {})
    gains = {}
    for c in list(gs.data):
        s.check(f"gains.{c}", c in CONTROLLERS, f"expected a controller name from "
                f"{', '.join(CONTROLLERS)}")
        gains[c] = gs.string(c)
    gs.done()
    seeds = s.raw("seeds", [0])
    s.check("seeds", isinstance(seeds, list) and bool(seeds) and all(
        isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in seeds),
        f"expected a non-empty list of integers >= 0, got {seeds!r}")

    gsec = s.section("grid", {})
    grid: dict[str, list] = {}
    for k in list(gsec.data):
        _field_name(gsec, k)
        vals = gsec.raw(k)
        gsec.check(k, isinstance(vals, list) and bool(vals),
                   f"expected a non-empty list of values, got {vals!r}")
        grid[k] = [_value(gsec, f"{k}[{i}]", k, v) for i, v in enumerate(vals)]
    fsec = s.section("fixed", {})
    fixed = {}
    for k in list(fsec.data):
        _field_name(fsec, k)
        fsec.check(k, k not in grid, "expected a field not also in grid")
        fixed[k] = _value(fsec, k, k, fsec.raw(k))

    rn, rseed, ranges = 0, 0, {}
    if s.has("random"):
        rs = s.section("random")
        rn = rs.number("n", integer=True, min=1)
        rseed = rs.number("seed", 0, integer=True, min=0)
        rr = rs.section("ranges")
        for k in list(rr.data):
            _field_name(rr, k)
            v = rr.raw(k)
            t = SCENARIO_FIELDS[k]
            if t in (float, int):
                rr.check(k, isinstance(v, list) and len(v) == 2 and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
                    and v[0] <= v[1], f"expected [lo, hi] with lo <= hi, got {v!r}")
            else:
                rr.check(k, isinstance(v, list) and bool(v), f"expected a list of choices, "
                         f"got {v!r}")
                for i, x in enumerate(v):
                    _value(rr, f"{k}[{i}]", k, x)
            ranges[k] = list(v)
        rr.done()
        rs.done()
    s.check("grid", bool(grid) or rn > 0, "expected a grid or random samples (both empty)")

    hm = s.section("heatmap", {})
    heat: dict[str, str | None] = {}
    for k in ("x", "y", "facet"):
        v = hm.raw(k, None)
        if v is not None:
            hm.check(k, v in grid, f"expected a field of grid ({', '.join(grid)}), got {v!r}")
        heat[k] = v
    hm.done()
    bound = s.number("diverge_bound", 50.0, positive=True)
    s.done()

    spec = SweepSpec(str(p), name, mission, t_end, sim, airframe, output, list(ctrls), gains,
                     list(seeds), grid, fixed, rn, rseed, ranges, heat, bound, source)
    # every point must make a valid Scenario in this world: fail now, naming the file and the
    # key, not later on a worker
    from offboard.airframe import load_airframe
    from sim.environment import load_environment

    env, af = load_environment(sim), load_airframe(airframe)
    for pt in spec.points():
        try:
            Scenario(**pt).environment(env, af)
        except ValueError as e:
            where, _, rule = str(e).partition(": ")
            if where not in SCENARIO_FIELDS:
                where, rule = next((k for k in pt if k in str(e)), "grid"), str(e)
            sec = "grid" if where in grid else ("fixed" if where in fixed else "random.ranges")
            raise ConfigError(f"{p}: {sec}.{where}: {rule}") from None
    return spec
