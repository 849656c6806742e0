# Identified by `offboard identify` from PX4 SITL (SIH: SIH_MASS 2.4, SIH_IXX/IYY 0.09, SIH_IZZ 0.15, SIH_T_MAX 9, SIH_Q_MAX 0.15, SIH_L_ROLL/PITCH 0.3, SIH_T_TAU 0.08) px4-3-2026-12-20-17_26_41.ulg
# window 19.61-45.42 s vehicle time (25.8 s); models and fits: offboard/identify/fit.py; errors are delete-one-block jackknife (8 blocks).
#
# Measured (value +- standard error, relative error, r^2 of the fit):
#   roll  authority a = 84.09 +- 3.148 rad/s^2 per unit normalised torque (3.7 %, r^2 0.68, peak rate 1.93 rad/s); motor lag 0.0751 +- 0.0095 s, delay 0.0028 +- 0.0006 s
#   pitch authority a = 87.87 +- 1.407 rad/s^2 per unit normalised torque (1.6 %, r^2 0.89, peak rate 2.29 rad/s); motor lag 0.0824 +- 0.0025 s, delay 0.0037 +- 0.0006 s
#   yaw   authority a = 4.019 +- 0.01421 rad/s^2 per unit normalised torque (0.4 %, r^2 0.46, peak rate 0.65 rad/s); motor lag 0.0834 +- 0.0036 s, delay 0.0000 +- 0.0000 s
#   thrust F/m = 3.748 +- 0.03572 m/s^2 per rotor at full command (1.0 %, r^2 0.92, collective std 0.091); curvature THR_MDL_FAC 0.007 +- 0.038
#   hover thrust g / (4 F/m) = 0.6543 +- 0.0062; PX4's own hover-thrust estimate in the window 0.6560
#   motor time constant 0.0824 +- 0.0037 s, delay 0.0002 +- 0.0016 s (the three axes combined, 1/sigma^2 weights)
#   drag along body z D/m = 0.346 +- 0.0749 1/s
#
# Given, not measured: mass 2.4 kg (--mass); arm 0.3 m (--arm); Izz = Ixx + Iyy (assumed; only 4 c F / Izz is identified)
# Derived: max_thrust F = m (F/m) = 8.995 N; (PX4 normalisation) Ixx, Iyy = 2 sqrt(2) d F / a = 0.09077, 0.08686 kg m^2; yaw_coefficient c = a_yaw Izz / (4 F) = 0.01984 m
name: sih_heavy_id
source: "offboard identify (header above)"
mass: 2.4
inertia: [0.09077, 0.08686, 0.1776]
g: 9.81
arm_length: 0.3
yaw_coefficient: 0.01984
delay: 0.0002                 # s, torque command to rotor response beyond the motor lag
rotor:
  max_thrust: 8.995
  min_thrust: 0.0
  time_constant: 0.08241
drag:
  linear: [0.83, 0.83, 0.83]   # N s/m, body z fitted, taken for all axes
  quadratic: [0.0, 0.0, 0.0]
