# DOB-CSMC baseline (offboard/control/dob_csmc.py): extended-state disturbance observer +
# continuous (boundary-layer) sliding-mode control on the translational and rotational loops.
# The paper gives no DOB-CSMC gains; these are ours, chosen so that the rotational loop is
# ~5x faster than the translational one (the same time-scale separation the paper relies on)
# and the forward-Euler observer is stable at T = 0.004 s (bandwidth * T << 2).
# Per-loop entries are [x, y, z] (translational) and [phi, theta, psi] (rotational);
# a single number is used for all three axes.
name: dob-csmc
translational:
  lambda: 2.0                # 1/s, sliding surface s = e' + lambda e
  k: 2.0                     # 1/s, linear reaching gain
  eta: 1.0                   # m/s^2, switching gain of eta * sat(s / phi)
  phi: 0.5                   # m/s, boundary-layer width (continuous SMC)
  observer_bandwidth: 15.0   # rad/s, triple pole of the (position, velocity, disturbance) ESO
  disturbance_limit: 20.0    # m/s^2, |sigma_X_hat| used in the control law (like (11))
  max_tilt: 1.2              # rad, |phi_v|, |theta_v| limit: the Section 5 reference needs
                             # ~66 deg at its peaks (the paper imposes none: |phi|, |theta| < pi/2)
  min_lift: 1.0              # m/s^2, f_z - g capped at -min_lift so (12) is never singular
                             # (same guard and value as config/gains/paper_sim.yaml)
rotational:
  lambda: [10.0, 10.0, 6.0]  # 1/s
  k: [10.0, 10.0, 6.0]       # 1/s
  eta: [5.0, 5.0, 2.0]       # rad/s^2
  phi: [1.0, 1.0, 1.0]       # rad/s
  observer_bandwidth: 60.0   # rad/s
  disturbance_limit: 200.0   # rad/s^2, |sigma_Theta_hat| used in the control law
rate_lookahead: 0.05         # s, t_r of the body-rate setpoint (contract in common.md)
