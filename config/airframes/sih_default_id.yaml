# Identified by `offboard identify` from PX4 SITL (SIH: PX4 defaults: SIH_MASS 1, SIH_IXX/IYY 0.025, SIH_IZZ 0.03, SIH_T_MAX 5, SIH_Q_MAX 0.1, SIH_L_ROLL/PITCH 0.2, SIH_T_TAU 0.05) px4-3-2026-12-20-17_43_22.ulg
# window 19.57-45.42 s vehicle time (25.9 s); models and fits: offboard/identify/fit.py; errors are delete-one-block jackknife (8 blocks).
#
# Measured (value +- standard error, relative error, r^2 of the fit):
#   roll  authority a = 113.1 +- 1.179 rad/s^2 per unit normalised torque (1.0 %, r^2 0.93, peak rate 2.21 rad/s); motor lag 0.0469 +- 0.0009 s, delay 0.0031 +- 0.0016 s
#   pitch authority a = 113 +- 0.1614 rad/s^2 per unit normalised torque (0.1 %, r^2 0.98, peak rate 2.37 rad/s); motor lag 0.0469 +- 0.0003 s, delay 0.0031 +- 0.0010 s
#   yaw   authority a = 13.35 +- 0.1468 rad/s^2 per unit normalised torque (1.1 %, r^2 0.97, peak rate 0.86 rad/s); motor lag 0.0465 +- 0.0008 s, delay 0.0030 +- 0.0022 s
#   thrust F/m = 4.985 +- 0.1071 m/s^2 per rotor at full command (2.1 %, r^2 0.82, collective std 0.045); curvature THR_MDL_FAC -0.004 +- 0.046
#   hover thrust g / (4 F/m) = 0.4920 +- 0.0108; PX4's own hover-thrust estimate in the window 0.4921
#   motor time constant 0.0468 +- 0.0003 s, delay 0.0031 +- 0.0008 s (the three axes combined, 1/sigma^2 weights)
#   drag along body z D/m = 0.356 +- 0.214 1/s
#   gyro low-pass IMU_GYRO_CUTOFF 40 Hz modelled in the rate fits; its 5.6 ms is in each delay
#   rate fits: two-stage least squares on the rate setpoints' lags (0-0.6 s)
#
# Given, not measured: mass 1 kg (--mass); arm 0.2 m (--arm); Izz = Ixx + Iyy (assumed; only 4 c F / Izz is identified)
# Derived: max_thrust F = m (F/m) = 4.985 N; (PX4 normalisation) Ixx, Iyy = 2 sqrt(2) d F / a = 0.02492, 0.02497 kg m^2; yaw_coefficient c = a_yaw Izz / (4 F) = 0.03341 m
name: sih_default_id
source: "offboard identify (header above)"
mass: 1
inertia: [0.02492, 0.02497, 0.04989]
g: 9.81
arm_length: 0.2
yaw_coefficient: 0.03341
delay: 0.0031                 # s, torque command to rotor response beyond the motor lag
rotor:
  max_thrust: 4.985
  min_thrust: 0.0
  time_constant: 0.04683
drag:
  linear: [0.356, 0.356, 0.356]   # N s/m, body z fitted, taken for all axes
  quadratic: [0.0, 0.0, 0.0]
