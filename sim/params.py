"""The vehicle's PX4-named parameter set and its MAVLink wire encoding.

Defaults come from config/sim/px4_params.yaml (owned by the autopilot job) when it exists, else
from the built-in table below (same names, PX4 v1.14 defaults). The airframe's hover thrust
always seeds MPC_THR_HOVER. The store is the one source of truth at run time: the vehicle hands
`store.values` (a live dict) to the autopilot, and PARAM_SET writes into it.

Wire encoding: PX4 advertises MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE, so INT32 values
travel as their 4 bytes reinterpreted as the float `param_value` (MAVSDK decodes them that way
for a PX4 autopilot); REAL32 values travel as floats.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from offboard.config import CONFIG_DIR, ConfigError, Section, load_yaml

PARAMS_FILE = CONFIG_DIR / "sim" / "px4_params.yaml"

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


@dataclass
class ParamSpec:
    """One parameter: PX4 name (<= 16 chars), kind 'int' | 'float', default, range, help."""

    name: str
    kind: str
    default: float
    min: float = -math.inf
    max: float = math.inf
    description: str = ""

    @property
    def mav_type(self) -> int:
        return MAV_PARAM_TYPE_INT32 if self.kind == "int" else MAV_PARAM_TYPE_REAL32


# Built-in fallback (PX4 v1.14 names and defaults; MPC_THR_HOVER is replaced by the airframe's).
BUILTIN: list[ParamSpec] = [
    ParamSpec("COM_OF_LOSS_T", "float", 1.0, 0.0, 60.0, "offboard loss timeout, s"),
    ParamSpec("COM_OBL_RC_ACT", "int", 0, 0, 7,
              "offboard loss action: 0 position, 1 altitude, 2 manual, 3 RTL, 4 land, 5 hold, "
              "6 terminate, 7 disarm"),
    ParamSpec("COM_DISARM_LAND", "float", 2.0, -1.0, 20.0, "auto-disarm after landing, s"),
    ParamSpec("MIS_TAKEOFF_ALT", "float", 2.5, 0.0, 100.0, "takeoff altitude above home, m"),
    ParamSpec("MPC_THR_HOVER", "float", 0.5, 0.1, 0.8, "hover thrust, normalized"),
    ParamSpec("MPC_LAND_SPEED", "float", 0.7, 0.6, 3.0, "landing descent speed, m/s"),
    ParamSpec("MPC_TKO_SPEED", "float", 1.5, 1.0, 5.0, "takeoff climb speed, m/s"),
    ParamSpec("MAV_SYS_ID", "int", 1, 1, 250, "MAVLink system id"),
    ParamSpec("MAV_COMP_ID", "int", 1, 1, 250, "MAVLink component id"),
]


class ParamError(ValueError):
    """PARAM_SET refused: unknown name, wrong type or out of range."""


class ParamStore:
    """Ordered parameters with live values (`values`: name -> float, shared with the autopilot)."""

    def __init__(self, specs: list[ParamSpec]) -> None:
        self.specs: dict[str, ParamSpec] = {s.name: s for s in specs}
        self.names: list[str] = [s.name for s in specs]
        self.values: dict[str, float] = {s.name: float(s.default) for s in specs}

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def get(self, name: str) -> float:
        if name not in self.values:
            raise ParamError(f"{name}: unknown parameter")
        return self.values[name]

    def set(self, name: str, value: float) -> float:
        """Validate and store; returns the stored value (ints are rounded)."""
        spec = self.specs.get(name)
        if spec is None:
            raise ParamError(f"{name}: unknown parameter")
        v = float(value)
        if not math.isfinite(v):
            raise ParamError(f"{name}: not a finite number")
        if spec.kind == "int":
            v = float(round(v))
        if not spec.min <= v <= spec.max:
            raise ParamError(f"{name}: {v:g} outside [{spec.min:g}, {spec.max:g}]")
        self.values[name] = v
        return v

    # --- wire encoding -------------------------------------------------------------------
    def encode(self, name: str) -> float:
        """The float that goes into PARAM_VALUE.param_value (bytewise for INT32)."""
        spec = self.specs[name]
        v = self.values[name]
        if spec.kind == "int":
            return struct.unpack("<f", struct.pack("<i", int(v)))[0]
        return v

    def decode(self, name: str, wire: float, mav_type: int) -> float:
        """Value a PARAM_SET means: bytewise INT32 if it says INT32 (or the param is int and
        the client sent a float type, e.g. a plain cast from a simple client)."""
        spec = self.specs.get(name)
        if spec is None:
            raise ParamError(f"{name}: unknown parameter")
        if mav_type in (1, 2, 3, 4, 5, 6):  # UINT8 .. INT32: bytewise integer
            raw = struct.pack("<f", wire)
            return float(struct.unpack("<i", raw)[0])
        return float(wire)


def _spec_from_yaml(name: str, v: Any, file: Path, base: ParamSpec | None) -> ParamSpec:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        kind = base.kind if base else ("int" if isinstance(v, int) else "float")
        lo = base.min if base else -math.inf
        hi = base.max if base else math.inf
        return ParamSpec(name, kind, float(v), lo, hi, base.description if base else "")
    s = Section(v, file, f"{name}.")
    default = s.number("default") if s.has("default") else s.number("value")
    kind = s.string("type", base.kind if base else "float", choices=["int", "float", "int32",
                                                                      "real32"])
    kind = "int" if kind in ("int", "int32") else "float"
    lo = s.number("min") if s.has("min") else (base.min if base else -math.inf)
    hi = s.number("max") if s.has("max") else (base.max if base else math.inf)
    s.check("max", lo <= default <= hi, f"expected min <= default <= max, got {default:g}")
    desc = s.string("description", base.description if base else "")
    for k in ("unit", "units", "help"):
        s.raw(k, None)
    s.done()
    return ParamSpec(name, kind, default, lo, hi, desc)


def load_params(path: str | Path | None = None, hover_thrust: float | None = None,
                overrides: dict[str, float] | None = None) -> ParamStore:
    """Built-in table, overridden/extended by the YAML file (default: config/sim/px4_params.yaml
    if present). Accepted YAML forms per name: `NAME: 1.0` or `NAME: {default|value, type,
    min, max, description}`, optionally under a top-level `params:` key. `overrides`: new
    defaults by name (an airframe's px4_params, as a PX4 airframe file sets them)."""
    specs = {s.name: ParamSpec(**vars(s)) for s in BUILTIN}
    file = Path(path) if path is not None else PARAMS_FILE
    if path is not None or file.is_file():
        data = load_yaml(file)
        if "params" in data and isinstance(data["params"], dict):
            data = data["params"]
        for name, v in data.items():
            if name in ("source", "description"):
                continue  # file-level notes
            if not isinstance(name, str) or not name.isupper() or len(name) > 16:
                raise ConfigError(f"{file}: {name}: expected a PX4 parameter name (<= 16 "
                                  "upper-case characters)")
            specs[name] = _spec_from_yaml(name, v, file, specs.get(name))
    store = ParamStore(list(specs.values()))
    if hover_thrust is not None:
        spec = store.specs["MPC_THR_HOVER"]
        spec.default = float(min(max(hover_thrust, spec.min), spec.max))
        store.values["MPC_THR_HOVER"] = spec.default
    for name, v in (overrides or {}).items():
        if name not in store.specs:
            raise ConfigError(f"px4_params: {name}: not a parameter of the bundled vehicle")
        store.specs[name].default = float(v)
        store.values[name] = float(v)
    return store
