"""Step-response times of a sampled response normalized to go from 0 to 1.

Definitions (the paper gives none; both rise-time conventions are reported):
- rise_0_100: first time the response reaches 1 (underdamped textbook rise time,
  (pi - acos zeta) / omega_d for a second-order system), linear interpolation between samples;
- rise_10_90, peak (time of the maximum, only if it overshoots 1), overshoot %, settling
  (|y - 1| stays <= band after it, 2 % by default; None if still outside at the end): as
  offboard.metrics.step_response defines them.
"""

from __future__ import annotations

import math

import numpy as np


def _cross(t: np.ndarray, y: np.ndarray, level: float) -> float | None:
    idx = np.nonzero(y >= level)[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    return float(t[i - 1] + (level - y0) / (y1 - y0) * (t[i] - t[i - 1]))


def step_metrics(t, y, band: float = 0.02) -> dict[str, float | None]:
    """Rise (0-100 % and 10-90 %), peak time, overshoot % and settling time (s) of a
    response y(t) normalized so that its start is 0 and its target is 1. The 10-90 % rise,
    peak and settling times are offboard.metrics.step_response (one definition in the
    project); only the 0-100 % rise time is added here. Times never reached are None."""
    from offboard.metrics import step_response

    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    none = {"rise_0_100": None, "rise_10_90": None, "peak": None, "overshoot_pct": None,
            "settling": None}
    if t.size < 2 or not np.all(np.isfinite(y)):
        return none
    m = step_response(t, y, y0=0.0, y_final=1.0, t_step=float(t[0]), band=band)

    def opt(v: float) -> float | None:
        return None if not math.isfinite(v) else float(v)

    over = m.overshoot > 0
    return {"rise_0_100": _cross(t, y, 1.0), "rise_10_90": opt(m.rise_time),
            "peak": opt(m.peak_time) if over else None, "overshoot_pct": float(m.overshoot),
            "settling": opt(m.settling_time)}


def second_order_response(k1: float, k2: float, t) -> np.ndarray:
    """Unit-step response of s^2 + k2 s + k1 (exact), at times t (s)."""
    t = np.asarray(t, dtype=float)
    wn = math.sqrt(k1)
    z = k2 / (2 * wn)
    if z < 1:
        wd = wn * math.sqrt(1 - z * z)
        return 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z)
                                          * np.sin(wd * t))
    s1 = -wn * (z - math.sqrt(z * z - 1))
    s2 = -wn * (z + math.sqrt(z * z - 1))
    if abs(s1 - s2) < 1e-12:  # critically damped
        return 1 - np.exp(s1 * t) * (1 - s1 * t)
    return 1 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)


def second_order(k1: float, k2: float, t_end: float = 5.0, dt: float = 1e-4,
                 band: float = 0.02) -> dict[str, float | None]:
    """The same metrics for the ideal closed loop e'' + k2 e' + k1 e = 0 (the translational
    error dynamics of (12) with exact states): unit step of s^2 + k2 s + k1, exact solution."""
    t = np.arange(0.0, t_end + dt / 2, dt)
    out = step_metrics(t, second_order_response(k1, k2, t), band)
    out["zeta"] = k2 / (2 * math.sqrt(k1))
    out["omega_n"] = math.sqrt(k1)
    return out
