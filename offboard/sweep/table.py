"""Sweep results: typed rows of flights.csv, summary.json and the divergence table.

summary.json, per controller: flights (in this spec), done, ok (flown to the end), diverged,
errors, median / p90 / max of the total RMSe over the flights flown to the end, the median
per axis, and first_divergence: the diverged flight closest to nominal, ordered by the grid's
fields in the file's order (for each field the distance from its nominal value: |v - default|
for numbers, the position in the grid list for text and booleans; random-sample fields after
the grid's), with its reason.
A diverged flight's RMSe is NaN (simulate() does not report the part it flew).
"""

from __future__ import annotations

import math

import numpy as np

from offboard.sweep.runner import AXES
from offboard.sweep.spec import SCENARIO_DEFAULTS, SCENARIO_FIELDS, SweepSpec

_NUM = {"t_end", "diverge_bound", "sim_s", "wall_s", "rmse_true_total",
        *(f"rmse_{a}" for a in AXES)}


def typed(row: dict) -> dict:
    """A flights.csv row (strings) with numbers, booleans and None restored."""
    out = dict(row)
    for k, v in row.items():
        if k in _NUM or SCENARIO_FIELDS.get(k) is float:
            out[k] = float(v) if v not in ("", None) else (None if k == "t_end" else math.nan)
        elif k in ("seed",) or SCENARIO_FIELDS.get(k) is int:
            out[k] = int(float(v)) if v not in ("", None) else 0
        elif k == "diverged" or SCENARIO_FIELDS.get(k) is bool:
            out[k] = v in (True, "True", "true", "1")
    for k in SCENARIO_FIELDS:  # "" for a None field (wind None: the environment's)
        if SCENARIO_DEFAULTS[k] is None and (out.get(k) == "" or (
                isinstance(out.get(k), float) and math.isnan(out[k]))):
            out[k] = None
    return out


def spec_rows(rows: list[dict], spec: SweepSpec) -> list[dict]:
    """The typed rows of this spec's flights (a table may hold other specs' flights too)."""
    keys = {f.key for f in spec.flights()}
    return [typed(r) for r in rows if r["key"] in keys]


def _fields(spec: SweepSpec) -> dict[str, list]:
    """The swept fields with their values (grid lists, then random ranges / choices)."""
    return {**spec.grid, **{k: v for k, v in spec.random_ranges.items() if k not in spec.grid}}


def _distance(spec: SweepSpec, row: dict) -> tuple:
    d = []
    for k, vals in _fields(spec).items():
        v = row.get(k)
        if SCENARIO_FIELDS[k] in (float, int):
            nominal = SCENARIO_DEFAULTS[k]
            nominal = 0.0 if nominal is None else float(nominal)
            d.append(abs(float(v) - nominal) if v is not None else 0.0)
        else:
            d.append(vals.index(v) if v in vals else len(vals))
    return (*d, row.get("seed", 0))


def grid_point(spec: SweepSpec, row: dict) -> dict:
    """The row's values of the swept fields (and the seed)."""
    return {**{k: row.get(k) for k in _fields(spec)}, "seed": row.get("seed")}


def summarize(rows: list[dict], spec: SweepSpec, extra: dict | None = None) -> dict:
    """summary.json (module docstring). rows: typed rows of this spec."""
    n_per = len(spec.flights()) // max(1, len(spec.controllers))
    out: dict = {"spec": spec.file, "name": spec.name, "mission": spec.mission,
                 "t_end": spec.t_end, "sim": spec.sim, "flights": len(spec.flights()),
                 "done": len(rows), "controllers": {}}
    for c in spec.controllers:
        rs = [r for r in rows if r["controller"] == c]
        ok = [r for r in rs if not r["diverged"] and not r["error"]]
        div = sorted((r for r in rs if r["diverged"]), key=lambda r: _distance(spec, r))
        tot = np.array([r["rmse_total"] for r in ok], dtype=float)
        tot = tot[np.isfinite(tot)]
        d = {"flights": n_per, "done": len(rs), "ok": len(ok), "diverged": len(div),
             "errors": sum(1 for r in rs if r["error"]),
             "median_rmse": float(np.median(tot)) if tot.size else None,
             "p90_rmse": float(np.percentile(tot, 90)) if tot.size else None,
             "max_rmse": float(tot.max()) if tot.size else None,
             "median_rmse_axis": {a: _median([r[f"rmse_{a}"] for r in ok]) for a in AXES[:4]},
             "first_divergence": ({**grid_point(spec, div[0]), "reason": div[0]["reason"]}
                                  if div else None)}
        out["controllers"][c] = d
    walls = [r["wall_s"] for r in rows if not r["error"]]
    sims = [r["sim_s"] for r in rows if not r["error"]]
    out["flight_wall_s_mean"] = float(np.mean(walls)) if walls else None
    out["sim_s_per_wall_s"] = float(sum(sims) / sum(walls)) if walls and sum(walls) else None
    if extra:
        out.update(extra)
    return out


def _median(v) -> float | None:
    a = np.array(v, dtype=float)
    a = a[np.isfinite(a)]
    return float(np.median(a)) if a.size else None


def divergence_rows(summary: dict) -> list[list[str]]:
    """[controller, diverged / done, median, p90, max, first divergence point, reason]."""
    out = []
    for c, d in summary["controllers"].items():
        fd = d["first_divergence"]
        point = "none" if fd is None else ", ".join(
            f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
            for k, v in fd.items() if k != "reason")
        out.append([c, f"{d['diverged']} / {d['done']}", _fmt(d["median_rmse"]),
                    _fmt(d["p90_rmse"]), _fmt(d["max_rmse"]), point,
                    "" if fd is None else fd["reason"]])
    return out


DIVERGENCE_HEADER = ["controller", "diverged / flown", "median RMSe", "p90", "max",
                     "first divergence (closest to nominal)", "why"]


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}" if abs(v) < 100 else f"{v:.0f}"
    return str(v)


def markdown(summary: dict) -> str:
    """The divergence table as Markdown (for docs/sweeps.md)."""
    lines = ["| " + " | ".join(DIVERGENCE_HEADER) + " |",
             "|" + "---|" * len(DIVERGENCE_HEADER)]
    lines += ["| " + " | ".join(r) + " |" for r in divergence_rows(summary)]
    return "\n".join(lines) + "\n"
