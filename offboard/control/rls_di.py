"""RLS-DI rotational controller (7)-(10), its discrete form (27), and the EHGO-RLS-DI controller.

Continuous (7)-(8), with F(U) = F_Theta_n(Theta^_s, U) + sigma^_Theta,s - f_r = a + B_d U:

    eps2 U_R' = -P^T F(U_R)         P' = -c P^T P        (c = 1 as printed with (7))

Discrete (27), T = control period:

    U_R,k+1 = U_R,k - (T/eps2) P_k^T F(U_R,k)        P_k+1 = P_k - (T/eps2) P_k^T P_k

Decisions (see also config/gains/*.yaml):

* P law. (7) prints P' = -P^T P (no 1/eps2) and the Lyapunov derivative of Section 4 uses it;
  (27) steps P with T/eps2, i.e. P' = -P^T P / eps2. The gains key rls_di.p_law selects
  "continuous" (c = 1, our default) or "discrete" (c = 1/eps2, used by the literal form). With
  c = 1/eps2, P(t) ~ eps2 / t, so the DI loop gain (1/eps2) P B_d ~ B_d / t falls below the
  attitude loop's bandwidth within seconds; with c = 1 it stays fast for minutes.
* The trap of (27). The DI iteration matrix is I - (T/eps2) P^T B_d. With the Section 6.1
  numbers (T = 0.004, eps2 = 0.03, P0 = I3, I ~ 0.01 kg m^2) its eigenvalues are about
  1 - 14, with the hardware numbers (eps2 = 0.0013, P0 = 0.18 I3, I ~ 0.0134) about 1 - 41;
  it does not contract until P has decayed. Evidence (python -m offboard.control.rls_di and
  tests/unit/test_control_rls_di.py): the scalar check of DESIGN.md peaks at |u| = 3.6e19 (step 45,
  Section 6.1) and 8.6e15 (step 32, hardware). In the full loop against sim/plant.py (start
  0.5 m off, 0.05 rad tilt) the literal form commands |U_R| = 2.4e5 N m (Section 6.1 gains,
  step 3) and 1.6e5 N m (hardware gains, step 4) and the plant state is non-finite at once.
* Remedy ("form: substep", the default). (7) is integrated inside each period with N forward-
  Euler sub-steps of h = T/N, N a power of two chosen (or checked) so that
  (h/eps2) |lambda(P^T B_d)| <= 1 at level attitude and at the tilt limit: the iteration then
  contracts monotonically (N = 64 for paper_hw, 32 for paper_discrete). Within one period the
  estimates, the reference and P are held (zero-order hold), so F is affine in U and the N
  sub-steps have the closed form U_N = U* + M^N (U_0 - U*), M = I - (h/eps2) P^T B_d,
  U* = -B_d^-1 a: exactly N Euler sub-steps, evaluated in log2 N 3x3 squarings (skipped when
  ||M||^N < 1e-15). P is then advanced by one step of its own law. With the paper's gains U
  reaches U* (|F| < 1e-9) within each period: the DI time scale (eps2 / (P B_d) ~ 0.1 ms) is
  far below the 4 ms period, so the discrete EHGO-RLS-DI flies like EHGO-FL (hold/circle/
  hold, calm, 70 s: RMSe total 0.4665 for both). The other remedy DESIGN.md names is
  selectable too (rls_di.P0_scale: inertia, config/gains/paper_hw_scaled.yaml): P(0) =
  0.18 diag(I), one step of (27) per period with loop gain 0.55, a genuinely dynamic DI
  (time constant ~7 ms); it flew the same mission to RMSe 0.4665 as well.
  The literal form stays selectable ("form: literal"; loads with a one-line warning).
"""

from __future__ import annotations

from offboard.control.base import EhgoController
from offboard.model import b_d_solve

_TINY = 1e-15  # ||M^n|| below this: the n sub-steps leave U at U* to rounding


def p_rate(p_law: str, eps2: float) -> float:
    """c of P' = -c P^T P (1/s per unit P): 1 for "continuous", 1/eps2 for "discrete"."""
    return 1.0 if p_law == "continuous" else 1.0 / eps2


def residual(a, B, U) -> tuple[float, float, float]:
    """F(U) = a + B_d U of (8), rad/s^2 (B row-major 9 floats)."""
    return (a[0] + B[0] * U[0] + B[1] * U[1] + B[2] * U[2],
            a[1] + B[3] * U[0] + B[4] * U[1] + B[5] * U[2],
            a[2] + B[6] * U[0] + B[7] * U[1] + B[8] * U[2])


