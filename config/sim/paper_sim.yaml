# Section 5 of the paper: ideal wrench input, no wind, no ground (z1(0) = 1 m and z_r = 5 sin t
# go below the origin in NED), sigma_X = -3 sin 2t and sigma_Theta = cos t on every axis.
name: paper_sim
source: "Lee et al., Section 5"
wind:
  mean_speed: 0.0
  gusts: false
disturbances:
  kind: paper_sinusoid
# The paper perturbs the input Jacobian by "the same diagonal matrix" but does not give its size;
# this file flies the unperturbed plant, the reproduction sweeps the size (offboard reproduce).
perturbation: [0.0, 0.0, 0.0]
rotor_level: false
motor_lag: false
ground_contact: false
