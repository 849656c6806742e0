# paper_hw_ekf.yaml (the Table 2 flight's gains: EHGO observing velocity + sigma from the EKF)
# with the remedy of paper_hw_scaled.yaml for the trap of (27): P(0) = 0.18 diag(Ixx, Iyy, Izz)
# and one literal step of (27) per period, so U_R is a genuinely dynamic DI (per-period loop
# gain (T/eps2) 0.18 = 0.55, time constant ~7 ms) instead of reaching the FL root in each
# period. Used by `offboard reproduce hardware` (config/reproduce/hardware.yaml).
extends: paper_hw_ekf
name: paper_hw_ekf_scaled
rls_di:
  form: literal
  P0_scale: inertia
  p_law: continuous
