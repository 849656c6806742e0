# Identified by `offboard identify` from PX4 SITL (SIH: PX4 defaults: SIH_MASS 1, SIH_IXX/IYY 0.025, SIH_IZZ 0.03, SIH_T_MAX 5, SIH_Q_MAX 0.1, SIH_L_ROLL/PITCH 0.2, SIH_T_TAU 0.05) px4-3-2026-12-20-17_43_22.ulg
# window 19.57-45.42 s vehicle time (25.9 s); models and fits: offboard/identify/fit.py; errors are delete-one-block jackknife (8 blocks).
#
# Measured (value +- standard error, relative error, r^2 of the fit):
#   roll  authority a = 109.9 +- 2.155 rad/s^2 per unit normalised torque (2.0 %, r^2 0.69, peak rate 2.21 rad/s); motor lag 0.0405 +- 0.0072 s, delay 0.0045 +- 0.0011 s
#   pitch authority a = 111.7 +- 2.285 rad/s^2 per unit normalised torque (2.0 %, r^2 0.89, peak rate 2.37 rad/s); motor lag 0.0443 +- 0.0013 s, delay 0.0038 +- 0.0006 s
#   yaw   authority a = 13.24 +- 0.1347 rad/s^2 per unit normalised torque (1.0 %, r^2 0.84, peak rate 0.86 rad/s); motor lag 0.0461 +- 0.0004 s, delay 0.0029 +- 0.0051 s
#   thrust F/m = 4.985 +- 0.1081 m/s^2 per rotor at full command (2.2 %, r^2 0.82, collective std 0.045); curvature THR_MDL_FAC -0.005 +- 0.047
#   hover thrust g / (4 F/m) = 0.4920 +- 0.0109; PX4's own hover-thrust estimate in the window 0.4921
#   motor time constant 0.0460 +- 0.0023 s, delay 0.0040 +- 0.0007 s (the three axes combined, 1/sigma^2 weights)
#   drag along body z D/m = 0.336 +- 0.209 1/s
#
# Given, not measured: mass 1 kg (--mass); arm 0.2 m (--arm); Izz = Ixx + Iyy (assumed; only 4 c F / Izz is identified)
# Derived: max_thrust F = m (F/m) = 4.985 N; (PX4 normalisation) Ixx, Iyy = 2 sqrt(2) d F / a = 0.02566, 0.02524 kg m^2; yaw_coefficient c = a_yaw Izz / (4 F) = 0.0338 m
name: sih_default_id
source: "offboard identify (header above)"
mass: 1
inertia: [0.02566, 0.02524, 0.05089]
g: 9.81
arm_length: 0.2
yaw_coefficient: 0.0338
delay: 0.0040                 # s, torque command to rotor response beyond the motor lag
rotor:
  max_thrust: 4.985
  min_thrust: 0.0
  time_constant: 0.04597
drag:
  linear: [0.336, 0.336, 0.336]   # N s/m, body z fitted, taken for all axes
  quadratic: [0.0, 0.0, 0.0]
