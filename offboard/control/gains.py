"""Gains of the EHGO controllers (EHGO-RLS-DI and EHGO-FL): one YAML file per parameter set
under config/gains/, validated completely on load with one-line errors (offboard.config).

File layout (see config/gains/paper_hw.yaml for a commented example):

    name, source, time (continuous | discrete), period (s, the T the file was written for)
    translational: k1 [kx1, ky1, kz1], k2 [kx2, ky2, kz2], max_tilt rad, min_lift m/s^2
    rotational: k1, k2                        # (10): k_i1 = k1/eps1^2, k_i2 = k2/eps1
                yaw: {k1, k2} (optional, not in the paper: psi's own k1, k2)
    eps1, eps2, eps3                          # (17): 0 < eps3 < eps2 < eps1 < 1
    observer: order 2|3, output position|velocity, translational [alpha..], rotational [..]
              (order and output may differ per group: {translational: 3, rotational: 2})
    saturation: velocity m/s, sigma_X m/s^2, rate rad/s, sigma_Theta rad/s^2    # (11)
                torque: none | airframe   (not in the paper: clamp the applied torque to the
                airframe's authority at hover, and tell the observer what was applied)
    rls_di: form substep|literal, P0, P0_scale none|inertia, p_law continuous|discrete,
            substeps auto|N, U_R0
    rate_lookahead: s, or [roll, pitch, yaw] s  # t_r of Command.body_rates
    initial: (optional) X_hat[6], sigma_X[3], Theta_hat[6], sigma_Theta[3]   # Section 5 ICs

The discrete checks need the airframe (B_d = Psi I^-1) and the control period, so they run in
`check_discrete(gains, airframe, dt)` when a controller is built (or, for a `time: continuous`
file, on the first discrete update()).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard.config import CONFIG_DIR, ConfigError, Section, hurwitz, load_yaml, resolve
from offboard.model import b_d

GAINS_DIR = CONFIG_DIR / "gains"


@dataclass(frozen=True)
class ObserverGains:
    """EHGO (3)-(4). order 3: per axis (q1, q2, sigma) from the measured q1; order 2 with
    output "position": (q1, q2) from q1, no disturbance estimate; order 2 with output
    "velocity": (q2, sigma) from a measured q2 (needs Measurement.velocity / body_rates).
    alpha_* are the coefficients of s^n + a1 s^(n-1) + ... + an (Hurwitz); eps3 dimensionless
    (the observer poles are roots / eps3, 1/s). `order` / `output` are the translational
    group's; `rotational_order` / `rotational_output` the rotational group's (the same unless
    the file sets them apart, e.g. position-output x, y, z from an EKF whose velocity wanders,
    gyro-rate-output phi, theta, psi)."""

    order: int
    output: str
    eps3: float
    alpha_translational: tuple[float, ...]
    alpha_rotational: tuple[float, ...]
    rotational_order: int = 0  # 0: same as order
    rotational_output: str = ""  # "": same as output

    def __post_init__(self) -> None:
        if not self.rotational_order:
            object.__setattr__(self, "rotational_order", self.order)
        if not self.rotational_output:
            object.__setattr__(self, "rotational_output", self.output)

    def group(self, which: str) -> tuple[int, str]:
        """(order, output) of the "translational" or "rotational" axes."""
        if which == "translational":
            return self.order, self.output
        return self.rotational_order, self.rotational_output

    @property
    def uses_velocity(self) -> bool:
        """Some group observes a measured velocity (needs Measurement.velocity / body_rates)."""
        return "velocity" in (self.output, self.rotational_output)

    def poles(self, which: str) -> np.ndarray:
        """Observer error poles (1/s) of the translational or rotational axes."""
        a = self.alpha_translational if which == "translational" else self.alpha_rotational
        return np.roots([1.0, *a]) / self.eps3


@dataclass(frozen=True)
class Saturation:
    """Saturation levels M of (11): velocity m/s, sigma_X m/s^2, rate rad/s (Euler rates),
    sigma_Theta rad/s^2."""

    velocity: float
    sigma_X: float
    rate: float
    sigma_Theta: float
    torque: str = "none"


@dataclass(frozen=True)
class RlsDiGains:
    """RLS-DI (7)-(8) / (27). form "literal": one step of (27) per period; "substep": (7)
    integrated with `substeps` forward-Euler sub-steps per period (None = choose so the
    iteration contracts). p_law "continuous": P' = -P^T P as printed with (7) and used in the
    Lyapunov analysis; "discrete": P' = -P^T P / eps2, the rate implied by (27). P0 (3, 3)
    as written in the file, U_R0 (3,) N m. P0_scale "inertia": the initial P is
    D^1/2 P0 D^1/2 with D = diag(Ixx, Iyy, Izz) = B_d(0)^-1, the nominal inverse Jacobian at
    level attitude (the other remedy DESIGN.md names: P^T B_d ~ P0, so (T/eps2) P0 is the
    per-period loop gain and P carries the units kg m^2 that eps2 U' = -P^T F needs)."""

    form: str
    P0: np.ndarray
    p_law: str
    substeps: int | None
    U_R0: tuple[float, float, float]
    P0_scale: str = "none"

    def initial_P(self, inertia) -> np.ndarray:
        """P(0) (3, 3) for an airframe's inertia diag kg m^2."""
        if self.P0_scale == "none":
            return self.P0.copy()
        d = np.sqrt(np.asarray(inertia, dtype=float))
        return d[:, None] * self.P0 * d[None, :]


@dataclass(frozen=True)
class InitialEstimates:
    """EHGO initial estimates (Section 5): X_hat (x1,x2,y1,y2,z1,z2), sigma_X, Theta_hat
    (phi1,phi2,theta1,theta2,psi1,psi2), sigma_Theta; SI units."""

    X_hat: tuple[float, ...]
    sigma_X: tuple[float, ...]
    Theta_hat: tuple[float, ...]
    sigma_Theta: tuple[float, ...]


@dataclass(frozen=True)
class Gains:
    """One validated gains file. kx1, kx2: (3,) translational gains of (12), 1/s^2 and 1/s;
    k1, k2: rotational design constants of (10); eps1..eps3 of (17); max_tilt rad clamps
    phi_v / theta_v; min_lift m/s^2 keeps g - f_z >= min_lift so (12) is never singular;
    rate_lookahead (roll, pitch, yaw) s."""

    name: str
    file: str
    source: str
    time: str
    period: float | None
    kx1: tuple[float, float, float]
    kx2: tuple[float, float, float]
    max_tilt: float
    min_lift: float
    k1: float
    k2: float
    eps1: float
    eps2: float
    eps3: float
    observer: ObserverGains
    saturation: Saturation
    rls: RlsDiGains
    rate_lookahead: tuple[float, float, float]
    initial: InitialEstimates | None = None
    notes: dict = field(default_factory=dict)
    yaw_k1: float | None = None  # psi's own k1, k2 of (10) (None: k1, k2)
    yaw_k2: float | None = None
    #: offboard.lookahead.fit_lookahead: the latency (s) and the gain margin (dB) the rates
    #: output's t_r keeps through the autopilot's lags (section rate_lookahead_fit)
    fit_latency: float = 0.02
    fit_margin_db: float = 6.0

    @property
    def k_theta1(self) -> float:
        """k_phi1 = k_theta1 = k_psi1 = k1 / eps1^2 of (10), 1/s^2."""
        return self.k1 / self.eps1 ** 2

    @property
    def k_theta2(self) -> float:
        """k_phi2 = k_theta2 = k_psi2 = k2 / eps1 of (10), 1/s."""
        return self.k2 / self.eps1

    @property
    def k_psi(self) -> tuple[float, float]:
        """(k_psi1 1/s^2, k_psi2 1/s) of (10): the shared ones unless rotational.yaw sets its
        own (an autopilot whose yaw torque is slow, e.g. PX4's 2 Hz MC_YAW_TQ_CUTOFF)."""
        k1 = self.k1 if self.yaw_k1 is None else self.yaw_k1
        k2 = self.k2 if self.yaw_k2 is None else self.yaw_k2
        return k1 / self.eps1 ** 2, k2 / self.eps1


def _hurwitz2(sec: Section, k1_key: str, k2_key: str, k1: float, k2: float, what: str) -> None:
    sec.check(k1_key, hurwitz([k2, k1]),
              f"s^2 + {k2_key} s + {k1_key} = s^2 + {k2} s + {k1} is not Hurwitz ({what})")


def load_gains(path: str | Path | None = "paper_hw") -> Gains:
    """Load and validate a gains file (path or bare name in config/gains/)."""
    p = resolve(path if path is not None else "paper_hw", GAINS_DIR)
    s = Section(_load_merged(p, ()), p)
    name = s.string("name")
    source = s.string("source", "")
    time = s.string("time", "discrete", choices=("continuous", "discrete"))
    period = s.raw("period", None)
    if period is not None:
        period = s.number("period", positive=True)

    t = s.section("translational")
    kx1 = tuple(t.vector("k1", 3, positive=True))
    kx2 = tuple(t.vector("k2", 3, positive=True))
    for i, ax in enumerate("xyz"):
        _hurwitz2(t, "k1", "k2", kx1[i], kx2[i], f"axis {ax}")
    max_tilt = t.number("max_tilt", 1.2, positive=True)
    t.check("max_tilt", max_tilt < math.pi / 2, f"expected < pi/2, got {max_tilt}")
    min_lift = t.number("min_lift", 1.0, positive=True)
    t.done()

    r = s.section("rotational")
    k1 = r.number("k1", positive=True)
    k2 = r.number("k2", positive=True)
    _hurwitz2(r, "k1", "k2", k1, k2, "rotational reference (10)")
    yaw_k1 = yaw_k2 = None
    if r.has("yaw"):
        ry = r.section("yaw")
        yaw_k1, yaw_k2 = ry.number("k1", positive=True), ry.number("k2", positive=True)
        _hurwitz2(ry, "k1", "k2", yaw_k1, yaw_k2, "yaw reference (10)")
        ry.done()
    r.done()

    eps1 = s.number("eps1", positive=True)
    eps2 = s.number("eps2", positive=True)
    eps3 = s.number("eps3", positive=True)
    s.check("eps1", eps1 < 1.0, f"expected eps1 < 1 (17), got {eps1}")
    s.check("eps2", eps2 < eps1, f"expected eps2 < eps1 (17), got eps2={eps2} >= eps1={eps1}")
    s.check("eps3", eps3 < eps2, f"expected eps3 < eps2 (17), got eps3={eps3} >= eps2={eps2}")

    o = s.section("observer")
    groups = {}
    for key in ("translational", "rotational"):
        sec, k = _per_group(o, "order", key)
        order = int(sec.number(k, integer=True))
        sec.check(k, order in (2, 3), f"expected 2 or 3, got {order}")
        sec, k = _per_group(o, "output", key)
        output = sec.string(k, "position", choices=("position", "velocity"))
        sec.check(k, not (order == 3 and output == "velocity"),
                  "output: velocity needs order: 2 (the third-order EHGO observes position)")
        a = tuple(o.vector(key, order, positive=True))
        poly = " + ".join(f"{c} s^{order - 1 - i}" if i < order - 1 else f"{c}"
                          for i, c in enumerate(a))
        o.check(key, hurwitz(list(a)), f"s^{order} + {poly} is not Hurwitz (4)")
        groups[key] = (order, output, a)
    o.raw("paper", None)  # free text: the paper's line as printed, kept beside our reading
    o.done()
    (ot, ut, at), (orr, ur, ar) = groups["translational"], groups["rotational"]
    observer = ObserverGains(ot, ut, eps3, at, ar, orr, ur)

    sa = s.section("saturation")
    sat = Saturation(*(sa.number(k, positive=True)
                       for k in ("velocity", "sigma_X", "rate", "sigma_Theta")),
                     torque=sa.string("torque", "none", choices=("none", "airframe")))
    sa.done()

    rl = s.section("rls_di")
    form = rl.string("form", "substep", choices=("substep", "literal"))
    P0 = _matrix(rl, "P0")
    P0_scale = rl.string("P0_scale", "none", choices=("none", "inertia"))
    p_law = rl.string("p_law", "continuous", choices=("continuous", "discrete"))
    n = rl.raw("substeps", "auto")
    if n == "auto":
        substeps = None
    else:
        substeps = int(rl.number("substeps", integer=True, min=1))
    rl.check("substeps", not (form == "literal" and substeps not in (None, 1)),
             "form: literal is one step of (27) per period; remove substeps")
    U_R0 = tuple(rl.vector("U_R0", 3, [0.0, 0.0, 0.0]))
    rl.done()
    rls = RlsDiGains(form, P0, p_law, substeps, U_R0, P0_scale)  # type: ignore[arg-type]

    look = tuple(s.vector("rate_lookahead", 3))
    s.check("rate_lookahead", all(v >= 0 for v in look),
            f"expected a number >= 0 s or [roll, pitch, yaw] s, got {s.raw('rate_lookahead')}")

    fit = s.section("rate_lookahead_fit", {})
    fit_latency = fit.number("latency", Gains.fit_latency, min=0.0, max=0.5)
    fit_margin = fit.number("gain_margin", Gains.fit_margin_db, min=0.0, max=40.0)
    fit.done()

    initial = None
    if s.has("initial"):
        ic = s.section("initial")
        initial = InitialEstimates(tuple(ic.vector("X_hat", 6)), tuple(ic.vector("sigma_X", 3)),
                                   tuple(ic.vector("Theta_hat", 6)),
                                   tuple(ic.vector("sigma_Theta", 3)))
        ic.done()
    notes = s.raw("notes", {}) or {}
    s.done()
    return Gains(name, str(p), source, time, period, kx1, kx2, max_tilt, min_lift, k1, k2,  # type: ignore[arg-type]
                 eps1, eps2, eps3, observer, sat, rls, look, initial, notes, yaw_k1, yaw_k2,
                 fit_latency, fit_margin)


def _per_group(o: Section, k: str, group: str) -> tuple[Section, str]:
    """Where to read observer.<k> for `group`: the key itself (one value for both groups) or
    its mapping {translational: .., rotational: ..}, so an error names the exact key."""
    v = o.raw(k, None)
    if not isinstance(v, dict):
        return o, k
    sub = Section(v, o.file, f"{o.prefix}{k}.")
    extra = sorted(set(v) - {"translational", "rotational"})
    sub.check(extra[0] if extra else group, not extra and group in v,
              "expected keys translational and rotational" if not extra else "unknown key")
    return sub, group


def _load_merged(p: Path, seen: tuple[str, ...]) -> dict:
    """The file's mapping; `extends: NAME` deep-merges it over another gains file, so a variant
    restates only what differs (one source of truth for the paper's numbers)."""
    data = load_yaml(p)
    base = data.pop("extends", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError(f"{p}: extends: expected a gains file name, got {base!r}")
    bp = resolve(base, GAINS_DIR)
    if str(bp.resolve()) in seen:
        raise ConfigError(f"{p}: extends: circular ({base})")
    merged = _load_merged(bp, (*seen, str(Path(p).resolve())))
    _deep_merge(merged, data)
    return merged


def _deep_merge(dst: dict, src: dict) -> None:
    for k, v in src.items():
        if isinstance(v, dict) and isinstance(dst.get(k), dict):
            _deep_merge(dst[k], v)
        else:
            dst[k] = v


def _matrix(sec: Section, k: str) -> np.ndarray:
    """A 3x3 symmetric positive-definite matrix: a number (times I3), a list of 3 (diagonal)
    or a list of 3 rows."""
    v = sec.raw(k)
    if isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) for r in v):
        rows = [Section({"r": row}, sec.file, sec.prefix).vector("r", 3) for row in v]
        m = np.array(rows)
    else:
        m = np.diag(sec.vector(k, 3))
    sec.check(k, bool(np.allclose(m, m.T)), "expected a symmetric matrix")
    sec.check(k, bool(np.all(np.linalg.eigvalsh(m) > 0)), "expected a positive-definite matrix")
    return m


