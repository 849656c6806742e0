# Lee et al., Section 5: the continuous-time simulation (Table 1). For derivative() with a stiff
# integrator; a discrete update() with this file is checked on first use (eps3 = 1e-4 needs
# T < ~4e-5 s for forward Euler).
name: paper_sim
source: "Lee et al., Section 5: kx1=ky1=kz1=7, kx2=ky2=kz2=3, k1=50, k2=10, eps=(0.18, 0.001, 0.0001), alpha=(3,3,1) translational, (5,5,1) rotational, P0=I3"
time: continuous
translational:
  k1: [7, 7, 7]
  k2: [3, 3, 3]
  max_tilt: 1.2               # rad (not in the paper; inactive along the Section 5 reference)
  min_lift: 1.0               # m/s^2 (not in the paper)
rotational:                   # k_i1 = 50/0.18^2 = 1543 1/s^2, k_i2 = 10/0.18 = 55.6 1/s
  k1: 50
  k2: 10
eps1: 0.18
eps2: 0.001
eps3: 0.0001
observer:
  paper: "alpha_i1 = alpha_i2 = 3, alpha_i3 = 1, alpha_j1 = alpha_j2 = 5, alpha_j3 = 1"
  order: 3
  output: position
  translational: [3, 3, 1]
  rotational: [5, 5, 1]
saturation:                   # (11)
  velocity: 20.0
  sigma_X: 30.0
  rate: 20.0
  sigma_Theta: 300.0
rls_di:
  form: substep
  substeps: auto
  P0: 1.0                     # P0 = I3
  p_law: continuous           # P' = -P^T P as printed with (7)
  U_R0: [48.0, 0.5, 0.5]      # u2(0), u3(0), u4(0) of Section 5, N m
rate_lookahead: 0.02
initial:
  # EHGO initial estimates of Section 5. The printed list is garbled ("psi2^(0) = 0.1,
  # psi2^(0) = 0, theta2^(0) = 1; sigma_theta^(0) = 1, sigma_phi^(0) = 0.1, sigma_psi^(0) = 0");
  # we read the first psi2 as phi2. Plant initial state (for the reproduction): x1=1, x2=0.2,
  # y1=1, y2=-0.1, z1=1, z2=0.1, all angles and rates 0.
  X_hat: [0, 0, 0, 0, 0, 0]          # x1, x2, y1, y2, z1, z2
  sigma_X: [0, 0, 0]
  Theta_hat: [1, 0.1, 1, 1, 1, 0]    # phi1, phi2, theta1, theta2, psi1, psi2
  sigma_Theta: [0.1, 1, 0]           # phi, theta, psi
notes:
  # Section 5 plant initial state, for the reproduction (not used by the controller itself).
  plant_initial:
    position: [1.0, 1.0, 1.0]        # x1, y1, z1 m
    velocity: [0.2, -0.1, 0.1]       # x2, y2, z2 m/s
    euler: [0.0, 0.0, 0.0]
    euler_rates: [0.0, 0.0, 0.0]
