# Safety limits of the offboard app (offboard/app/safety.py). Altitudes are above home, m, positive up.
geofence:
  radius: 15.0          # m, horizontal distance from home
  altitude_min: 0.2     # m; checked only while tracking (missions may descend to 0.5 m)
  altitude_max: 15.0    # m
tilt_limit: 60.0        # deg, |roll| or |pitch| beyond this -> failsafe (PX4 FD_FAIL_R/P default)
stale:
  cycles: 5             # telemetry older than this many 4 ms cycles is stale: hold last command
  hold_time: 0.5        # s of stale telemetry before leaving offboard (-> Hold); < PX4 COM_OF_LOSS_T (1 s)
link_lost_time: 3.0     # s without any telemetry: the autopilot's own failsafe owns the vehicle
land_on_failsafe: true  # after leaving offboard to Hold: land and disarm
takeoff_timeout: 30.0   # s to reach the mission start altitude
land_timeout: 60.0      # s to land and disarm at the end
prestream_time: 1.5     # s of setpoints before offboard start (PX4 needs > 1 s)
following:              # the vehicle follows our setpoints (offboard/app/safety.py FollowCheck), while tracking
  attitude_error: 12.0  # deg, low-pass filtered |commanded - measured| roll or pitch (normal: <= 3.3 held 1 s)
  filter_time: 0.3      # s, time constant of that low-pass
  hold_time: 1.0        # s above attitude_error -> failsafe "vehicle not following setpoints"
  mode_time: 2.0        # s tracking while the autopilot reports a mode other than OFFBOARD (PX4 heartbeat 1 Hz)
  yaw_error: 30.0       # deg, low-pass filtered |commanded - measured| heading, same filter and hold_time (normal: <= 2.6 held 1 s, PX4 SITL literal mission)
link_quality:           # round trips to the autopilot (TIMESYNC, offboard/app/link/probe.py), any phase of the loop
  probe_rate: 20.0      # Hz (0: off)
  window: 3.0           # s of probes judged together
  reply_timeout: 1.0    # s without an answer: that probe is lost (a late answer is not a lost one: a CI host stall of 0.3-0.5 s put 10 % each way at 42 % with 0.5 s)
  max_loss: 0.40        # fraction lost over the window -> failsafe (10 % each way loses ~19 +- 5 %, 30 % each way ~51 %; a host stall longer than reply_timeout adds its share: 0.35 tripped at 37 % on 10 % loss in CI)
battery:                # BATTERY_STATUS, while the app flies (offboard/app/safety.py BatteryCheck)
  min_remaining: 20.0   # %, below this for hold_time -> end the mission the app's way (above PX4's BAT_LOW_THR 15 %)
  min_voltage: 0.0      # V, 0: off (set it for your pack: e.g. 3.5 V x cells)
  hold_time: 2.0        # s below a limit before acting (the reading dips under load)
