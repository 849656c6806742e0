"""Section 6.1: the discrete controller (26)-(27) at T = 0.004 s, step-response times.

The paper reports rise 0.628 s, peak 0.848 s and settling 1.5 s "with these values" and does
not say of which response. We fly unit position steps from hover (config/reproduce/
discrete.yaml: 1 m up in z, primary; 1 m north in x, through the attitude loop) offline with
offboard.simulate (plant sim/plant.py, RK4 at 1 kHz, controller at 250 Hz) and measure the
normalized response (p(t) - p(0)) / step. Two forms of the RLS-DI step are flown:
- "remedy": config/gains/paper_discrete.yaml as job 1 ships it (its documented remedy for the
  non-contracting literal step, see offboard/control/rls_di.py);
- "literal": config/gains/paper_discrete_literal.yaml (rls_di.form = literal, p_law =
  discrete), i.e. (27) exactly as printed, one DI step per period and P stepped with T/eps2
  (DESIGN.md: loop gain (T/eps2) P B_d >> 2, expected to diverge).
Beside them: the ideal second-order response of the translational error dynamics
s^2 + kz2 s + kz1 (exact states, instantaneous attitude), which is what (12) aims at.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard.repro.settings import DiscreteSettings
from offboard.repro.stepinfo import second_order, second_order_response, step_metrics
from offboard.types import Reference


@dataclass
class StepMission:
    """A mission (offboard.mission contract): hold the origin until t_step, then hold
    origin + `offset` (NED m): a position step of the reference with zero reference velocity
    and acceleration. (offboard.simulate starts the vehicle at rest on reference(0).)"""

    offset: np.ndarray
    duration: float
    start_altitude: float
    t_step: float = 0.0
    origin: np.ndarray | None = None
    yaw0: float = 0.0
    name: str = "step"
    frame: str = "relative"

    def with_origin(self, origin_ned, yaw0: float = 0.0) -> StepMission:
        return StepMission(np.asarray(self.offset, float), self.duration, self.start_altitude,
                           self.t_step, np.asarray(origin_ned, float).reshape(3), float(yaw0),
                           self.name, self.frame)

    def reference(self, t: float) -> Reference:
        o = np.zeros(3) if self.origin is None else self.origin
        return Reference(position=o + self.offset if t >= self.t_step else o.copy(),
                         yaw=self.yaw0)

    def segment_at(self, t: float) -> str:
        return "step" if t >= self.t_step else "hover"


FORMS = ("remedy", "literal", "literal_at_once")


def fly_step(settings: DiscreteSettings, axis: str, form: str) -> dict:
    """Fly one step; returns metrics and the normalized curve. form: "remedy" or "literal"
    (step after settings.t_step s of hover), or "literal_at_once" (the literal form with the
    step one period after the start, before P has decayed)."""
    import warnings

    from offboard.airframe import load_airframe
    from offboard.control import build_controller
    from offboard.simulate import simulate
    from sim.environment import load_environment

    af = load_airframe(settings.airframe)
    env = load_environment(settings.sim)
    gains = settings.gains if form == "remedy" else settings.literal_gains
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the literal form warns (one line) by design
        ctrl = build_controller("ehgo-rls-di", af, gains=gains, dt=settings.dt)
    offset = settings.steps[axis]
    ts = settings.dt if form == "literal_at_once" else settings.t_step
    mission = StepMission(offset, ts + settings.t_end, settings.hover_altitude, ts)
    res = simulate(ctrl, mission, af, env, t_end=ts + settings.t_end, dt=settings.dt,
                   physics_dt=settings.physics_dt, seed=0)
    a = res.arrays
    keep = np.asarray(a["t"], float) >= ts - 1e-9  # measured from the step instant
    t = np.asarray(a["t"], float)[keep]
    pos = np.column_stack([a["x"], a["y"], a["z"]]).astype(float)[keep]
    u = offset / np.linalg.norm(offset)
    y = ((pos - pos[0]) @ u) / np.linalg.norm(offset) if t.size else np.zeros(0)
    diverged = bool(getattr(res, "diverged", False) or not np.all(np.isfinite(y)) or (
        t.size and np.max(np.abs(y)) > 10.0))
    m = step_metrics(t - ts, y, settings.settling_band) if t.size and not diverged else \
        step_metrics(np.zeros(0), np.zeros(0))
    info = {"diverged": diverged, **m}
    if diverged:
        info["max_abs_response"] = float(np.nanmax(np.abs(y))) if y.size else None
        info["stopped_at_s"] = float(t[-1] - ts) if t.size else 0.0
        info["reason"] = getattr(res, "reason", "")
    return {"metrics": info, "t": t - ts, "y": y}


def run_discrete(settings: DiscreteSettings) -> tuple[dict, dict[str, tuple[np.ndarray,
                                                                          np.ndarray]]]:
    """All steps x both forms, plus the ideal second-order reference."""
    from offboard.control.gains import load_gains

    g = load_gains(settings.gains)
    axes: dict[str, dict] = {}
    curves: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for axis in settings.steps:
        idx = "xyz".index(axis) if axis in "xyz" else 2
        ideal = second_order(g.kx1[idx], g.kx2[idx], t_end=settings.t_end,
                             band=settings.settling_band)
        entry = {"step_m": [float(v) for v in settings.steps[axis]],
                 "ideal_second_order": {**ideal, "k1": g.kx1[idx], "k2": g.kx2[idx]}}
        for form in FORMS:
            r = fly_step(settings, axis, form)
            entry[form] = r["metrics"]
            if not r["metrics"]["diverged"]:
                curves[f"{axis} step, {form}"] = (r["t"], r["y"])
        axes[axis] = entry
        if axis == next(iter(settings.steps)):
            tt = np.linspace(0.0, settings.t_end, 1001)
            curves[f"ideal s^2+{g.kx2[idx]:g}s+{g.kx1[idx]:g}"] = (
                tt, second_order_response(g.kx1[idx], g.kx2[idx], tt))
    primary = next(iter(settings.steps))
    out = {
        "T_s": settings.dt,
        "gains": settings.gains,
        "airframe": settings.airframe,
        "measured_on": f"unit position step from hover, axis {primary} (primary); others beside",
        "rise_definition": "rise_0_100 = first time the response reaches the target "
                           "(matches the paper's 0.628 s); rise_10_90 also given",
        "settling_band": settings.settling_band,
        "t_step_s": settings.t_step,
        "paper": {"rise_s": settings.paper["rise_s"], "peak_s": settings.paper["peak_s"],
                  "settling_s": settings.paper["settling_s"]},
        "primary": primary,
        "steps": axes,
    }
    prim = axes[primary]["remedy"]
    pp = settings.paper
    out["primary_vs_paper_pct"] = {
        k: (100.0 * (prim[m] - pp[q]) / pp[q] if prim.get(m) is not None else None)
        for k, m, q in (("rise", "rise_0_100", "rise_s"), ("peak", "peak", "peak_s"),
                        ("settling", "settling", "settling_s"))}
    return out, curves


def _f(v, nd: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{nd}f}"


def _pct(ours, paper) -> str:
    if ours is None:
        return ""
    return f" ({100 * (ours - paper) / paper:+.0f}%)"


def responses(res: dict):
    """(name, cells) of every response in a run_discrete result, in the report's order (per
    axis: FORMS, then the ideal second order with its k2, k1). cells: rise 0-100, rise 10-90,
    peak (s), overshoot, settling (s) as printed, or one cell saying why it diverged. The
    report and docs' table (tools/doc_tables.py) both show these."""
    for axis, e in res["steps"].items():
        ideal = e["ideal_second_order"]
        names = {"remedy": f"{axis} step, remedy", "literal": f"{axis} step, literal (27)",
                 "literal_at_once": f"{axis} literal, at once",
                 "ideal_second_order": f"{axis} ideal s^2+{ideal['k2']:g}s+{ideal['k1']:g}"}
        for form in (*FORMS, "ideal_second_order"):
            m = e[form]
            if m.get("diverged"):
                yield names[form], (f"DIVERGED: {m.get('reason') or 'response blew up'} "
                                    f"({_f(m.get('stopped_at_s'), 3)} s after the step)",)
            else:
                yield names[form], (_f(m["rise_0_100"]), _f(m["rise_10_90"]), _f(m["peak"]),
                                    _f(m["overshoot_pct"], 1) + " %", _f(m["settling"]))


