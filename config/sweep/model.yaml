# The vehicle differing from the controller's model in every way at once (issue 8): random
# samples over mass and inertia error of the model, motor lag, sensor noise, control delay,
# input-Jacobian error in either place and wind; the first 30 s of hold_circle_hold_smooth.
# 4 controllers x 40 samples.
name: model
source: "issue 8 (ranges chosen here, not from the paper)"
mission: hold_circle_hold_smooth
t_end: 30.0
sim: windy
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc, pid]
gains:
  ehgo-rls-di: paper_hw_ekf
  ehgo-fl: paper_hw_ekf
seeds: [7]
random:
  n: 40
  seed: 8
  ranges:
    wind: [0.0, 12.0]                    # m/s
    jacobian_error: [-0.5, 1.0]
    jacobian_placement: [plant, controller]
    mass_error: [-0.3, 0.3]
    inertia_error: [-0.3, 0.3]
    motor_time_constant: [0.01, 0.08]    # s
    noise_scale: [0.0, 4.0]
    delay_periods: [0, 5]                # control periods of 4 ms