# ---------------------------------------------------------------- discrete-time checks


def observer_step_radius(obs: ObserverGains, dt: float) -> float:
    """Largest |1 + T lambda| of the forward-Euler observer error dynamics (26)."""
    lam = np.concatenate([obs.poles("translational"), obs.poles("rotational")])
    return float(np.max(np.abs(1.0 + dt * lam)))


def di_step_radius(P: np.ndarray, inertia, h: float, eps2: float, max_tilt: float) -> float:
    """Spectral radius of the DI iteration U <- U - (h/eps2) P^T (a + B_d U), i.e. of
    I - (h/eps2) P^T B_d, worst case over level attitude and the tilt corners."""
    worst = 0.0
    for phi, theta in ((0.0, 0.0), (max_tilt, max_tilt), (-max_tilt, max_tilt),
                       (max_tilt, -max_tilt), (-max_tilt, -max_tilt)):
        B = np.array(b_d(phi, theta, *map(float, inertia))).reshape(3, 3)
        M = np.eye(3) - (h / eps2) * (P.T @ B)
        worst = max(worst, float(np.max(np.abs(np.linalg.eigvals(M)))))
    return worst


def _auto_substeps(P: np.ndarray, inertia, dt: float, eps2: float, max_tilt: float) -> int:
    """Fewest sub-steps N, a power of two (M^N costs log2 N squarings), with per-sub-step
    gain (T/(N eps2)) |lambda(P^T B_d)| <= 1 and spectral radius of I - (T/(N eps2)) P^T B_d
    below 0.99 at every checked attitude, so the iteration contracts (monotonically for real
    eigenvalues)."""
    lam = 0.0
    for phi, theta in ((0.0, 0.0), (max_tilt, max_tilt), (-max_tilt, -max_tilt),
                       (max_tilt, -max_tilt), (-max_tilt, max_tilt)):
        B = np.array(b_d(phi, theta, *map(float, inertia))).reshape(3, 3)
        lam = max(lam, float(np.max(np.abs(np.linalg.eigvals(P.T @ B)))))
    n = 1 << max(0, math.ceil(math.log2(max(1.0, dt * lam / eps2))))
    while di_step_radius(P, inertia, dt / n, eps2, max_tilt) >= 0.99 and n < 1 << 20:
        n *= 2
    return n