def format_discrete(res: dict) -> str:
    p = res["paper"]
    lines = [f"Section 6.1: discrete EHGO-RLS-DI, T = {res['T_s']} s, gains {res['gains']}, "
             f"airframe {res['airframe']}",
             f"measured on: {res['measured_on']}; settling band "
             f"{100 * res['settling_band']:g} %",
             f"remedy / literal: step after {res['t_step_s']:g} s of hover; literal at once: "
             f"step one period after the start (P0 = I not yet decayed)",
             "",
             f"{'response':<28}{'rise 0-100':>12}{'rise 10-90':>12}{'peak':>9}{'overshoot':>11}"
             f"{'settling':>10}",
             f"{'paper':<28}{_f(p['rise_s']):>12}{'':>12}{_f(p['peak_s']):>9}{'':>11}"
             f"{_f(p['settling_s']):>10}"]
    for label, cells in responses(res):
        if len(cells) == 1:  # diverged: why
            lines.append(f"{label:<28}  {cells[0]}")
        else:
            lines.append(f"{label:<28}" + "".join(f"{c:>{w}}" for c, w in
                                                  zip(cells, (12, 12, 9, 11, 10), strict=True)))
    prim = res["steps"][res["primary"]]["remedy"]
    if not prim.get("diverged"):
        lines.append("")
        lines.append("ours vs paper (primary, remedy): rise "
                     f"{_f(prim['rise_0_100'])}{_pct(prim['rise_0_100'], p['rise_s'])}, peak "
                     f"{_f(prim['peak'])}{_pct(prim['peak'], p['peak_s'])}, settling "
                     f"{_f(prim['settling'])}{_pct(prim['settling'], p['settling_s'])}")
    return "\n".join(lines)
