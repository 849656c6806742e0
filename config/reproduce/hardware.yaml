# `offboard reproduce hardware`: which realistic differences between the vehicle and the
# controller's model separate EHGO-RLS-DI from EHGO-FL on the Table 2 setting (Section 6.4),
# flown offline on sim/plant.py (offboard.simulate with a Scenario). The paper's hardware
# numbers are under `paper:` and printed beside ours.
#
# The Table 2 setting as `offboard simulate` flies it:
#   offboard simulate --mission hold_circle_hold --sim windy --seed 7 --output rotors
#   (3.2 m/s mean wind + Dryden gusts, rotor level with the airframe's 0.03 s motor lag,
#   EKF-class sensor noise; airframe paper_hw)
airframe: paper_hw
sim: windy
seed: 7
output: rotors
missions: [hold_circle_hold, hold_circle_hold_smooth]
t_end: null                # s; null flies each mission's whole duration (70 s)

# Gains pairs: RLS-DI's file and FL's file (FL has no rotational state: only the observer,
# translational and rotational gains matter to it, so a pair shares everything but rls_di).
pairs:
  ekf:            {rls: paper_hw_ekf, fl: paper_hw_ekf}           # as the Table 2 flight
  ekf_dynamic_di: {rls: paper_hw_ekf_scaled, fl: paper_hw_ekf}    # (27) with scaled P0:
                                                                  # a dynamic DI, ~7 ms
  hw_dynamic_di:  {rls: paper_hw_scaled, fl: paper_hw}            # the same, position-output
                                                                  # EHGO (no sigma estimate)

# Differences from the baseline (each a set of offboard.simulate.Scenario keywords; {} = the
# Table 2 setting as is). Levels: the issue's ranges (+-30 % mass / inertia model error,
# Jacobian error -30 / +50 % in each placement), motor lag 2x and 3.3x the airframe's 0.03 s,
# 2 and 5 periods (8 / 20 ms) of rate-loop / actuator delay, sensor noise off and 3x.
differences:
  baseline: {}
  inertia_-30: {inertia_error: -0.3}
  inertia_+30: {inertia_error: 0.3}
  mass_-30: {mass_error: -0.3}
  mass_+30: {mass_error: 0.3}
  motor_lag_60ms: {motor_time_constant: 0.06}
  motor_lag_100ms: {motor_time_constant: 0.1}
  delay_8ms: {delay_periods: 2}
  delay_20ms: {delay_periods: 5}
  noise_off: {noise_scale: 0.0}
  noise_x3: {noise_scale: 3.0}
  jac_plant_+50: {jacobian_error: 0.5, jacobian_placement: plant}
  jac_ctrl_+50: {jacobian_error: 0.5, jacobian_placement: controller}
  jac_ctrl_-30: {jacobian_error: -0.3, jacobian_placement: controller}
  jac_ctrl_obs_+50: {jacobian_error: 0.5, jacobian_placement: controller,
                     jacobian_observer: true}
  jac_both_+50: {jacobian_error: 0.5, jacobian_placement: both}
  # several at once, the "realistic" hardware: heavier, more inertia, slower motors, delay
  combined: {mass_error: 0.1, inertia_error: 0.3, motor_time_constant: 0.06, delay_periods: 2,
             noise_scale: 2.0}

paper:                     # Table 2, hardware flight (RMSe per term, m / rad)
  ehgo-rls-di: {x: 0.1664, y: 0.1497, z: 0.1399, psi: 0.0215, total: 0.4776}
  ehgo-fl: {x: 0.2999, y: 0.2130, z: 0.2198, psi: 0.0387, total: 0.7714}
