# The link-fault campaign's mission (offboard campaign): short enough to fly once per fault
# (~19 s tracking, ~35 s with takeoff and landing), with a line in both directions so a fault
# injected at mission time 5 s hits the vehicle while it is moving at 1 m/s.
name: linkfault
description: "hold 3 s, 4 m north and back at 1 m/s (2 s hover between), hold 3 s"
frame: relative
start_altitude: 3.0
segments:
  - {type: hold, duration: 3.0}
  - {name: north, type: line, by: [4.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 2.0}
  - {name: south, type: line, by: [-4.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 3.0}
