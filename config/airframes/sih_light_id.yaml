# Identified by `offboard identify` from PX4 SITL (SIH: SIH_MASS 0.6, SIH_IXX/IYY 0.008, SIH_IZZ 0.014, SIH_T_MAX 4, SIH_Q_MAX 0.06, SIH_L_ROLL/PITCH 0.12, SIH_T_TAU 0.03) px4-3-2026-12-20-17_30_32.ulg
# window 19.16-44.97 s vehicle time (25.8 s); models and fits: offboard/identify/fit.py; errors are delete-one-block jackknife (8 blocks).
#
# Measured (value +- standard error, relative error, r^2 of the fit):
#   roll  authority a = 174.7 +- 4.324 rad/s^2 per unit normalised torque (2.5 %, r^2 0.69, peak rate 1.79 rad/s); motor lag 0.0246 +- 0.0033 s, delay 0.0060 +- 0.0059 s
#   pitch authority a = 172.4 +- 1.789 rad/s^2 per unit normalised torque (1.0 %, r^2 0.89, peak rate 2.17 rad/s); motor lag 0.0278 +- 0.0016 s, delay 0.0044 +- 0.0017 s
#   yaw   authority a = 17.3 +- 0.06314 rad/s^2 per unit normalised torque (0.4 %, r^2 0.82, peak rate 0.84 rad/s); motor lag 0.0293 +- 0.0007 s, delay 0.0000 +- 0.0011 s
#   thrust F/m = 6.503 +- 0.2204 m/s^2 per rotor at full command (3.4 %, r^2 0.86, collective std 0.035); curvature THR_MDL_FAC -0.042 +- 0.058
#   hover thrust g / (4 F/m) = 0.3771 +- 0.0129; PX4's own hover-thrust estimate in the window 0.3689
#   motor time constant 0.0289 +- 0.0019 s, delay 0.0015 +- 0.0025 s (the three axes combined, 1/sigma^2 weights)
#   drag along body z D/m = 0.845 +- 0.167 1/s
#
# Given, not measured: mass 0.6 kg (--mass); arm 0.12 m (--arm); Izz = Ixx + Iyy (assumed; only 4 c F / Izz is identified)
# Derived: max_thrust F = m (F/m) = 3.902 N; (PX4 normalisation) Ixx, Iyy = 2 sqrt(2) d F / a = 0.007581, 0.007681 kg m^2; yaw_coefficient c = a_yaw Izz / (4 F) = 0.01692 m
name: sih_light_id
source: "offboard identify (header above)"
mass: 0.6
inertia: [0.007581, 0.007681, 0.01526]
g: 9.81
arm_length: 0.12
yaw_coefficient: 0.01692
delay: 0.0015                 # s, torque command to rotor response beyond the motor lag
rotor:
  max_thrust: 3.902
  min_thrust: 0.0
  time_constant: 0.0289
drag:
  linear: [0.507, 0.507, 0.507]   # N s/m, body z fitted, taken for all axes
  quadratic: [0.0, 0.0, 0.0]
