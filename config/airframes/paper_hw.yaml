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
