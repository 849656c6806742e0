# paper_hw.yaml with the other remedy DESIGN.md names for the trap of (27): P0 scaled by the
# nominal inverse input Jacobian, P(0) = 0.18 diag(Ixx, Iyy, Izz), and one step of (27) per
# period. The per-period DI loop gain is then (T/eps2) 0.18 = 0.55 (contracts), so U_R is a
# genuinely dynamic DI with time constant ~ T/0.55 = 7 ms instead of converging in each period.
# P follows P' = -P^T P (p_law continuous); with the discrete law (T/eps2) the DI would slow
# below the attitude loop within seconds.
extends: paper_hw
name: paper_hw_scaled
rls_di:
  form: literal
  P0_scale: inertia
  p_law: continuous
