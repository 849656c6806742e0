# Identified by `offboard identify` from PX4 SITL (SIH: SIH_MASS 0.6, SIH_IXX/IYY 0.008, SIH_IZZ 0.014, SIH_T_MAX 4, SIH_Q_MAX 0.06, SIH_L_ROLL/PITCH 0.12, SIH_T_TAU 0.03) px4-3-2026-12-20-17_30_32.ulg
# window 19.16-44.97 s vehicle time (25.8 s); models and fits: offboard/identify/fit.py; errors are delete-one-block jackknife (8 blocks).
#
# Measured (value +- standard error, relative error, r^2 of the fit):
#   roll  authority a = 170.4 +- 1.538 rad/s^2 per unit normalised torque (0.9 %, r^2 0.92, peak rate 1.79 rad/s); motor lag 0.0271 +- 0.0010 s, delay 0.0032 +- 0.0024 s
#   pitch authority a = 171 +- 0.3652 rad/s^2 per unit normalised torque (0.2 %, r^2 0.98, peak rate 2.17 rad/s); motor lag 0.0270 +- 0.0007 s, delay 0.0033 +- 0.0010 s
#   yaw   authority a = 17.18 +- 0.04052 rad/s^2 per unit normalised torque (0.2 %, r^2 0.97, peak rate 0.84 rad/s); motor lag 0.0269 +- 0.0007 s, delay 0.0031 +- 0.0028 s
#   thrust F/m = 6.497 +- 0.221 m/s^2 per rotor at full command (3.4 %, r^2 0.86, collective std 0.035); curvature THR_MDL_FAC -0.044 +- 0.058
#   hover thrust g / (4 F/m) = 0.3775 +- 0.0130; PX4's own hover-thrust estimate in the window 0.3689
#   motor time constant 0.0270 +- 0.0005 s, delay 0.0033 +- 0.0009 s (the three axes combined, 1/sigma^2 weights)
#   drag along body z D/m = 0.858 +- 0.169 1/s
#   gyro low-pass IMU_GYRO_CUTOFF 40 Hz modelled in the rate fits; its 5.6 ms is in each delay
#   rate fits: two-stage least squares on the rate setpoints' lags (0-0.6 s)
#
# Given, not measured: mass 0.6 kg (--mass); arm 0.12 m (--arm); Izz = Ixx + Iyy (assumed; only 4 c F / Izz is identified)
# Derived: max_thrust F = m (F/m) = 3.898 N; (PX4 normalisation) Ixx, Iyy = 2 sqrt(2) d F / a = 0.007765, 0.007735 kg m^2; yaw_coefficient c = a_yaw Izz / (4 F) = 0.01708 m
name: sih_light_id
source: "offboard identify (header above)"
mass: 0.6
inertia: [0.007765, 0.007735, 0.0155]
g: 9.81
arm_length: 0.12
yaw_coefficient: 0.01708
delay: 0.0033                 # s, torque command to rotor response beyond the motor lag
rotor:
  max_thrust: 3.898
  min_thrust: 0.0
  time_constant: 0.02699
drag:
  linear: [0.515, 0.515, 0.515]   # N s/m, body z fitted, taken for all axes
  quadratic: [0.0, 0.0, 0.0]
