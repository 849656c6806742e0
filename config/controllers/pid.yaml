# "pid" baseline (offboard/control/pid.py): the PX4-style cascade a user would otherwise fly,
# position P -> velocity PID -> attitude P -> body-rate PID. PX4 parameter names and PX4 v1.14
# default values (not tuned for this airframe: this is the stock-PX4 reference point).
# MPC_THR_HOVER is omitted on purpose: it defaults to the airframe's m g / (4 f_max).
# Rate gains are PX4-normalised torque per rad/s (1 unit = the largest torque at hover,
# offboard.allocation.Normalizer); angles (MPC_TILTMAX_AIR, MC_*RATE_MAX) are degrees as in PX4.
name: pid
source: "PX4 v1.14 defaults (mc_pos_control, mc_att_control, mc_rate_control parameters)"
params:
  MPC_XY_P: 0.95
  MPC_Z_P: 1.0
  MPC_XY_VEL_P_ACC: 1.8
  MPC_XY_VEL_I_ACC: 0.4
  MPC_XY_VEL_D_ACC: 0.2
  MPC_Z_VEL_P_ACC: 4.0
  MPC_Z_VEL_I_ACC: 2.0
  MPC_Z_VEL_D_ACC: 0.0
  MPC_XY_VEL_MAX: 12.0
  MPC_Z_VEL_MAX_UP: 3.0
  MPC_Z_VEL_MAX_DN: 1.5
  MPC_TILTMAX_AIR: 45.0
  MPC_THR_MIN: 0.12
  MPC_THR_MAX: 1.0
  MPC_THR_XY_MARG: 0.3
  MPC_ACC_DECOUPLE: 1        # tilt from horizontal acceleration against g only (PX4 default)
  MC_ROLL_P: 6.5
  MC_PITCH_P: 6.5
  MC_YAW_P: 2.8
  MC_YAW_WEIGHT: 0.4
  MC_ROLLRATE_MAX: 220.0
  MC_PITCHRATE_MAX: 220.0
  MC_YAWRATE_MAX: 200.0
  MC_ROLLRATE_P: 0.15
  MC_ROLLRATE_I: 0.2
  MC_ROLLRATE_D: 0.003
  MC_ROLLRATE_FF: 0.0
  MC_ROLLRATE_K: 1.0
  MC_RR_INT_LIM: 0.3
  MC_PITCHRATE_P: 0.15
  MC_PITCHRATE_I: 0.2
  MC_PITCHRATE_D: 0.003
  MC_PITCHRATE_FF: 0.0
  MC_PITCHRATE_K: 1.0
  MC_PR_INT_LIM: 0.3
  MC_YAWRATE_P: 0.2
  MC_YAWRATE_I: 0.1
  MC_YAWRATE_D: 0.0
  MC_YAWRATE_FF: 0.0
  MC_YAWRATE_K: 1.0
  MC_YR_INT_LIM: 0.3
estimator:
  # used only when Measurement.velocity / body_rates are absent (position + attitude telemetry)
  velocity_cutoff: 10.0   # Hz, low-pass on the position backward difference
  rate_cutoff: 30.0       # Hz, low-pass on the Euler-angle backward difference
