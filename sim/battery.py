"""The bundled vehicle's battery, as PX4 SITL simulates and estimates one (pure logic: every call
gets `now`, sim time s).

PX4 main 02e73e3b6f48, read in src/modules/simulation/battery_simulator/BatterySimulator.cpp and
src/lib/battery/battery.cpp (our code, their semantics):
- armed, the charge falls linearly, all of it in SIM_BAT_DRAIN s, never below SIM_BAT_MIN_PCT %;
  disarmed it is full again at once (SITL's battery "never runs out");
- pack voltage = BAT1_N_CELLS x (BAT1_V_EMPTY + charge x (BAT1_V_CHARGED - BAT1_V_EMPTY)); no
  current sensor (PX4 reports -1 A);
- the estimate (`remaining`, what BATTERY_STATUS / SYS_STATUS report) is the cell voltage through
  a 1 s first-order filter, mapped back onto empty..charged, so it lags the charge by ~1 s;
- the warning: remaining < BAT_EMERGEN_THR emergency, < BAT_CRIT_THR critical, < BAT_LOW_THR low.
Measured on PX4 SITL (SIM_BAT_DRAIN 40, SIM_BAT_MIN_PCT 1): 16.2 V full (4 cells), BATTERY_STATUS
id 0, function ALL, type LIPO, temperature INT16_MAX, voltages[0] = the pack, the rest 65535,
current -100 cA, charge_state 1 OK / 2 LOW / 4 EMERGENCY as remaining fell through 15 / 5 %.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

FILTER_TAU = 1.0  # s, PX4 Battery's cell-voltage filter


class BatteryWarning(enum.IntEnum):
    """battery_status.warning (PX4) == MAV_BATTERY_CHARGE_STATE - 1."""

    NONE = 0
    LOW = 1
    CRITICAL = 2
    EMERGENCY = 3

    @property
    def charge_state(self) -> int:
        """MAV_BATTERY_CHARGE_STATE: 1 OK, 2 LOW, 3 CRITICAL, 4 EMERGENCY."""
        return int(self) + 1


@dataclass(frozen=True)
class BatteryReading:
    """What the vehicle reports: voltage V (pack), current A (-1: no sensor), remaining 0..1
    (PX4's estimate), cells, warning."""

    voltage: float
    current: float
    remaining: float
    cells: int
    warning: BatteryWarning


class SimBattery:
    """SITL battery + PX4's voltage-based estimate. param(name) reads the vehicle's parameters
    (SIM_BAT_DRAIN, SIM_BAT_MIN_PCT, BAT1_*, BAT_*_THR) live, so PARAM_SET works in flight."""

    def __init__(self, param: Callable[[str], float]) -> None:
        self.param = param
        self.charge = 1.0  # the simulated charge, 0..1
        self._cell_filtered: float | None = None
        self._last_t: float | None = None

    def update(self, now: float, armed: bool) -> BatteryReading:
        dt = 0.0 if self._last_t is None else max(now - self._last_t, 0.0)
        self._last_t = now
        if armed:
            drain = self.param("SIM_BAT_DRAIN")
            if drain > 0:
                self.charge -= dt / drain
        else:
            self.charge = 1.0
        self.charge = max(self.charge, self.param("SIM_BAT_MIN_PCT") / 100.0)
        v_empty, v_full = self.param("BAT1_V_EMPTY"), self.param("BAT1_V_CHARGED")
        cells = max(int(self.param("BAT1_N_CELLS")), 1)
        cell = v_empty + self.charge * (v_full - v_empty)
        if self._cell_filtered is None:
            self._cell_filtered = cell
        else:
            a = 1.0 - math.exp(-dt / FILTER_TAU)
            self._cell_filtered += a * (cell - self._cell_filtered)
        span = v_full - v_empty
        remaining = (min(max((self._cell_filtered - v_empty) / span, 0.0), 1.0)
                     if span > 0 else 1.0)
        return BatteryReading(cell * cells, -1.0, remaining, cells, self._level(remaining))

    def _level(self, remaining: float) -> BatteryWarning:
        if remaining < self.param("BAT_EMERGEN_THR"):
            return BatteryWarning.EMERGENCY
        if remaining < self.param("BAT_CRIT_THR"):
            return BatteryWarning.CRITICAL
        if remaining < self.param("BAT_LOW_THR"):
            return BatteryWarning.LOW
        return BatteryWarning.NONE
