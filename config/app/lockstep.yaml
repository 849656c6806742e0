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
