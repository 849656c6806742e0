# Lee et al., Section 6.1: the discretized controller (26)-(27) at T = 0.004 s (250 Hz), used
# for the discrete-time simulation (rise 0.628 s, peak 0.848 s, settling 1.5 s reported).
# Section 6.1 does not restate the vehicle: we pair it with config/airframes/paper_sim.yaml.
name: paper_discrete
source: "Lee et al., Section 6.1: kx1=ky1=kz1=22, kx2=ky2=kz2=6, k1=50, k2=10, eps=(0.21, 0.03, 0.025), alpha=(5,5,1) translational, (3,3,1) rotational, P0=I3"
time: discrete
period: 0.004
translational:
  k1: [22, 22, 22]
  k2: [6, 6, 6]
  max_tilt: 1.2               # rad (not in the paper; inactive in Section 6.1's responses)
  min_lift: 1.0               # m/s^2 (not in the paper)
rotational:                   # k_i1 = 50/0.21^2 = 1134 1/s^2, k_i2 = 10/0.21 = 47.6 1/s
  k1: 50
  k2: 10
eps1: 0.21
eps2: 0.03
eps3: 0.025
observer:                     # (4): third-order EHGO from position and attitude
  paper: "alpha_i1 = alpha_i2 = 5, alpha_i3 = 1, alpha_j1 = alpha_j2 = 3, alpha_j3 = 1"
  order: 3
  output: position
  translational: [5, 5, 1]    # i = x, y, z
  rotational: [3, 3, 1]       # j = phi, theta, psi
saturation:                   # (11)
  velocity: 20.0
  sigma_X: 30.0
  rate: 20.0
  sigma_Theta: 300.0
rls_di:
  # (27) literally: |1 - (T/eps2) P0 B_d| ~ 13 at T = 0.004, so we sub-step (7); see
  # offboard/control/rls_di.py and paper_discrete_literal.yaml.
  form: substep
  substeps: auto
  P0: 1.0                     # P0 = I3
  p_law: continuous
  U_R0: [0.0, 0.0, 0.0]
rate_lookahead: 0.02
