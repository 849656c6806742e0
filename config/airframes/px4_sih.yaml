# PX4's SIH quadrotor (airframe 10040 sihsim_quadx) as PX4 SITL simulates it: the vehicle of
# ../shared/px4-sitl and of every `make px4_sitl sihsim_quadx`. Each number is the default of a
# SIH_* parameter (read over MAVLink from PX4 main 2026-03; also in the flight's ULog), mapped onto
# our airframe model by reading PX4's src/modules/simulation/simulator_sih/sih.cpp (quad X):
#   thrust  T_B  = -SIH_T_MAX * (u0 + u1 + u2 + u3)          u_i in [0, 1], linear in u
#   torque  Mt_B = (SIH_L_ROLL  * SIH_T_MAX * (-u0 + u1 + u2 - u3),
#                   SIH_L_PITCH * SIH_T_MAX * (+u0 - u1 + u2 - u3),
#                   SIH_Q_MAX * (+u0 + u1 - u2 - u3))
#   drag    Fa_E = -SIH_KDV v_E (earth frame, linear);  Ma_B = -SIH_KDW w_B
#   motor   u_i' = (u_sp - u_i) / SIH_T_TAU
# so: rotor offset d = SIH_L_ROLL = SIH_L_PITCH = 0.2 m along body x and y (the X layout of (28)),
# yaw coefficient c = SIH_Q_MAX / SIH_T_MAX = 0.1 / 5 = 0.02 m, linear drag 1.0 N s/m on every axis,
# no quadratic drag. SIH_KDW (0.025 N m s/rad angular damping) has no field here: it is a torque
# disturbance the EHGO's sigma_Theta absorbs (0.025 / 0.025 = 1 1/s on roll: small beside the
# attitude loop). Collective thrust is linear in PX4's normalised thrust (THR_MDL_FAC = 0, and
# PX4's allocator maps thrust 1 to every motor at 1): u1 = 20 N * thrust, hover at 9.81 / 20 = 0.49
# (PX4's MPC_THR_HOVER default is 0.5; its hover-thrust estimator converges to ~0.49).
name: px4_sih
source: "PX4 SIH sihsim_quadx defaults: SIH_MASS 1.0, SIH_IXX/IYY/IZZ 0.025/0.025/0.030, SIH_T_MAX 5, SIH_Q_MAX 0.1, SIH_L_ROLL/PITCH 0.2, SIH_KDV 1.0, SIH_T_TAU 0.05"
mass: 1.0
inertia: [0.025, 0.025, 0.030]
g: 9.81                         # PX4's CONSTANTS_ONE_G is 9.80665; the 0.02 % difference is noise
arm_length: 0.2
yaw_coefficient: 0.02
rotor:
  max_thrust: 5.0               # SIH_T_MAX, N per rotor
  min_thrust: 0.0
  time_constant: 0.05           # SIH_T_TAU, s
drag:
  linear: [1.0, 1.0, 1.0]       # SIH_KDV, N s/m (SIH applies it in the earth frame; isotropic, so same)
  quadratic: [0.0, 0.0, 0.0]
