# "pid" baseline with PX4's speed and tilt limits opened up, for aggressive references such as
# the paper's Section 5 sinusoid [5 sin t, 5 cos t, 5 sin t] (peaks: 5 m/s vertical, 7 m/s
# horizontal, with sigma_X = -3 sin 2t on top). Stock PX4 limits (pid.yaml) clamp the vertical
# speed at 3 m/s up / 1.5 m/s down, so the cascade cannot follow that reference at all.
# Use: offboard simulate --mission paper_sim --controller pid --gains pid_agile
name: pid
source: "pid.yaml (PX4 v1.14 defaults) with velocity and tilt limits raised, tilt coupled to a_z"
extends: pid
params:
  MPC_XY_VEL_MAX: 20.0
  MPC_Z_VEL_MAX_UP: 10.0
  MPC_Z_VEL_MAX_DN: 10.0
  MPC_TILTMAX_AIR: 70.0
  MPC_ACC_DECOUPLE: 0        # tilt against g - a_z: the reference's 5 m/s^2 vertical swings
                             # would otherwise cost half the horizontal acceleration
