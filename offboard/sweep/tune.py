"""The gains search of `offboard tune`: candidates for EHGO-RLS-DI over a sweep's robustness grid,
flown on Dask, scored, and the best written as a gains file.

    offboard tune [--spec tune] [--out runs/tune-<name>] [--workers N | --scheduler URL]

Spec (config/sweep/tune*.yaml):
  name        the gains file written: config/gains/<name>.yaml (`extends: base_gains`, only the
              tuned keys); refused if that file exists and was not written by offboard tune
              (the paper's sets are never overwritten)
  controller  ehgo-rls-di (or ehgo-fl)
  base_gains  the gains file the candidates start from (candidate 0 is it, unchanged)
  grid        a config/sweep file: its mission, t_end, world, seeds and grid points are the
              flights every candidate flies (its controllers are ignored)
  compare     controllers flown once on the same grid with their default gains, for the table
  search      {candidates: N, seed}: N random candidates (after candidate 0); each parameter
              is the base value times a factor drawn log-uniformly in [lo, hi]
  parameters  {gains-file key path: [lo, hi]}, e.g. translational.k1, rotational.k2, eps1,
              eps2, eps3, observer.translational, rls_di.P0, rate_lookahead (vectors are scaled
              as a whole); a candidate the gains loader refuses (e.g. eps3 >= eps2) is infeasible
Objective: the median total RMSe over the grid's flights; a candidate is feasible only if none
of its flights diverged or failed. The best feasible candidate is written with the search
recorded in its header (spec file, seed, objective, command), and candidates.csv in --out
lists every candidate with its factors and result. Flights go to --out/flights.csv exactly as
`offboard sweep` writes them, so a rerun resumes.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard.config import REPO_ROOT, ConfigError, Section, resolve

TUNE_MARK = "# written by offboard tune"


@dataclass
class TuneSpec:
    file: str
    name: str
    controller: str
    base_gains: str
    grid: str
    compare: list[str]
    candidates: int
    seed: int
    parameters: dict[str, tuple[float, float]]


def load_tune(path: str | Path = "tune") -> TuneSpec:
    from offboard.control import CONTROLLERS
    from offboard.control.factory import EHGO_CONTROLLERS
    from offboard.control.gains import GAINS_DIR
    from offboard.sweep.spec import SWEEP_DIR, load_sweep

    p = resolve(path, SWEEP_DIR)
    s = Section.from_file(p)
    name = s.string("name")
    s.check("name", name.replace("_", "").replace("-", "").isalnum(),
            f"expected a file name of letters, digits, _ and -, got {name!r}")
    ctrl = s.string("controller", "ehgo-rls-di", choices=EHGO_CONTROLLERS)
    base = s.string("base_gains", "paper_hw_ekf")
    try:
        base_data = _merged_gains(base)
    except ConfigError as e:
        raise s.error("base_gains", f"cannot load {base!r} ({e})") from None
    s.check("base_gains", resolve(base, GAINS_DIR).stem != name,
            "expected a base other than the file being written")
    grid = s.string("grid")
    try:
        load_sweep(grid)
    except ConfigError as e:
        raise s.error("grid", f"bad sweep file {grid!r}: {e}") from None
    comp = s.raw("compare", [])
    s.check("compare", isinstance(comp, list) and all(c in CONTROLLERS for c in comp),
            f"expected a list from {', '.join(CONTROLLERS)}, got {comp!r}")
    se = s.section("search")
    n = se.number("candidates", integer=True, min=1)
    seed = se.number("seed", 0, integer=True, min=0)
    se.done()
    ps = s.section("parameters")
    params = {}
    for k in list(ps.data):
        r = ps.raw(k)
        ps.check(k, isinstance(r, list) and len(r) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in r)
            and r[0] <= r[1], f"expected a factor range [lo, hi] with 0 < lo <= hi, got {r!r}")
        try:
            v = _get(base_data, k)
        except KeyError:
            raise ps.error(k, f"expected a key of gains file {base!r}") from None
        ps.check(k, _numeric(v), f"expected a numeric key (a number or list), got {v!r}")
        params[k] = (float(r[0]), float(r[1]))
    s.check("parameters", bool(params), "expected at least one parameter")
    s.done()
    return TuneSpec(str(p), name, ctrl, base, grid, list(comp), n, seed, params)


def _merged_gains(name: str) -> dict:
    from offboard.control.gains import GAINS_DIR, _load_merged, load_gains

    p = resolve(name, GAINS_DIR)
    load_gains(p)  # validate
    return _load_merged(p, ())


def _numeric(v) -> bool:
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, float)):
        return True
    return isinstance(v, list) and bool(v) and all(_numeric(x) for x in v)


def _get(d: dict, path: str):
    for part in path.split("."):
        if not isinstance(d, dict) or part not in d:
            raise KeyError(path)
        d = d[part]
    return d


def _set(d: dict, path: str, v) -> None:
    parts = path.split(".")
    for part in parts[:-1]:
        d = d.setdefault(part, {})
    d[parts[-1]] = v


def _scaled(v, f: float):
    if isinstance(v, list):
        return [_scaled(x, f) for x in v]
    return float(f"{float(v) * f:.6g}")  # 6 significant digits: a readable gains file


def candidates(spec: TuneSpec) -> list[dict[str, float]]:
    """Factor per parameter of every candidate; candidate 0 is the base (all 1)."""
    rng = np.random.default_rng(spec.seed)
    out = [{k: 1.0 for k in spec.parameters}]
    for _ in range(spec.candidates):
        out.append({k: round(float(math.exp(rng.uniform(math.log(lo), math.log(hi)))), 6)
                    for k, (lo, hi) in spec.parameters.items()})
    return out


def overrides(spec: TuneSpec, base: dict, factors: dict[str, float]) -> dict:
    """The gains keys of a candidate (nested, as in a gains file)."""
    o: dict = {}
    for k, f in factors.items():
        _set(o, k, _scaled(copy.deepcopy(_get(base, k)), f))
    return o


def plan(spec: TuneSpec):
    """(sweep spec of the grid, [(candidate index, factors, overrides, flights)], baseline
    flights)."""
    import dataclasses

    from offboard.sweep.spec import load_sweep

    grid = load_sweep(spec.grid)
    base = _merged_gains(spec.base_gains)
    g1 = dataclasses.replace(grid, controllers=[spec.controller],
                             gains={spec.controller: spec.base_gains})
    cands = []
    for i, fac in enumerate(candidates(spec)):
        ov = {} if i == 0 else overrides(spec, base, fac)
        fl = [dataclasses.replace(f, gains_overrides=ov) for f in g1.flights()]
        cands.append((i, fac, ov, fl))
    comp = []
    if spec.compare:
        gc = dataclasses.replace(grid, controllers=list(spec.compare),
                                 gains={c: v for c, v in grid.gains.items() if c in spec.compare})
        comp = gc.flights()
    return grid, cands, comp


def score(rows_by_key: dict[str, dict], flights) -> dict:
    """Objective of one set of flights: median total RMSe, diverged / failed counts."""
    rs = [rows_by_key[f.key] for f in flights if f.key in rows_by_key]
    div = sum(1 for r in rs if r["diverged"])
    err = sum(1 for r in rs if r["error"])
    tot = np.array([r["rmse_total"] for r in rs if not r["diverged"] and not r["error"]])
    tot = tot[np.isfinite(tot)]
    return {"flown": len(rs), "of": len(flights), "diverged": div, "errors": err,
            "median_rmse": float(np.median(tot)) if tot.size else None,
            "max_rmse": float(tot.max()) if tot.size else None,
            "feasible": len(rs) == len(flights) and div == 0 and err == 0 and tot.size > 0}


def target(spec: TuneSpec, gains_dir: Path | None = None) -> Path:
    """Where the tuned gains go; refuses a file that offboard tune did not write."""
    from offboard.control.gains import GAINS_DIR

    path = (gains_dir or GAINS_DIR) / f"{spec.name}.yaml"
    if path.exists() and TUNE_MARK not in path.read_text():
        raise ConfigError(f"{spec.file}: name: {path} exists and was not written by offboard "
                          "tune (never overwritten); expected a new name")
    return path


def write_gains(spec: TuneSpec, best: dict, base_score: dict, command: str,
                gains_dir: Path | None = None) -> Path:
    """<gains_dir>/<name>.yaml: extends the base, the tuned keys, the search in its header."""
    import yaml

    from offboard.control.gains import load_gains

    path = target(spec, gains_dir)
    rel = Path(spec.file).resolve()
    rel = rel.relative_to(REPO_ROOT) if rel.is_relative_to(REPO_ROOT) else rel
    head = [TUNE_MARK + f" on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
            f"# Rerun: {command}",
            f"# Search: {rel}, {spec.candidates} random candidates, seed {spec.seed}, "
            f"factors log-uniform on {spec.base_gains}'s values;",
            f"# grid {spec.grid}: objective median total RMSe {best['median_rmse']:.4f} "
            f"(max {best['max_rmse']:.4f}, no divergence) against "
            + (f"{base_score['median_rmse']:.4f}" if base_score["median_rmse"] is not None
               else "-") + f" for {spec.base_gains} "
            f"({base_score['diverged']} diverged); candidate {best['index']}, factors "
            + ", ".join(f"{k} x{v:g}" for k, v in best["factors"].items()) + "."]
    data = {"extends": spec.base_gains, "name": spec.name,
            "source": f"offboard tune {rel} (candidate {best['index']}); not from the paper",
            **best["overrides"]}
    path.write_text("\n".join(head) + "\n" + yaml.safe_dump(data, sort_keys=False))
    load_gains(path)  # what was written loads
    return path


# ---------------------------------------------------------------------- CLI
