# Sections 6.2-6.3 of the paper (outdoor hardware: Pixhawk 4, 810 kV motors, 10x4.5 props, 3S).
name: paper_hw
source: "Lee et al., Section 6.3: m = 1.164 kg, I = diag(0.0134, 0.0143, 0.0235), d = 0.153 m, c = 0.1"
mass: 1.164
inertia: [0.0134, 0.0143, 0.0235]
g: 9.81
arm_length: 0.153
yaw_coefficient: 0.1
rotor:
  # Not in the paper: ~9 N static thrust per 810 kV motor with a 10x4.5 prop on 3S is typical
  # of published thrust tables for that class (assumption). Hover is then ~32 % throttle.
  max_thrust: 9.0
  min_thrust: 0.0
  time_constant: 0.03            # s, assumed first-order ESC/motor lag
  # PWM polynomial of Section 6.3 as printed (G4 = 9.676e3 looks off by 10^1 for a 1000-2000 us
  # PWM; kept as printed, see offboard/allocation.py).
  pwm: [2.269e-7, -3.5e-3, 2.598e-3, 9.676e3]
drag:
  # Assumed (not in the paper): body drag of a ~1 kg quadrotor, F = -(lin v + quad |v| v).
  linear: [0.10, 0.10, 0.15]
  quadratic: [0.02, 0.02, 0.04]
px4_params:
  # A PX4 flying this airframe, tuned for it (as a PX4 airframe file would set them): PX4's rate
  # loop acts on normalised torque, and PX4's allocator gives this airframe 3.89 N m roll/pitch
  # and 3.6 N m yaw per unit (offboard.allocation.px4_torque_scale) -- 2.2x / 3.2x what the
  # defaults were tuned for (its authority at hover, 1.75 / 1.14 N m). Scaling P, I, D and the
  # integrator limits by 0.4485 (roll, pitch) and 0.3172 (yaw) keeps PX4's default rate loop in
  # N m per rad/s; with the defaults as they are, yaw limit-cycles through PX4's 2 Hz yaw torque
  # filter (+-0.15 rad, measured on the bundled vehicle).
  MC_ROLLRATE_P: 0.0673
  MC_ROLLRATE_I: 0.0897
  MC_ROLLRATE_D: 0.001346
  MC_RR_INT_LIM: 0.1346
  MC_PITCHRATE_P: 0.0673
  MC_PITCHRATE_I: 0.0897
  MC_PITCHRATE_D: 0.001346
  MC_PR_INT_LIM: 0.1346
  MC_YAWRATE_P: 0.0634
  MC_YAWRATE_I: 0.0317
  MC_YR_INT_LIM: 0.0952
