"""What the simulated world does to the vehicle: wind, disturbances, model mismatch, sensors.

Loaded from config/sim/*.yaml (validated with offboard.config.Section, so a bad file fails with
one line naming file, key and rule), or built in code (any callable of t for the disturbances).

YAML keys (all optional; the defaults are calm air and ideal sensors):
  wind:          mean_speed m/s (W20), direction_deg (where it comes FROM, clockwise from north),
                 gusts bool (Dryden, sim/wind.py), seed int, altitude m (Dryden scale lengths)
  disturbances:  kind none | paper_sinusoid | constant; for constant: sigma_x [3] m/s^2 and
                 sigma_theta [3] rad/s^2. paper_sinusoid is Section 5: sigma_X = -3 sin 2t and
                 sigma_Theta = cos t on every axis.
  perturbation:  [3] diagonal D added to the true input Jacobian B_d = Psi I^-1 (1/(kg m^2));
                 see sim/plant.py for exactly how it enters.
  rotor_level:   bool, fly the plant through the mixer and per-rotor thrust limits
  motor_lag:     bool, first-order rotor lag with airframe.motor_time_constant (rotor level only)
  ground_contact: bool, the z = 0 plane (NED) is solid ground
  noise:         std of the measurement noise: position m, euler rad, velocity m/s, body_rates rad/s
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard.config import CONFIG_DIR, ConfigError, Section, resolve

SIM_DIR = CONFIG_DIR / "sim"


class Disturbance:
    """A vector function of time, (3,) per call. Wraps any callable; subclasses may vectorise."""

    def __init__(self, fn: Callable[[float], object], label: str = "callable") -> None:
        self.fn = fn
        self.label = label

    def __call__(self, t: float) -> np.ndarray:
        return np.asarray(self.fn(t), dtype=float).reshape(3)

    def batch(self, ts: np.ndarray) -> np.ndarray:
        """Values at many times: (len(ts), 3)."""
        return np.array([self(float(t)) for t in ts])

    def __repr__(self) -> str:
        return f"Disturbance({self.label})"


class Constant(Disturbance):
    def __init__(self, value) -> None:
        self.value = np.asarray(value, dtype=float).reshape(3)
        super().__init__(lambda t: self.value, f"constant {self.value.tolist()}")

    def __call__(self, t: float) -> np.ndarray:
        return self.value.copy()

    def batch(self, ts: np.ndarray) -> np.ndarray:
        return np.tile(self.value, (len(ts), 1))


class Sinusoid(Disturbance):
    """amplitude * fn(omega t) on every axis, fn = sin or cos (the paper's Section 5 forms)."""

    def __init__(self, amplitude: float, omega: float, kind: str = "sin") -> None:
        self.amplitude, self.omega, self.kind = float(amplitude), float(omega), kind
        f = math.sin if kind == "sin" else math.cos
        super().__init__(lambda t: [amplitude * f(omega * t)] * 3,
                         f"{amplitude:g} {kind}({omega:g} t)")

    def __call__(self, t: float) -> np.ndarray:
        f = math.sin if self.kind == "sin" else math.cos
        v = self.amplitude * f(self.omega * t)
        return np.array([v, v, v])

    def batch(self, ts: np.ndarray) -> np.ndarray:
        f = np.sin if self.kind == "sin" else np.cos
        v = self.amplitude * f(self.omega * np.asarray(ts, dtype=float))
        return np.repeat(v[:, None], 3, axis=1)


def paper_sigma_x() -> Sinusoid:
    """Section 5: sigma_X = [-3 sin 2t] * 3, m/s^2."""
    return Sinusoid(-3.0, 2.0, "sin")


def paper_sigma_theta() -> Sinusoid:
    """Section 5: sigma_Theta = [cos t] * 3, rad/s^2."""
    return Sinusoid(1.0, 1.0, "cos")


def as_disturbance(d) -> Disturbance | None:
    """None, a Disturbance, a constant 3-vector or any callable of t -> Disturbance | None."""
    if d is None or isinstance(d, Disturbance):
        return d
    if callable(d):
        return Disturbance(d)
    v = np.asarray(d, dtype=float).reshape(3)
    return None if not np.any(v) else Constant(v)


@dataclass(frozen=True)
class WindSpec:
    """mean_speed m/s (W20), direction_deg (from, clockwise from north), gusts on/off,
    seed for the Dryden noise, altitude m for the Dryden scale lengths."""

    mean_speed: float = 0.0
    direction_deg: float = 0.0
    gusts: bool = False
    seed: int = 0
    altitude: float = 5.0


@dataclass(frozen=True)
class NoiseSpec:
    """Standard deviations of white measurement noise: position m, euler rad, velocity m/s,
    body_rates rad/s."""

    position: float = 0.0
    euler: float = 0.0
    velocity: float = 0.0
    body_rates: float = 0.0

    @property
    def any(self) -> bool:
        return any(v > 0 for v in (self.position, self.euler, self.velocity, self.body_rates))


@dataclass(frozen=True)
class Environment:
    """Everything about the simulated world (see the module docstring for units)."""

    name: str = "default"
    wind: WindSpec = field(default_factory=WindSpec)
    sigma_x: Disturbance | None = None
    sigma_theta: Disturbance | None = None
    perturbation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_level: bool = False
    motor_lag: bool = True
    ground_contact: bool = False
    noise: NoiseSpec = field(default_factory=NoiseSpec)
    source: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma_x", as_disturbance(self.sigma_x))
        object.__setattr__(self, "sigma_theta", as_disturbance(self.sigma_theta))
        p = tuple(float(x) for x in np.asarray(self.perturbation, dtype=float).reshape(3))
        object.__setattr__(self, "perturbation", p)

    def replace(self, **changes) -> Environment:
        return dataclasses.replace(self, **changes)

    def with_wind(self, mean_speed: float | None = None, *, gusts: bool | None = None,
                  seed: int | None = None, direction_deg: float | None = None) -> Environment:
        """A copy with the wind changed (the CLI --wind / --seed flags). A positive --wind on a
        calm file also turns the Dryden gusts on, as in the paper's outdoor test."""
        w = self.wind
        speed = w.mean_speed if mean_speed is None else float(mean_speed)
        if mean_speed is not None and not (0.0 <= mean_speed <= 30.0):
            raise ConfigError(f"--wind: expected a mean wind speed in [0, 30] m/s, "
                              f"got {mean_speed!r}")
        g = w.gusts if gusts is not None else (w.gusts or (mean_speed is not None and speed > 0))
        return self.replace(wind=dataclasses.replace(
            w, mean_speed=speed, gusts=g,
            seed=w.seed if seed is None else int(seed),
            direction_deg=w.direction_deg if direction_deg is None else float(direction_deg)))

    def describe(self) -> str:
        w = self.wind
        parts = [self.name]
        if w.mean_speed > 0:
            parts.append(f"wind {w.mean_speed:g} m/s from {w.direction_deg:g} deg"
                         + (" + Dryden gusts" if w.gusts else ""))
        if self.sigma_x is not None or self.sigma_theta is not None:
            parts.append(f"sigma_X={self.sigma_x!r} sigma_Theta={self.sigma_theta!r}")
        if any(self.perturbation):
            parts.append(f"B_d perturbation {list(self.perturbation)}")
        if self.rotor_level:
            parts.append("rotor-level" + (" with motor lag" if self.motor_lag else ""))
        return ", ".join(parts)


def load_environment(path: str | Path = "default", *, wind: float | None = None,
                     seed: int | None = None) -> Environment:
    """Load config/sim/<name>.yaml (or a path); wind / seed override the file (CLI flags)."""
    p = resolve(path, SIM_DIR)
    s = Section.from_file(p)
    name = s.string("name", p.stem)
    source = s.string("source", "")

    ws = s.section("wind", {})
    wind_spec = WindSpec(
        mean_speed=ws.number("mean_speed", 0.0, min=0.0, max=30.0),
        direction_deg=ws.number("direction_deg", 0.0, min=-360.0, max=360.0),
        gusts=ws.boolean("gusts", False),
        seed=ws.number("seed", 0, integer=True, min=0),
        altitude=ws.number("altitude", 5.0, positive=True),
    )
    ws.done()

    ds = s.section("disturbances", {})
    kind = ds.string("kind", "none", choices=("none", "paper_sinusoid", "constant"))
    sx = st = None
    if kind == "paper_sinusoid":
        sx, st = paper_sigma_x(), paper_sigma_theta()
    elif kind == "constant":
        sx = as_disturbance(ds.vector("sigma_x", 3, [0.0, 0.0, 0.0]))
        st = as_disturbance(ds.vector("sigma_theta", 3, [0.0, 0.0, 0.0]))
    for k in ("sigma_x", "sigma_theta"):
        if kind != "constant" and ds.has(k):
            raise ds.error(k, "only allowed with kind: constant")
    ds.done()

    pert = tuple(s.vector("perturbation", 3, [0.0, 0.0, 0.0]))
    rotor_level = s.boolean("rotor_level", False)
    motor_lag = s.boolean("motor_lag", True)
    ground = s.boolean("ground_contact", False)

    ns = s.section("noise", {})
    noise = NoiseSpec(*(ns.number(k, 0.0, min=0.0)
                        for k in ("position", "euler", "velocity", "body_rates")))
    ns.done()
    s.done()

    env = Environment(name=name, wind=wind_spec, sigma_x=sx, sigma_theta=st, perturbation=pert,
                      rotor_level=rotor_level, motor_lag=motor_lag, ground_contact=ground,
                      noise=noise, source=source)
    if wind is not None or seed is not None:
        env = env.with_wind(wind, seed=seed)
    return env