def check_discrete(g: Gains, airframe, dt: float) -> int:
    """Validate the discrete step for control period dt (s) and this airframe; return the
    number of DI sub-steps per period. Raises ConfigError (one line) if the observer (26) or
    the DI iteration cannot contract; for `form: literal` a non-contracting DI only warns."""
    if not dt > 0:
        raise ConfigError(f"{g.file}: period: expected a control period > 0 s, got {dt}")
    rho = observer_step_radius(g.observer, dt)
    if rho >= 1.0:
        fast = float(np.max(np.abs(np.concatenate(
            [g.observer.poles("translational"), g.observer.poles("rotational")]))))
        raise ConfigError(
            f"{g.file}: eps3: forward-Euler observer (26) cannot contract at T = {dt} s "
            f"(|1 + T lambda| = {rho:.3g} >= 1, fastest pole {fast:.3g} 1/s); "
            f"use T < {2.0 / fast:.3g} s or the continuous form")
    rl = g.rls
    c = 1.0 if rl.p_law == "continuous" else 1.0 / g.eps2
    P0 = rl.initial_P(airframe.inertia)
    lam_p = float(np.max(np.linalg.eigvalsh(P0)))
    if c * dt * lam_p >= 1.0:
        raise ConfigError(f"{g.file}: rls_di.P0: the P step P <- P - {c * dt:.3g} P^T P "
                          f"overshoots zero (c T lambda_max(P0) = {c * dt * lam_p:.3g} >= 1)")
    inertia = airframe.inertia
    if rl.form == "literal":
        rho = di_step_radius(P0, inertia, dt, g.eps2, g.max_tilt)
        if rho >= 1.0:
            warnings.warn(
                f"{g.file}: rls_di.form: literal (27) does not contract at T = {dt} s until P "
                f"has decayed (|1 - (T/eps2) P0 B_d| = {rho:.3g} > 1): expect a transient blow-up",
                RuntimeWarning, stacklevel=3)
        return 1
    n = rl.substeps if rl.substeps is not None else _auto_substeps(
        P0, inertia, dt, g.eps2, g.max_tilt)
    rho = di_step_radius(P0, inertia, dt / n, g.eps2, g.max_tilt)
    if rho >= 1.0:
        need = _auto_substeps(P0, inertia, dt, g.eps2, g.max_tilt)
        raise ConfigError(
            f"{g.file}: rls_di.substeps: {n} sub-step(s) of T = {dt} s cannot contract "
            f"(|1 - (T/(N eps2)) P0 B_d| = {rho:.3g} >= 1); use substeps >= {need} or 'auto'")
    return n
