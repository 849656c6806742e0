# Calm air, ideal sensors, solid ground at z = 0: the environment tests and the vehicle start from.
name: default
source: "calm reference environment (not from the paper)"
wind:
  mean_speed: 0.0      # m/s, W20 of MIL-F-8785C
  direction_deg: 0.0   # where the wind comes FROM, deg clockwise from north
  gusts: false
  seed: 0
disturbances:
  kind: none           # none | paper_sinusoid | constant
perturbation: [0.0, 0.0, 0.0]   # added to the true B_d diagonal, 1/(kg m^2)
rotor_level: false
motor_lag: true
ground_contact: true
noise:
  position: 0.0        # m
  euler: 0.0           # rad
  velocity: 0.0        # m/s
  body_rates: 0.0      # rad/s
