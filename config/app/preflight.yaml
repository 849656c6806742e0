# Preflight check thresholds (offboard/app/preflight.py, `offboard check`). Parameter meanings and
# enum values are PX4 main 2026-03 (the PX4 SITL we run): commander_params.c, failsafe.cpp,
# geofence_params.c, lib/battery/module.yaml. Fractions are 0..1, times s, voltages V.
offboard_loss:
  max_timeout: 1.5          # s; COM_OF_LOSS_T above this is FAIL (PX4 default 1.0; 5 s flies stale setpoints 5 s)
                            # and it must exceed the app's stale.hold_time (safety file), so the app acts first
battery:
  min_remaining: 0.30       # below this (or below PX4's BAT_LOW_THR, whichever is higher): FAIL
  warn_remaining: 0.50      # below this: WARN (a first flight starts on a full pack)
  min_cell_voltage: 3.70    # V per cell (voltage / BAT1_N_CELLS): below is FAIL (a LiPo at rest)
stream_margin: 1.2          # WARN when a stream delivers less than this x its lowest usable rate
sample_time: 2.0            # s over which stream rates and link round trips are measured (also lets PX4's arming checks settle after a boot or a new joystick)
settle_time: 0.5            # s after asking for the rates before counting (PX4 applies them at once; the first samples are old ones)
arm_wait: 10.0              # s to wait for PX4's arming checks to pass before refusing (they can fail for a few s after boot, an estimator reset or a lost joystick)
request_hz: 250.0           # telemetry rate asked for, Hz (what `fly` asks for)
round_trip:                 # TIMESYNC round trip (offboard/app/link/probe.py), median over sample_time
  warn_ms: 40.0             # the attitude loop was tested with 20 ms each way (README, fault campaign)
  fail_ms: 100.0            # 50 ms each way: 2.5x the delay where the offline stand-in diverged
hover_thrust:               # airframe's m g / (4 f_max) against PX4's MPC_THR_HOVER / ATTITUDE_TARGET.thrust
  warn: 0.10                # relative difference |px4 - airframe| / airframe
  fail: 0.25
  hover_speed: 0.3          # m/s; in the air and slower than this counts as hovering (then thrust is measured)
