# Robustness map of issue 8: every controller on hold_circle_hold_smooth (the whole 70 s) in
# the windy world (rotors with thrust limits and motor lag, EKF-class sensor noise, Dryden
# gusts), over mean wind x input-Jacobian error, with the error in the plant (the vehicle's
# torque effectiveness is (1+e) x the model's) and in the controller (the controller's own
# B_d / P0 is (1+e) x the truth); see offboard.simulate.Scenario. 128 flights.
name: default
source: "issue 8 (grid chosen here, not from the paper)"
mission: hold_circle_hold_smooth
sim: windy
airframe: paper_hw
output: wrench
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc, pid]
gains:                         # the paper's hardware set as flown in Section 6.4 (EKF velocities)
  ehgo-rls-di: paper_hw_ekf
  ehgo-fl: paper_hw_ekf
seeds: [7]
grid:
  wind: [0.0, 4.0, 8.0, 12.0]                        # m/s mean, Dryden gusts on
  jacobian_error: [-0.5, 0.0, 0.5, 1.0]              # relative
  jacobian_placement: [plant, controller]
fixed:
  gusts: true
heatmap: {x: wind, y: jacobian_error, facet: jacobian_placement}
diverge_bound: 50.0
