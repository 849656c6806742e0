"""Performance metrics exactly as the paper defines them.

RMSe (Section 5, Table 1; Section 6.4, Table 2):
    RMSe = rms(x1 - xr) + rms(y1 - yr) + rms(z1 - zr) + rms(psi_r - psi1)
with rms(e) = sqrt(mean(e^2)) over the samples in an explicit time window [t0, t1] (both ends
included; None = from the first / to the last sample). The yaw error is wrapped to [-pi, pi]
so a heading of +179 deg against -179 deg counts as 2 deg. The paper says only "over the
experiment time duration": every caller states its window (reproduce, report, fly print it).

Step response (Section 6.1: rise 0.628 s, peak 0.848 s, settling 1.5 s): rise time 10 % -> 90 %
of the step, peak time of the largest excursion beyond the start, 2 % settling time (the last
time the response is outside +-2 % of the step size around the final value), all measured from
the step instant.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from offboard.rotation import wrap_angles

AXES = ("x", "y", "z", "psi")


def _arrays(data) -> dict[str, np.ndarray]:
    if isinstance(data, (str, Path)):
        from offboard.log import read_log

        return read_log(data)
    if hasattr(data, "arrays"):
        return data.arrays
    return data


def window_mask(t: np.ndarray, t0: float | None = None, t1: float | None = None) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    m = np.isfinite(t)
    if t0 is not None:
        m &= t >= t0 - 1e-9
    if t1 is not None:
        m &= t <= t1 + 1e-9
    return m


def errors(data, t0: float | None = None, t1: float | None = None) -> dict[str, np.ndarray]:
    """Tracking errors per axis in the window: x1 - xr, y1 - yr, z1 - zr, wrap(psi_r - psi1)."""
    d = _arrays(data)
    m = window_mask(d["t"], t0, t1)
    return {
        "x": np.asarray(d["x"], float)[m] - np.asarray(d["xr"], float)[m],
        "y": np.asarray(d["y"], float)[m] - np.asarray(d["yr"], float)[m],
        "z": np.asarray(d["z"], float)[m] - np.asarray(d["zr"], float)[m],
        "psi": wrap_angles(np.asarray(d["psir"], float)[m] - np.asarray(d["psi"], float)[m]),
    }


def rms(e) -> float:
    e = np.asarray(e, dtype=float)
    return float(np.sqrt(np.mean(e * e))) if e.size else float("nan")


def rmse(data, t0: float | None = None, t1: float | None = None) -> dict[str, float]:
    """The paper's RMSe per axis and their sum: {"x", "y", "z", "psi", "total"}.

    data: a dict of arrays with t, x, y, z, xr, yr, zr, psi, psir (a read_log() result, a
    SimResult.arrays), an object with .arrays, or a log path. Window [t0, t1] s, inclusive.
    An empty window gives NaN everywhere.
    """
    e = errors(data, t0, t1)
    out = {k: rms(e[k]) for k in AXES}
    out["total"] = float(sum(out[k] for k in AXES))
    return out


def improvement(ours: float, baseline: float) -> float:
    """Percent by which `ours` is lower than `baseline` (the paper's 15.78 %, 38.1 %, ...)."""
    return 100.0 * (baseline - ours) / baseline


@dataclass(frozen=True)
class StepMetrics:
    """Times in s from the step instant; overshoot in % of the step size."""

    rise_time: float
    peak_time: float
    settling_time: float
    overshoot: float
    final_value: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def step_response(t, y, y0: float | None = None, y_final: float | None = None,
                  t_step: float = 0.0, band: float = 0.02) -> StepMetrics:
    """Rise (10-90 %), peak and 2 % settling times of a step from y0 to y_final.

    t, y: samples (s, any unit). y0: start value (default: y at t_step). y_final: target
    (default: the mean of the last 5 % of samples). band: settling band as a fraction of the
    step size. Peak time is the time of the maximum (overshoot 0 if it never passes y_final).
    Times never reached are NaN (settling: NaN if still outside the band at the end).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    m = t >= t_step - 1e-12
    t, y = t[m] - t_step, y[m]
    if t.size < 2:
        raise ValueError("step_response needs at least two samples after the step")
    if y0 is None:
        y0 = float(y[0])
    if y_final is None:
        y_final = float(np.mean(y[-max(1, len(y) // 20):]))
    step = y_final - y0
    if step == 0:
        raise ValueError("step size is zero")
    s = (y - y0) / step  # normalised: 0 -> 1

    def first_cross(level: float) -> float:
        idx = np.nonzero(s >= level)[0]
        if idx.size == 0:
            return float("nan")
        i = int(idx[0])
        if i == 0:
            return float(t[0])
        # linear interpolation between the samples around the crossing
        a = (level - s[i - 1]) / (s[i] - s[i - 1])
        return float(t[i - 1] + a * (t[i] - t[i - 1]))

    rise = first_cross(0.9) - first_cross(0.1)
    ip = int(np.argmax(s))
    peak_time = float(t[ip])  # time of the maximum, as MATLAB stepinfo
    overshoot = max(0.0, float(s[ip] - 1.0) * 100.0)
    outside = np.nonzero(np.abs(s - 1.0) > band)[0]
    if outside.size == 0:
        settling = float(t[0])
    elif outside[-1] == len(s) - 1:
        settling = float("nan")
    else:
        settling = float(t[outside[-1] + 1])
    return StepMetrics(rise, peak_time, settling, overshoot, float(y_final))
