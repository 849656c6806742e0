# PX4 parameters the app sets on PX4 SITL (SIH) at every start (offboard/px4_sitl.py), through
# PX4's own PX4_PARAM_<NAME> environment variables, which rcS applies after the airframe and
# before EKF2 starts. Not for a real vehicle: these describe SIH's simulated sensors.
#
# Why: SIH corrupts its IMU, once armed, with white noise of accel (0.5, 1.7, 1.4) m/s^2 and
# gyro (0.14, 0.07, 0.03) rad/s per sample, and its magnetometer with (0.02, 0.02, 0.03) G
# (PX4 source: simulator_sih/sih.cpp, sensor_mag_sim/SensorMagSim.cpp). EKF2's defaults assume
# 0.35 m/s^2, 0.015 rad/s and 0.05 G: told the IMU is 3-9x better than it is, EKF2 lets GNSS
# corrections leak into tilt, velocity, accel bias and heading. Measured (ULog estimate vs
# ground truth, hold_circle_hold_smooth, offboard phase): EKF defaults: heading 3.7-10.8 deg
# rms, horizontal position 0.34-0.41 m; with these: heading 2.2-2.6 deg, position 0.21 m.
# Values: each noise's rms over the three axes, within EKF2's parameter limits (EKF2_ACC_NOISE
# max 1.0 < 1.30).
params:
  EKF2_GYR_NOISE: 0.09    # rad/s, rms of SIH's (0.14, 0.07, 0.03) (default 0.015)
  EKF2_ACC_NOISE: 1.0     # m/s^2, rms of (0.5, 1.7, 1.4) is 1.30, EKF2's maximum (default 0.35)
  EKF2_MAG_NOISE: 0.02    # gauss, SIH's magnetometer noise (default 0.05)
