# Variant of paper_hw.yaml (Lee et al., Section 6.4): the other reading of the garbled observer
# line. The second-order EHGO observes (velocity, sigma) per axis from the velocities and rates
# the Pixhawk EKF provides (Section 6.2): same polynomials s^2 + 0.074 s + 0.0001 and
# s^2 + 0.166 s + 0.0001, eps3 = 0.0012. Needs Measurement.velocity and Measurement.body_rates.
extends: paper_hw
name: paper_hw_ekf
observer:
  output: velocity
