# Lee et al., Section 6.4 (outdoor hardware experiment), discretized as Section 6.1 with
# T = 0.004 s (250 Hz). The default gains for flying (offboard fly / demo / simulate).
name: paper_hw
source: "Lee et al., Section 6.4: kx1=ky1=4, kz1=5, kx2=ky2=5, kz2=7.5, k1=2, k2=4, eps=(0.18, 0.0013, 0.0012), P0=0.18 I3, second-order EHGO"
time: discrete
period: 0.004                 # s, T of (26)-(27)
translational:                # (12)
  k1: [4, 4, 5]               # kx1, ky1, kz1, 1/s^2
  k2: [5, 5, 7.5]             # kx2, ky2, kz2, 1/s
  max_tilt: 0.6               # rad, clamp on phi_v, theta_v (not in the paper; safety)
  min_lift: 2.0               # m/s^2, keeps g - f_z >= 2 so (12) is never singular (not in the paper)
rotational:                   # (10): k_i1 = k1/eps1^2 = 61.7 1/s^2, k_i2 = k2/eps1 = 22.2 1/s
  k1: 2
  k2: 4
eps1: 0.18
eps2: 0.0013
eps3: 0.0012
observer:
  # Paper (garbled): "alpha_i2 = 0.074, alpha_i3 = 0.0001, alpha_i2 = 0.166, alpha_i3 = 0.0001".
  # Our reading: s^2 + 0.074 s + 0.0001 (x, y, z) and s^2 + 0.166 s + 0.0001 (phi, theta, psi);
  # with eps3 = 0.0012 the poles are -1.15, -60.5 1/s (translational), -0.50, -138 1/s
  # (rotational). Output feedback from position and attitude only: (q1, q2) per axis, no
  # disturbance estimate. paper_hw_ekf.yaml is the other reading (velocity + sigma from the
  # EKF's velocities, Section 6.2).
  paper: "alpha_i2 = 0.074, alpha_i3 = 0.0001, alpha_i2 = 0.166, alpha_i3 = 0.0001"
  order: 2
  output: position
  translational: [0.074, 0.0001]
  rotational: [0.166, 0.0001]
saturation:                   # (11), chosen inactive in normal flight
  velocity: 10.0              # m/s
  sigma_X: 20.0               # m/s^2
  rate: 10.0                  # rad/s (Euler rates)
  sigma_Theta: 200.0          # rad/s^2
rls_di:
  # (27) taken literally does not contract at T = 0.004 (|1 - (T/eps2) P0 B_d| ~ 40): we
  # integrate (7) with N sub-steps per period (N chosen automatically, ~45 here); see
  # offboard/control/rls_di.py. paper_hw_literal.yaml keeps the literal form.
  form: substep
  substeps: auto
  P0: 0.18                    # P0 = 0.18 I3
  p_law: continuous           # P' = -P^T P as printed with (7)
  U_R0: [0.0, 0.0, 0.0]       # N m
# t_r of the body-rate setpoint omega_sp = omega^ + t_r I^-1 (tau - omega^ x I omega^), s (not in
# the paper). Ideally 1/K of the autopilot's rate loop: PX4's MC_ROLLRATE_P = 0.15 on normalized
# torque, 1.75 N m per unit at hover (offboard.allocation.Normalizer) and Ixx = 0.0134 give
# K ~ 20 1/s (yaw ~ 10 1/s); 0.02 s is a shorter lead, the rate loop's integral closes the rest
# (the rates-output flight against the bundled vehicle passes its RMSe bound with it).
rate_lookahead: 0.02
