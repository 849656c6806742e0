# Like the paper's outdoor test (Section 6.4): mean wind 3.2 m/s with Dryden gusts, flown through
# the rotors with thrust limits and motor lag, and sensor noise of a PX4 EKF-class estimate.
name: windy
source: "Lee et al., Section 6.4 (3.2 m/s average wind); noise levels assumed"
wind:
  mean_speed: 3.2
  direction_deg: 270.0   # from the west (assumed; the paper gives no direction)
  gusts: true
  seed: 0
  altitude: 5.0          # m, for the Dryden scale lengths
disturbances:
  kind: none
perturbation: [0.0, 0.0, 0.0]
rotor_level: true
motor_lag: true
ground_contact: true
noise:
  position: 0.01         # m (assumed GPS/baro-fused EKF output jitter)
  euler: 0.002           # rad
  velocity: 0.02         # m/s
  body_rates: 0.005      # rad/s
