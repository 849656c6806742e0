# Safety limits for flights against the bundled vehicle in LOCKSTEP on a loaded machine (tests,
# compare): the vehicle only advances when the host gives it CPU, so wall-clock stalls of a few
# hundred ms are not telemetry faults there. Everything else as default.yaml.
geofence:
  radius: 15.0          # m, horizontal distance from home
  altitude_min: 0.2     # m; checked only while tracking (missions may descend to 0.5 m)
  altitude_max: 15.0    # m
tilt_limit: 60.0        # deg, |roll| or |pitch| beyond this -> failsafe (PX4 FD_FAIL_R/P default)
stale:
  cycles: 25            # lockstep: the vehicle clock stops whenever the (shared) host stalls
  hold_time: 1.5        # s; the real-time default is 0.5
link_lost_time: 5.0     # s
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
  reply_timeout: 1.5    # s; lockstep: the vehicle answers only when the host gives it CPU
  max_loss: 0.40        # fraction lost over the window -> failsafe (10 % each way loses ~19 +- 5 %, 30 % each way ~51 %; a 0.5 s host stall adds ~17 %: 0.35 tripped at 37 % on 10 % loss in CI)
