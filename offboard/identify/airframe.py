"""An Identification (offboard.identify.ulog) + what no flight reveals -> an airframe file.

Mass m (kg) comes from the user (a scale); the flight gives F/m, so the rotor's maximum thrust
is F = m (F/m). The rotor offset d (m, along body x and y, the X layout of
config/airframes/*.yaml `arm_length`) turns roll and pitch authority into inertia through
PX4's allocation (offboard.allocation.px4_torque_scale: 2 sqrt(2) d F N m per unit):
    Ixx = 2 sqrt(2) d F / a_roll,   Iyy = 2 sqrt(2) d F / a_pitch.
Yaw gives a_yaw = 4 c F / Izz only: the split between the rotor drag coefficient c and Izz is
not observable from a flight (nor needed: the controller, the rates lookahead and the torque
clamp use the ratio). Izz is the user's (--izz) or Ixx + Iyy (a flat frame's value, the
perpendicular-axis theorem), and c = a_yaw Izz / (4 F). Without --arm, d = 0.2 m is assumed
and only I / d is meaningful (again all the controller uses).

A flight.csv flown with the actuator output (offboard.identify.flightlog) measures authority per
unit of the app's own normalisation (offboard.allocation.Normalizer: the torque at hover, every
rotor moved by delta = min(f_h, F - f_h) from f_h = m g / 4): there
    Ixx = 4 d delta / a_roll,  Iyy = 4 d delta / a_pitch,  c = a_yaw Izz / (4 delta).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from offboard.identify.fit import G
from offboard.identify.ulog import Identification

DEFAULT_ARM = 0.2  # m, assumed when the user gives none (then only I / d is identified)


@dataclass(frozen=True)
class IdentifiedAirframe:
    """The airframe numbers (SI) and the header lines that say where each came from."""

    name: str
    mass: float
    inertia: tuple[float, float, float]
    arm_length: float
    yaw_coefficient: float
    max_thrust: float
    time_constant: float
    drag: float
    delay: float
    header: list[str]

    def yaml(self) -> str:
        """The config/airframes/NAME.yaml text (schema of offboard.airframe.load_airframe)."""
        lines = [f"# {h}" if h else "#" for h in self.header]
        ix, iy, iz = self.inertia
        lines += [
            f"name: {self.name}",
            'source: "offboard identify (header above)"',
            f"mass: {self.mass:.4g}",
            f"inertia: [{ix:.4g}, {iy:.4g}, {iz:.4g}]",
            "g: 9.81",
            f"arm_length: {self.arm_length:.4g}",
            f"yaw_coefficient: {self.yaw_coefficient:.4g}",
            f"delay: {self.delay:.4f}                 # s, torque command to rotor response "
            f"beyond the motor lag",
            "rotor:",
            f"  max_thrust: {self.max_thrust:.4g}",
            "  min_thrust: 0.0",
            f"  time_constant: {self.time_constant:.4g}",
            "drag:",
            f"  linear: [{self.drag:.3g}, {self.drag:.3g}, {self.drag:.3g}]"
            "   # N s/m, body z fitted, taken for all axes",
            "  quadratic: [0.0, 0.0, 0.0]",
        ]
        return "\n".join(lines) + "\n"


def _pct(e) -> str:
    return f"{100 * e.rel():.1f} %"


def build_airframe(ident: Identification, name: str, mass: float, arm: float | None = None,
                   izz: float | None = None) -> IdentifiedAirframe:
    """Airframe numbers from a complete identification (every axis and the thrust fitted)."""
    th = ident.thrust
    assert th is not None and len(ident.axes) == 3, "build_airframe needs every fit"
    d = arm if arm is not None else DEFAULT_ARM
    F = mass * th.thrust_to_mass.value
    bundled = ident.params.get("normalization") == "bundled"
    f_h = mass * G / 4.0
    per = min(f_h, F - f_h) if bundled else F  # rotor thrust N per unit of normalised torque
    scale = 4.0 * d * per if bundled else 2.0 * math.sqrt(2.0) * d * F
    ax = ident.axes
    ixx, iyy = scale / ax["roll"].authority.value, scale / ax["pitch"].authority.value
    iz = izz if izz is not None else ixx + iyy
    c = ax["yaw"].authority.value * iz / (4.0 * per)
    tau, tau_sd = ident.motor_tau
    delay, delay_sd = ident.delay
    drag = max(0.0, th.drag.value * mass)
    t0, t1 = ident.window
    h = [
        f"Identified by `offboard identify` from {ident.log}",
        f"window {t0:.2f}-{t1:.2f} s vehicle time ({t1 - t0:.1f} s); models and fits: "
        "offboard/identify/fit.py; errors are delete-one-block jackknife (8 blocks).",
        "",
        "Measured (value +- standard error, relative error, r^2 of the fit):",
    ]
    for a in ("roll", "pitch", "yaw"):
        f = ax[a]
        h.append(f"  {a:5s} authority a = {f.authority:.4g} rad/s^2 per unit normalised torque "
                 f"({_pct(f.authority)}, r^2 {f.r2:.2f}, peak rate {f.peak_rate:.2f} rad/s); "
                 f"motor lag {f.tau:.4f} s, delay {f.delay:.4f} s")
    h += [
        f"  thrust F/m = {th.thrust_to_mass:.4g} m/s^2 per rotor at full command "
        f"({_pct(th.thrust_to_mass)}, r^2 {th.r2:.2f}, collective std {th.spread:.3f}); "
        f"curvature THR_MDL_FAC {th.curvature:.3f}",
        f"  hover thrust g / (4 F/m) = {th.hover:.4f}"
        + (f"; PX4's own hover-thrust estimate in the window {ident.px4_hover:.4f}"
           if ident.px4_hover is not None else ""),
        f"  motor time constant {tau:.4f} +- {tau_sd:.4f} s, delay {delay:.4f} +- "
        f"{delay_sd:.4f} s (the three axes combined, 1/sigma^2 weights)",
        f"  drag along body z D/m = {th.drag:.3g} 1/s",
        *(f"  {n}" for n in ident.notes),
        "",
        "Given, not measured: mass " + f"{mass:g} kg (--mass); arm "
        + (f"{d:g} m (--arm)" if arm is not None else
           f"{d:g} m assumed (no --arm: only I / arm is identified)")
        + "; Izz " + (f"{iz:.4g} kg m^2 (--izz)" if izz is not None else
                      "= Ixx + Iyy (assumed; only 4 c F / Izz is identified)"),
        f"Derived: max_thrust F = m (F/m) = {F:.4g} N; "
        + (f"(app normalisation, delta = min(m g / 4, F - m g / 4) = {per:.4g} N) Ixx, Iyy = "
           f"4 d delta / a = {ixx:.4g}, {iyy:.4g} kg m^2; yaw_coefficient c = a_yaw Izz / "
           f"(4 delta) = {c:.4g} m" if bundled else
           f"(PX4 normalisation) Ixx, Iyy = 2 sqrt(2) d F / a = {ixx:.4g}, {iyy:.4g} kg m^2; "
           f"yaw_coefficient c = a_yaw Izz / (4 F) = {c:.4g} m"),
    ]
    if th.curvature.value > 3 * th.curvature.sigma and th.curvature.value > 0.05:
        h.append(f"Note: the thrust curve is curved (THR_MDL_FAC {th.curvature.value:.2f}); "
                 "set it on the autopilot so its normalised thrust is linear")
    return IdentifiedAirframe(name, mass, (ixx, iyy, iz), d, c, F, tau, drag, max(delay, 0.0),
                              h)

