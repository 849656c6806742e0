# The simplest full flight under the offboard controller: from the app's 1 m takeoff, climb to
# 3 m above home, hover 10 s, descend to 0.5 m. Altitudes are metres above home (home is taken
# to be start_altitude below where tracking starts). The descent stops 0.5 m up on purpose: the
# final touchdown and disarm are the autopilot's AUTO.LAND, which the app commands after the
# mission (a position controller pressing into the ground is not a landing detector).
name: takeoff_hold_land
description: "climb 1 -> 3 m at 0.5 m/s, hover 10 s, descend to 0.5 m at 0.3 m/s"
frame: relative
start_altitude: 1.0
segments:
  - {type: hold, duration: 2.0}
  - {type: takeoff, altitude: 3.0, speed: 0.5, accel: 0.3}
  - {type: hold, duration: 10.0}
  - {type: land, altitude: 0.5, speed: 0.3, accel: 0.3, duration: 12.0}