def _pt_vec(P, v) -> tuple[float, float, float]:
    """P^T v for row-major P."""
    return (P[0] * v[0] + P[3] * v[1] + P[6] * v[2],
            P[1] * v[0] + P[4] * v[1] + P[7] * v[2],
            P[2] * v[0] + P[5] * v[1] + P[8] * v[2])


def _pt_mat(P, B) -> list[float]:
    """P^T B for row-major 3x3 matrices."""
    return [P[i] * B[j] + P[3 + i] * B[3 + j] + P[6 + i] * B[6 + j]
            for i in range(3) for j in range(3)]


def _sq(A) -> list[float]:
    """A A for a row-major 3x3 matrix (unrolled: this is the hot loop of the remedy)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    return [a0 * a0 + a1 * a3 + a2 * a6, a0 * a1 + a1 * a4 + a2 * a7, a0 * a2 + a1 * a5 + a2 * a8,
            a3 * a0 + a4 * a3 + a5 * a6, a3 * a1 + a4 * a4 + a5 * a7, a3 * a2 + a4 * a5 + a5 * a8,
            a6 * a0 + a7 * a3 + a8 * a6, a6 * a1 + a7 * a4 + a8 * a7, a6 * a2 + a7 * a5 + a8 * a8]


def _mat_vec(A, v) -> list[float]:
    return [A[0] * v[0] + A[1] * v[1] + A[2] * v[2],
            A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
            A[6] * v[0] + A[7] * v[1] + A[8] * v[2]]


def _sq_upper(A) -> list[float]:
    """A A for a row-major 3x3 matrix whose first column is (a0, 0, 0) (M with a diagonal P:
    B_d's first column is (1/Ixx, 0, 0)); the product keeps that structure."""
    a0, a1, a2, _, a4, a5, _, a7, a8 = A
    return [a0 * a0, a0 * a1 + a1 * a4 + a2 * a7, a0 * a2 + a1 * a5 + a2 * a8,
            0.0, a4 * a4 + a5 * a7, a4 * a5 + a5 * a8,
            0.0, a7 * a4 + a8 * a7, a7 * a5 + a8 * a8]


def _is_diag(P) -> bool:
    return P[1] == 0.0 and P[2] == 0.0 and P[3] == 0.0 and P[5] == 0.0 and P[6] == 0.0 \
        and P[7] == 0.0


def p_step(P, cT: float) -> list[float]:
    """P <- P - cT P^T P (one forward-Euler step of the P law; a diagonal P stays diagonal)."""
    if _is_diag(P):
        p0, p4, p8 = P[0], P[4], P[8]
        return [p0 - cT * p0 * p0, 0.0, 0.0, 0.0, p4 - cT * p4 * p4, 0.0, 0.0, 0.0,
                p8 - cT * p8 * p8]
    PtP = _pt_mat(P, P)
    return [P[i] - cT * PtP[i] for i in range(9)]


def derivative(U, P, a, B, eps2: float, c: float) -> tuple[list[float], list[float]]:
    """(7): U_R' = -(1/eps2) P^T F(U_R), P' = -c P^T P."""
    g = _pt_vec(P, residual(a, B, U))
    PtP = _pt_mat(P, P)
    return [-g[0] / eps2, -g[1] / eps2, -g[2] / eps2], [-c * v for v in PtP]


def step_literal(U, P, a, B, T: float, eps2: float, c: float) -> tuple[list[float], list[float]]:
    """(27) exactly: one forward-Euler step of period T for U_R and P."""
    k = T / eps2
    g = _pt_vec(P, residual(a, B, U))
    return [U[0] - k * g[0], U[1] - k * g[1], U[2] - k * g[2]], p_step(P, c * T)


def step_substep(U, P, a, B, ang, inertia, T: float, eps2: float, c: float, n: int
                 ) -> tuple[list[float], list[float]]:
    """n forward-Euler sub-steps of (7) over one period T with a, B, P held: closed form
    U_n = U* + M^n (U - U*), M = I - (T/(n eps2)) P^T B, U* = -B^-1 a. Then one P step."""
    k = T / (n * eps2)
    square = _sq
    if _is_diag(P):  # P^T B with diagonal P (the usual case: P0 diagonal stays diagonal)
        if B[3] == 0.0 and B[6] == 0.0:
            square = _sq_upper
        k0, k4, k8 = k * P[0], k * P[4], k * P[8]
        M = [1.0 - k0 * B[0], -k0 * B[1], -k0 * B[2],
             -k4 * B[3], 1.0 - k4 * B[4], -k4 * B[5],
             -k8 * B[6], -k8 * B[7], 1.0 - k8 * B[8]]
    else:
        M = [-k * v for v in _pt_mat(P, B)]
        M[0] += 1.0
        M[4] += 1.0
        M[8] += 1.0
    us = b_d_solve(ang[0], ang[1], inertia[0], inertia[1], inertia[2], -a[0], -a[1], -a[2])
    d = [U[0] - us[0], U[1] - us[1], U[2] - us[2]]
    norm = max(abs(M[0]) + abs(M[1]) + abs(M[2]), abs(M[3]) + abs(M[4]) + abs(M[5]),
               abs(M[6]) + abs(M[7]) + abs(M[8]))
    if norm < 1.0 and norm ** n < _TINY:  # ||M^n|| <= ||M||^n: U has converged to U*
        d = [0.0, 0.0, 0.0]
    else:
        e = n
        while e:  # d <- M^n d by binary powers of M
            if e & 1:
                d = _mat_vec(M, d)
            e >>= 1
            if e:
                M = square(M)
    Un = [us[0] + d[0], us[1] + d[1], us[2] + d[2]]
    return Un, p_step(P, c * T)


class EhgoRlsDi(EhgoController):
    """EHGO-RLS-DI: EHGO (3)/(26) + translational FL (12) + rotational RLS-DI (7)-(10)/(27)."""

    name = "ehgo-rls-di"
    n_rot_state = 12

    def __init__(self, airframe, gains, dt: float = 0.004) -> None:
        super().__init__(airframe, gains, dt)
        r = gains.rls
        self._c = p_rate(r.p_law, gains.eps2)
        self._literal = r.form == "literal"
        self._P0 = [float(v) for v in r.initial_P(self.inertia).reshape(9)]
        self.U = list(r.U_R0)
        self.P = list(self._P0)

    def _reset_rotational(self) -> None:
        self.U = [float(v) for v in self.gains.rls.U_R0]
        self.P = list(self._P0)

    def _rot_state(self) -> list[float]:
        return [*self.U, *self.P]

    def _torque_discrete(self, a, B, ang, h):
        g = self.gains
        if self._literal:
            self.U, self.P = step_literal(self.U, self.P, a, B, h, g.eps2, self._c)
        else:
            self.U, self.P = step_substep(self.U, self.P, a, B, ang, self.inertia, h,
                                          g.eps2, self._c, self.substeps or 1)
        return (self.U[0], self.U[1], self.U[2])

    def _torque_continuous(self, a, B, ang, rot):
        U, P = rot[0:3], rot[3:12]
        dU, dP = derivative(U, P, a, B, self.gains.eps2, self._c)
        return (U[0], U[1], U[2]), dU + dP

    def _extra_estimates(self, rot):
        return {"U_R": rot[0:3], "P": rot[3:12].reshape(3, 3)}


def trap_report(gains_name: str = "paper_discrete", airframe_name: str = "paper_sim",
                steps: int = 60) -> list[tuple[int, float, float]]:
    """Scalar check of DESIGN.md: u <- u - (T/eps2) p b u, p <- p - (T/eps2) p^2, b = 1/Ixx,
    u0 = 0.5. Returns (k, p_k, u_k) rows; |u| grows before p has decayed enough."""
    from offboard.airframe import load_airframe
    from offboard.control.gains import load_gains

    g = load_gains(gains_name)
    af = load_airframe(airframe_name)
    T = g.period or 0.004
    k = T / g.eps2
    p, u, b = float(g.rls.P0[0, 0]), 0.5, 1.0 / float(af.inertia[0])
    rows = []
    for i in range(steps):
        u, p = u - k * p * b * u, p - k * p * p
        rows.append((i + 1, p, u))
    return rows


if __name__ == "__main__":  # python -m offboard.control.rls_di: print the scalar trap check
    for name, af in (("paper_discrete", "paper_sim"), ("paper_hw", "paper_hw")):
        rows = trap_report(name, af)
        peak = max(rows, key=lambda r: abs(r[2]))
        print(f"{name}: max |u| = {abs(peak[2]):.3g} at step {peak[0]} (p = {peak[1]:.3g})")
