"""How long one controller update integrates: the true interval between measurements.

A real autopilot does not stream at the nominal 250 Hz: PX4 SITL sends ATTITUDE at ~200-220 Hz
with intervals from 4 to 12 ms (p99) and gaps of tens of ms, so a controller that steps its
observer and integrators by a fixed T runs its clock slow and its estimates wrong. Each
discrete controller therefore integrates over h = t_k - t_(k-1) of the measurement times
(vehicle time, s), limited to [0, limit] so a late sample cannot destabilise an explicit step
(the estimates then fall behind by the excess; the safety monitor handles real gaps).
"""

from __future__ import annotations

#: intervals within this of the nominal period are taken as exactly nominal, so a lockstep or
#: offline flight (t_k = k T in floating point) is bit-identical to a fixed-T one
SNAP = 1e-7  # s
#: longest step, in nominal periods, that the EHGO controllers and the PID cascade integrate
#: (PX4 SITL's ATTITUDE p99 interval is 12 ms = 3 x 4 ms)
MAX_STEP_PERIODS = 3.0


def sample_interval(t: float, t_last: float | None, nominal: float, limit: float) -> float:
    """Step h (s) for a measurement at vehicle time t (s) after one at t_last (None: the first
    update, h = nominal). Time going backwards or a repeated sample gives 0."""
    if t_last is None:
        return nominal
    h = float(t) - float(t_last)
    if abs(h - nominal) < SNAP:
        return nominal
    return min(max(h, 0.0), limit)
