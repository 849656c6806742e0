"""Step-response times of a sampled response normalized to go from 0 to 1.

Definitions (the paper gives none; both rise-time conventions are reported):
- rise_0_100: first time the response reaches 1 (underdamped textbook rise time,
  (pi - acos zeta) / omega_d for a second-order system), linear interpolation between samples;
- rise_10_90: time from first reaching 0.1 to first reaching 0.9;
- peak: time of the maximum (only if it overshoots 1), overshoot in %;
- settling: first time after which |y - 1| stays <= band (2 % by default); None if the
  response is still outside the band at the end of the record.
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
    response y(t) normalized so that its start is 0 and its target is 1."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 2 or not np.all(np.isfinite(y)):
        return {"rise_0_100": None, "rise_10_90": None, "peak": None, "overshoot_pct": None,
                "settling": None}
    r100 = _cross(t, y, 1.0)
    r10, r90 = _cross(t, y, 0.1), _cross(t, y, 0.9)
    k = int(np.argmax(y))
    peak = float(t[k]) if y[k] > 1.0 else None
    over = float(100.0 * (y[k] - 1.0)) if y[k] > 1.0 else 0.0
    outside = np.nonzero(np.abs(y - 1.0) > band)[0]
    if outside.size == 0:
        settle = float(t[0])
    elif outside[-1] == t.size - 1:
        settle = None
    else:
        j = int(outside[-1])
        # interpolate the last exit from the band
        lvl = 1.0 + band if y[j] > 1.0 else 1.0 - band
        y0, y1 = y[j], y[j + 1]
        frac = (lvl - y0) / (y1 - y0) if y1 != y0 else 1.0
        settle = float(t[j] + frac * (t[j + 1] - t[j]))
    return {"rise_0_100": r100,
            "rise_10_90": (r90 - r10) if r10 is not None and r90 is not None else None,
            "peak": peak, "overshoot_pct": over, "settling": settle}


def second_order(k1: float, k2: float, t_end: float = 5.0, dt: float = 1e-4,
                 band: float = 0.02) -> dict[str, float | None]:
    """The same metrics for the ideal closed loop e'' + k2 e' + k1 e = 0 (the translational
    error dynamics of (12) with exact states): unit step of s^2 + k2 s + k1, exact solution."""
    wn = math.sqrt(k1)
    z = k2 / (2 * wn)
    t = np.arange(0.0, t_end + dt / 2, dt)
    if z < 1:
        wd = wn * math.sqrt(1 - z * z)
        y = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z)
                                       * np.sin(wd * t))
    else:  # critically/over-damped: numerical via the two real poles
        s1 = -wn * (z - math.sqrt(z * z - 1))
        s2 = -wn * (z + math.sqrt(z * z - 1))
        if abs(s1 - s2) < 1e-12:
            y = 1 - np.exp(s1 * t) * (1 - s1 * t)
        else:
            y = 1 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)
    out = step_metrics(t, y, band)
    out["zeta"] = z
    out["omega_n"] = wn
    return out
