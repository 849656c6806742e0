"""The body-rate lookahead t_r (s, per axis) of the rates output, from the autopilot's rate loop.

omega_sp = omega + t_r I^-1 tau (offboard.model.rate_setpoint) makes a PX4-style rate loop
produce the torque tau when t_r matches its gains (rate_lookahead_from_params). That static
inversion cannot undo the rate loop's lags: the motors (airframe motor_time_constant) and, on
yaw, PX4's low-pass on the yaw torque (MC_YAW_TQ_CUTOFF, 2 Hz by default: 80 ms). Through them
a fast attitude law can lose all its margin: the paper's yaw gains (k_psi1 = 61.7, k_psi2 = 22.2)
behind the 2 Hz filter and 30 ms motors have -2.3 dB of gain margin at 20 ms of latency, and
with the full t_r the bundled vehicle flew a 2 Hz yaw limit cycle as soon as a link added
20 ms. fit_lookahead keeps the full t_r where the loop has margin and shortens it (scales that
axis's loop gain) where it has not, so the loop keeps `min_margin_db` at `latency`; the EHGO books
the torque it then under-asks as disturbance, as it does for the rate integrator.

The loop per axis, after the feedback linearisation: L(s) = g (k2 s + k1) e^(-s T) /
(s^2 prod(1 + tau_i s)), with k1, k2 the attitude law's (10) gains (1/s^2, 1/s), g the ratio of
the t_r used to the full one, T the latency and tau_i the lags. Its phase does not depend on g,
so the g that gives a gain margin M is closed form once the phase crossover is found. T is the
gains file's rate_lookahead_fit latency (20 ms by default): a calibration, not a sum of delays.
It covers the cycle, the hold, telemetry age, the autopilot's own sample and a link of 20 ms
each way (the bundled vehicle's 2 Hz yaw limit cycle appeared with such a link and the full
t_r; roll and pitch, with 6.7 dB at 20 ms, fly it well). Adding the link's measured round trip
(40 ms there) to T predicts -1.8 dB on roll and pitch; the t_r shortened to keep 6 dB then
tracked 5x worse than the full one, so the model is too pessimistic for that (the EHGO's
disturbance estimate is not in it) and the app only reports the round trip its link probes
measure (offboard.app.link.probe).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from offboard.airframe import Airframe

#: the autopilot parameters fit_lookahead reads (PX4 names); MC_YAW_TQ_CUTOFF may be missing
RATE_PARAMS = tuple(f"MC_{ax}RATE_{k}" for ax in ("ROLL", "PITCH", "YAW") for k in "PDK")
YAW_CUTOFF_PARAM = "MC_YAW_TQ_CUTOFF"


def rate_lookahead_from_params(params: dict[str, float], airframe: Airframe
                               ) -> tuple[float, float, float]:
    """t_r (s) per axis of omega_sp = omega + t_r I^-1 tau for an autopilot whose rate loop is
    PX4's: u = K (P (omega_sp - omega) + I_int - D omega') and torque = S u, S from
    offboard.allocation.px4_torque_scale. With omega' = tau / I the commanded torque is produced
    when K P S t_r / I = 1 + K D S / I, i.e. t_r = (I + K D S) / (K P S). The rate integrator
    is left out (it closes slowly; the EHGO books what it adds as disturbance)."""
    from offboard.allocation import px4_torque_scale

    S = px4_torque_scale(airframe)
    out = []
    for i, ax in enumerate(("ROLL", "PITCH", "YAW")):
        P, D, K = (float(params[f"MC_{ax}RATE_{k}"]) for k in "PDK")
        if not (P > 0 and K > 0 and D >= 0):
            raise ValueError(f"MC_{ax}RATE_P/D/K: expected P > 0, K > 0, D >= 0, got "
                             f"{P}, {D}, {K}")
        inertia = float(airframe.inertia[i])
        out.append((inertia + K * D * S[i]) / (K * P * S[i]))
    return out[0], out[1], out[2]


def gain_margin_db(k1: float, k2: float, lags: Sequence[float], latency: float) -> float:
    """Gain margin (dB) of L(s) = (k2 s + k1) e^(-s T) / (s^2 prod(1 + tau s)) (module
    docstring), k1 1/s^2, k2 1/s, lags tau s, latency T s. inf when the phase never comes back
    to -180 deg (no lag, no latency). ValueError when it never rises above -180 deg: then no
    gain is stable and the attitude gains must be slower than the lags."""
    lags = [t for t in lags if t > 0]

    def phase(w: np.ndarray) -> np.ndarray:  # rad above -180 deg
        return np.arctan(k2 * w / k1) - sum(np.arctan(t * w) for t in lags) - w * latency

    if not lags and latency <= 0:
        return math.inf
    w = np.logspace(-3, 4, 4000) * (k1 / k2)
    ph = phase(w)
    above = np.nonzero(ph > 0)[0]
    if above.size == 0:
        raise ValueError(f"the loop (k1 {k1:.4g}, k2 {k2:.4g}) has no phase above -180 deg "
                         f"through lags {lags} s and latency {latency} s")
    down = np.nonzero((ph[:-1] > 0) & (ph[1:] <= 0))[0]
    if down.size == 0:
        return math.inf
    lo, hi = float(w[down[0]]), float(w[down[0] + 1])
    for _ in range(60):  # bisect the crossover
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if phase(np.array([mid]))[0] > 0 else (lo, mid)
    wc = 0.5 * (lo + hi)
    mag = math.hypot(k1, k2 * wc) / wc ** 2 / math.prod(math.hypot(1.0, t * wc) for t in lags)
    return -20.0 * math.log10(mag)


@dataclass(frozen=True)
class LookaheadFit:
    """full: t_r (s) per axis from the rate loop's gains; margin_db: each axis's gain margin
    with it; scale: the factor (<= 1) applied to keep min_margin_db; t_r: the result (s);
    lags: per axis, the lags (s) the margin was computed through."""

    full: tuple[float, float, float]
    margin_db: tuple[float, float, float]
    scale: tuple[float, float, float]
    t_r: tuple[float, float, float]
    lags: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]
    latency: float
    min_margin_db: float

    def describe(self) -> str:
        """One line for events.txt."""
        f3 = lambda v: "(" + ", ".join(f"{x:.3g}" for x in v) + ")"  # noqa: E731
        scaled = [ax for ax, s in zip(("roll", "pitch", "yaw"), self.scale, strict=True) if s < 1.0]
        tail = (f"; {', '.join(scaled)} shortened to keep {self.min_margin_db:g} dB"
                if scaled else f"; all >= {self.min_margin_db:g} dB, kept")
        return (f"{f3(self.full)} s from MC_*RATE_P/D/K; gain margin {f3(self.margin_db)} dB "
                f"through lags roll/pitch {f3(self.lags[0])} s, yaw {f3(self.lags[2])} s and "
                f"{self.latency:g} s latency{tail}: t_r {f3(self.t_r)} s")


def fit_lookahead(params: dict[str, float], airframe: Airframe,
                  gains: Sequence[tuple[float, float]], latency: float,
                  min_margin_db: float) -> LookaheadFit:
    """t_r per axis (module docstring): the rate loop's full t_r, shortened on an axis whose
    loop with the attitude gains `gains` ((k1 1/s^2, k2 1/s) for roll, pitch, yaw) has less than
    min_margin_db dB of gain margin at latency s. params: the autopilot's RATE_PARAMS and,
    if it has one, MC_YAW_TQ_CUTOFF (Hz, <= 0 off)."""
    full = rate_lookahead_from_params(params, airframe)
    cutoff = float(params.get(YAW_CUTOFF_PARAM, 0.0) or 0.0)
    motor = float(airframe.motor_time_constant)
    yaw_filter = 1.0 / (2.0 * math.pi * cutoff) if cutoff > 0 else 0.0
    lags = tuple(tuple(t for t in lag if t > 0) for lag in
                 ((motor,), (motor,), (motor, yaw_filter)))
    margins, scales = [], []
    for i in range(3):
        k1, k2 = gains[i]
        m = gain_margin_db(k1, k2, lags[i], latency)
        margins.append(m)
        scales.append(min(1.0, 10.0 ** ((m - min_margin_db) / 20.0)))
    t_r = tuple(f * s for f, s in zip(full, scales, strict=True))
    return LookaheadFit(full, tuple(margins), tuple(scales), t_r, lags,  # type: ignore[arg-type]
                        latency, min_margin_db)
