"""Airframe parameters: one YAML file per vehicle under config/airframes/.

This is the single source of the physical numbers used by the controllers (nominal model),
the mixer/normalisation, the offline plant and the bundled vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard.config import CONFIG_DIR, Section, resolve

AIRFRAME_DIR = CONFIG_DIR / "airframes"


@dataclass(frozen=True)
class Airframe:
    """name; mass kg; inertia diag (Ixx, Iyy, Izz) kg m^2; g m/s^2;
    arm_length d of (28), m (rotor offset along body x and y, X layout);
    yaw_coefficient c of (28), m (rotor yaw reaction torque = c * rotor thrust);
    rotor_max_thrust / rotor_min_thrust per rotor, N; motor_time_constant s (first-order lag);
    drag_linear N/(m/s) and drag_quadratic N/(m/s)^2 per body axis, for air-relative velocity;
    pwm: (G1, G2, G3, G4) of the PWM polynomial M = G1 f^3 + G2 f^2 + G3 f + G4, or None;
    px4_params: PX4 parameter defaults of this airframe (as a PX4 airframe file sets them),
    used by the bundled vehicle over config/sim/px4_params.yaml;
    delay: dead time from the autopilot's torque command to the rotors' response, s (beyond
    the motor lag; 0 when unknown; `offboard identify` measures it, `offboard gains design`
    reads it)."""

    name: str
    mass: float
    inertia: np.ndarray
    g: float
    arm_length: float
    yaw_coefficient: float
    rotor_max_thrust: float
    rotor_min_thrust: float
    motor_time_constant: float
    drag_linear: np.ndarray
    drag_quadratic: np.ndarray
    pwm: tuple[float, float, float, float] | None
    source: str = ""
    px4_params: dict = field(default_factory=dict)
    delay: float = 0.0

    @property
    def max_total_thrust(self) -> float:
        return 4.0 * self.rotor_max_thrust

    @property
    def hover_thrust(self) -> float:
        """Normalised collective thrust that hovers (PX4's MPC_THR_HOVER), in [0, 1]."""
        return self.mass * self.g / self.max_total_thrust


def load_airframe(path: str | Path = "paper_hw") -> Airframe:
    """Load and validate an airframe by path or by bare name in config/airframes/."""
    p = resolve(path, AIRFRAME_DIR)
    s = Section.from_file(p)
    name = s.string("name")
    mass = s.number("mass", positive=True)
    inertia = np.array(s.vector("inertia", 3, positive=True))
    g = s.number("g", 9.81, positive=True)
    d = s.number("arm_length", positive=True)
    c = s.number("yaw_coefficient", positive=True)
    r = s.section("rotor")
    fmax = r.number("max_thrust", positive=True)
    fmin = r.number("min_thrust", 0.0, min=0.0)
    r.check("min_thrust", fmin < fmax, f"expected min_thrust < max_thrust ({fmax})")
    tau = r.number("time_constant", min=0.0)
    pwm = r.raw("pwm", None)
    if pwm is not None:
        pwm = tuple(r.vector("pwm", 4))
    r.done()
    s.check("rotor.max_thrust", 4 * fmax > mass * g,
            f"expected 4 * max_thrust > m g = {mass * g:.3f} N (the vehicle must be able to hover)")
    dr = s.section("drag", {})
    lin = np.array(dr.vector("linear", 3, [0.0, 0.0, 0.0]))
    quad = np.array(dr.vector("quadratic", 3, [0.0, 0.0, 0.0]))
    for k, v in (("linear", lin), ("quadratic", quad)):
        dr.check(k, bool(np.all(v >= 0)), "expected coefficients >= 0")
    dr.done()
    source = s.string("source", "")
    delay = s.number("delay", 0.0, min=0.0, max=0.5)
    px4 = s.section("px4_params", {})
    params = {k: px4.number(k) for k in px4.data}
    px4.done()
    s.done()
    return Airframe(name, mass, inertia, g, d, c, fmax, fmin, tau, lin, quad, pwm, source, params,
                    delay)
