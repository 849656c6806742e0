# System identification flight for `offboard identify` (offboard/identify/): a hover at 2.5 m
# with small doublets and one chirp on each body-rate axis and doublets on the collective
# thrust, 46 s of tracking. The chirps (2 -> 12 Hz over 5 s, 1 rad/s; yaw 1 -> 8 Hz, 1.5 rad/s)
# carry most of what tells the motor lag from the delay: the doublets alone left the lag to a
# few 0.15 s pulses against the gyro noise (issue 17). A 2 Hz chirp tilts by at most
# 1 / (2 pi 2) = 0.08 rad per half cycle (5 deg).
# A doublet (+a for `width` s, -a for `width` s) has no net rate integral, so each one tilts the
# vehicle by at most a * width (1.5 rad/s x 0.15 s = 0.23 rad = 13 deg) and brings it back; the
# controller holds position meanwhile. Thrust steps of +-25 % move the vehicle about 0.2 m
# vertically (the z loop pulls it back). On PX4 set SDLOG_PROFILE to include bit 3 ("system
# identification", e.g. 9): PX4's default profile logs vehicle_torque_setpoint at 50 Hz and
# actuator_motors at 10 Hz, too coarse for a 50 ms motor lag (`offboard identify` says so).
name: identify
description: "hover 2.5 m: 4 doublets and a chirp each on roll, pitch, yaw rate, 4 thrust doublets"
frame: relative
start_altitude: 2.5
segments:
  - {type: hold, duration: 3.0}
  - {type: excite, name: roll, axis: roll, amplitude: 1.5, width: 0.15, count: 4, gap: 1.0}
  - {type: excite, name: pitch, axis: pitch, amplitude: 1.5, width: 0.15, count: 4, gap: 1.0}
  - {type: excite, name: yaw, axis: yaw, amplitude: 1.5, width: 0.25, count: 4, gap: 1.0}
  - {type: excite, name: roll_chirp, axis: roll, shape: chirp, amplitude: 1.0, f0: 2.0, f1: 12.0,
     width: 5.0, count: 1, gap: 1.0}
  - {type: excite, name: pitch_chirp, axis: pitch, shape: chirp, amplitude: 1.0, f0: 2.0,
     f1: 12.0, width: 5.0, count: 1, gap: 1.0}
  - {type: excite, name: yaw_chirp, axis: yaw, shape: chirp, amplitude: 1.5, f0: 1.0, f1: 8.0,
     width: 5.0, count: 1, gap: 1.0}
  - {type: excite, name: thrust, axis: thrust, amplitude: 0.25, width: 0.3, count: 4, gap: 1.0}
  - {type: hold, duration: 2.0}
