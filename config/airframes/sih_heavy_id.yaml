# Identified by `offboard identify` from PX4 SITL (SIH: SIH_MASS 2.4, SIH_IXX/IYY 0.09, SIH_IZZ 0.15, SIH_T_MAX 9, SIH_Q_MAX 0.15, SIH_L_ROLL/PITCH 0.3, SIH_T_TAU 0.08) px4-3-2026-12-20-17_26_41.ulg
# window 19.61-45.42 s vehicle time (25.8 s); models and fits: offboard/identify/fit.py; errors are delete-one-block jackknife (8 blocks).
#
# Measured (value +- standard error, relative error, r^2 of the fit):
#   roll  authority a = 85.65 +- 1.453 rad/s^2 per unit normalised torque (1.7 %, r^2 0.93, peak rate 1.93 rad/s); motor lag 0.0791 +- 0.0014 s, delay 0.0013 +- 0.0010 s
#   pitch authority a = 86.1 +- 1.948 rad/s^2 per unit normalised torque (2.3 %, r^2 0.98, peak rate 2.29 rad/s); motor lag 0.0812 +- 0.0007 s, delay 0.0031 +- 0.0013 s
#   yaw   authority a = 3.986 +- 0.03176 rad/s^2 per unit normalised torque (0.8 %, r^2 0.86, peak rate 0.65 rad/s); motor lag 0.0756 +- 0.0064 s, delay -0.0027 +- 0.0044 s
#   thrust F/m = 3.748 +- 0.03501 m/s^2 per rotor at full command (0.9 %, r^2 0.92, collective std 0.091); curvature THR_MDL_FAC 0.008 +- 0.037
#   hover thrust g / (4 F/m) = 0.6543 +- 0.0061; PX4's own hover-thrust estimate in the window 0.6560
#   motor time constant 0.0808 +- 0.0023 s, delay 0.0019 +- 0.0024 s (the three axes combined, 1/sigma^2 weights)
#   drag along body z D/m = 0.355 +- 0.0748 1/s
#   gyro low-pass IMU_GYRO_CUTOFF 40 Hz modelled in the rate fits; its 5.6 ms is in each delay
#   rate fits: two-stage least squares on the rate setpoints' lags (0-0.6 s)
#
# Given, not measured: mass 2.4 kg (--mass); arm 0.3 m (--arm); Izz = Ixx + Iyy (assumed; only 4 c F / Izz is identified)
# Derived: max_thrust F = m (F/m) = 8.996 N; (PX4 normalisation) Ixx, Iyy = 2 sqrt(2) d F / a = 0.08912, 0.08866 kg m^2; yaw_coefficient c = a_yaw Izz / (4 F) = 0.01969 m
name: sih_heavy_id
source: "offboard identify (header above)"
mass: 2.4
inertia: [0.08912, 0.08866, 0.1778]
g: 9.81
arm_length: 0.3
yaw_coefficient: 0.01969
delay: 0.0019                 # s, torque command to rotor response beyond the motor lag
rotor:
  max_thrust: 8.996
  min_thrust: 0.0
  time_constant: 0.08077
drag:
  linear: [0.853, 0.853, 0.853]   # N s/m, body z fitted, taken for all axes
  quadratic: [0.0, 0.0, 0.0]
