# Calm air and ideal sensors like default.yaml, but the plant flies four rotors with their motor
# lag (airframe rotor.time_constant) and thrust limits: the vehicle an identification flight
# (missions/identify.yaml, offboard identify) measures.
name: rotors
source: "calm reference environment (not from the paper)"
wind:
  mean_speed: 0.0      # m/s, W20 of MIL-F-8785C
  direction_deg: 0.0   # where the wind comes FROM, deg clockwise from north
  gusts: false
  seed: 0
disturbances:
  kind: none           # none | paper_sinusoid | constant
perturbation: [0.0, 0.0, 0.0]   # added to the true B_d diagonal, 1/(kg m^2)
rotor_level: true
motor_lag: true
ground_contact: true
noise:
  position: 0.0        # m
  euler: 0.0           # rad
  velocity: 0.0        # m/s
  body_rates: 0.0      # rad/s
