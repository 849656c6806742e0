"""Where the Section 5 input-Jacobian perturbation sits: plant, controller, or both.

Section 5 says only "the same diagonal matrix is added on each of the input Jacobian". D =
p * diag(B_d(0)) = p * diag(I^-1) (1/(kg m^2)) can be added to

* the plant's true B_d ("plant": the vehicle is (1 + p) times more torque-effective than
  every controller assumes; sim/plant.py does it through Environment.perturbation);
* each controller's own input-Jacobian term ("controller"): the B_d that EHGO-FL inverts,
  the initial coefficient P0 of RLS-DI's (7) and the nominal B that DOB-CSMC inverts, while
  the plant stays nominal;
* both at once ("both").

Separately, the observer's model of the input (EHGO (3)'s F_Theta = F_Theta1 + B_d tau, and
DOB-CSMC's ESO) can use the nominal or the perturbed B_d ("observer_model").

Why the readings differ (level attitude, one axis, scalar b = 1/I): the observer books
sigma^ = sigma + (b_plant - b_obs) tau, and a controller that solves b_c tau = f_r - F - sigma^
then achieves the angular-acceleration gain g = b_plant / (b_c + b_plant - b_obs) on f_r - F -
sigma. FL's b_c is its (possibly perturbed) Jacobian; RLS-DI's residual (8) always uses the
nominal model, so its root U* has b_c = b whatever P0 is: P only sets how fast U_R reaches U*,
and P' = -P^T P washes P0 out (P(t) = P0 / (1 + P0 t) for diagonal P0). `rotational_gain`
returns g for either controller; the reproduction prints it beside the RMSe.

P0 under "controller" placement (ASSUMED; the paper does not say how a diagonal matrix of
units 1/(kg m^2) is "added" to a coefficient of units kg m^2): p0_rule "inverse" (default)
gives P0 / (1 + p), the same relative change FL's inverse Jacobian gets ((B_d + D)^-1 =
B_d^-1 / (1 + p) at level); "additive" adds the numbers of D to P(0) literally (P0 = 1 + 53.8
on roll for p = 0.5; for p < -1/53.8 it makes P(0) negative and P' = -P^2 then runs away in
finite time, a reading the paper's stability analysis would not allow).

The controller classes below subclass the shipped ones and change only the Jacobian terms; the
control laws themselves are the package's (offboard.control).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from offboard import model
from offboard.control.dob_csmc import DobCsmc, _guard
from offboard.control.ehgo import Ehgo
from offboard.control.ehgo_fl import EhgoFl
from offboard.control.factory import EHGO_CONTROLLERS
from offboard.control.rls_di import EhgoRlsDi

JACOBIAN_PLACEMENTS = ("plant", "controller", "both")
OBSERVER_MODELS = ("nominal", "perturbed")
P0_RULES = ("inverse", "additive")


@dataclass(frozen=True)
class Placement:
    """One reading of the perturbation. name: label; jacobian: plant|controller|both;
    observer_model: nominal|perturbed (the observers' input model); p0_rule:
    inverse|additive (how RLS-DI's P0 is perturbed under controller placement)."""

    name: str
    jacobian: str = "plant"
    observer_model: str = "nominal"
    p0_rule: str = "inverse"

    @property
    def in_plant(self) -> bool:
        return self.jacobian in ("plant", "both")

    @property
    def in_controller(self) -> bool:
        return self.jacobian in ("controller", "both")

    @property
    def in_observer(self) -> bool:
        return self.observer_model == "perturbed"

    def describe(self) -> str:
        where = {"plant": "plant's true B_d", "controller": "controllers' Jacobian terms",
                 "both": "plant and controllers"}[self.jacobian]
        p0 = f", P0 rule {self.p0_rule}" if self.in_controller else ""
        return f"D in the {where}; observer model {self.observer_model}{p0}"


PLANT = Placement("plant")


def rotational_gain(placement: Placement, p: float, controller: str) -> float:
    """Steady angular-acceleration gain g (1 = exact) that `controller` (ehgo-rls-di or
    ehgo-fl) achieves at level attitude under relative perturbation p (module docstring)."""
    bp = 1.0 + (p if placement.in_plant else 0.0)
    bo = 1.0 + (p if placement.in_observer else 0.0)
    bc = 1.0 + (p if placement.in_controller and controller == "ehgo-fl" else 0.0)
    den = bc + bp - bo
    return bp / den if den != 0.0 else float("inf")


def _solve(B, D: np.ndarray, v) -> tuple[float, float, float]:
    """x with (B + diag(D)) x = v; B row-major 9 floats (B_d = Psi I^-1)."""
    M = np.array(B, dtype=float).reshape(3, 3) + np.diag(D)
    x = np.linalg.solve(M, np.asarray(v, dtype=float))
    return float(x[0]), float(x[1]), float(x[2])


class PerturbedEhgo(Ehgo):
    """EHGO (3) whose input model is B_d + diag(D) (observer_model: perturbed)."""

    def __init__(self, gains, mass: float, g: float, inertia, D: np.ndarray) -> None:
        super().__init__(gains, mass, g, inertia)
        self.D = tuple(float(v) for v in D)

    def nominal(self, q1, q2, u1: float, tau) -> list[float]:
        out = super().nominal(q1, q2, u1, tau)
        for j in range(3):
            out[3 + j] += self.D[j] * tau[j]
        return out


def _perturb_observer(ctrl, D: np.ndarray) -> None:
    ctrl.obs = PerturbedEhgo(ctrl.gains.observer, ctrl.m, ctrl.g, ctrl.inertia, D)


class PerturbedFl(EhgoFl):
    """EHGO-FL that inverts B_d + diag(D) instead of the nominal B_d."""

    def __init__(self, airframe, gains, dt: float, D: np.ndarray) -> None:
        super().__init__(airframe, gains, dt)
        self.D = np.asarray(D, dtype=float)

    def _torque_discrete(self, a, B, ang, h):
        return _solve(B, self.D, [-a[0], -a[1], -a[2]])

    def _torque_continuous(self, a, B, ang, rot):
        return _solve(B, self.D, [-a[0], -a[1], -a[2]]), []


class PerturbedDobCsmc(DobCsmc):
    """DOB-CSMC whose law inverts B_d + diag(D_law) and whose ESO models B_d + diag(D_obs)."""

    def __init__(self, airframe, gains, dt: float, D_law: np.ndarray, D_obs: np.ndarray) -> None:
        super().__init__(airframe, gains, dt)
        self.D_law = np.asarray(D_law, dtype=float)
        self.D_obs = np.asarray(D_obs, dtype=float)

    def _law(self, xc, meas, ref):
        cmd = super()._law(xc, meas, ref)
        if not np.any(self.D_law):
            return cmd
        # the nominal law solved B tau_n = v; the perturbed one solves (B + D) tau = v = B tau_n
        phi, theta = float(meas.euler[0]), _guard(float(meas.euler[1]))
        B = model.b_d(phi, theta, *self._inertia)
        v = np.array(B).reshape(3, 3) @ cmd.torque
        tau = np.array(_solve(B, self.D_law, v))
        x = np.asarray(xc, dtype=float)
        rates = (float(x[10]), float(x[13]), float(x[16]))
        wsp = model.rate_setpoint(model.body_rates(phi, theta, *rates), tau, self._inertia,
                                  self.gains.rate_lookahead)
        return dataclasses.replace(cmd, torque=tau, body_rates=np.array(wsp))

    def _observer_rhs(self, xc, meas, u1: float, tau) -> np.ndarray:
        out = super()._observer_rhs(xc, meas, u1, tau)
        for j in range(3):
            out[9 + 3 * j + 1] += self.D_obs[j] * float(tau[j])
        return out


def perturbed_gains(gains, inertia, D: np.ndarray, p: float, rule: str):
    """The EHGO gains with RLS-DI's P0 perturbed by `rule` (module docstring)."""
    r = gains.rls
    if rule == "inverse":
        P0 = r.P0 / (1.0 + p)
    else:  # additive: P(0) + diag(D), expressed in the file's P0 (P0_scale may scale it)
        scale = np.ones(3) if r.P0_scale == "none" else np.asarray(inertia, dtype=float)
        P0 = r.P0 + np.diag(np.asarray(D, dtype=float) / scale)
    return dataclasses.replace(gains, rls=dataclasses.replace(r, P0=P0))


def build_perturbed(name: str, airframe, gains, D: np.ndarray, p: float,
                    placement: Placement, dt: float = 0.004):
    """Controller `name` with D placed as `placement` says (the plant's share is applied by
    the caller). gains: loaded Gains for the EHGO controllers, None for DOB-CSMC's default."""
    from offboard.control import build_controller

    D = np.asarray(D, dtype=float)
    zero = np.zeros(3)
    D_law = D if placement.in_controller else zero
    D_obs = D if placement.in_observer else zero
    if name == "dob-csmc":
        from offboard.control.dob_csmc import load_gains

        return PerturbedDobCsmc(airframe, load_gains(gains, dt), dt, D_law, D_obs)
    if name == "ehgo-fl" and placement.in_controller:
        ctrl = PerturbedFl(airframe, gains, dt, D)
    elif name == "ehgo-rls-di" and placement.in_controller:
        ctrl = EhgoRlsDi(airframe, perturbed_gains(gains, airframe.inertia, D, p,
                                                   placement.p0_rule), dt)
    else:
        ctrl = build_controller(name, airframe, gains=gains, dt=dt)
    if placement.in_observer and name in EHGO_CONTROLLERS:
        _perturb_observer(ctrl, D)
    return ctrl
