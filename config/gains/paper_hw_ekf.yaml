# Variant of paper_hw.yaml (Lee et al., Section 6.4): the other reading of the garbled observer
# line. The second-order EHGO observes (velocity, sigma) per axis from the velocities and rates
# the Pixhawk EKF provides (Section 6.2): same polynomials s^2 + 0.074 s + 0.0001 and
# s^2 + 0.166 s + 0.0001, eps3 = 0.0012. Needs Measurement.velocity and Measurement.body_rates.
extends: paper_hw
name: paper_hw_ekf
observer:
  output: velocity
# t_r of Command.body_rates must match the rate loop that tracks the setpoint (README, "Rates
# output"): t_r = I / (MC_ROLLRATE_P * torque scale) = 0.0134 / (0.15 * 1.747 N m) = 0.051 s for
# the bundled vehicle's PX4-default roll/pitch rate gains (yaw: 0.0235 / (0.2 * 1.142) = 0.10 s;
# one scalar here, roll/pitch dominate tracking). Measured, hold/circle/hold, rates output,
# lockstep, calm: RMSe total 0.87 with paper_hw's 0.02 s, 0.444 with 0.05 s, 0.440 with 0.1 s.
rate_lookahead: 0.05
