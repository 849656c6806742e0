# A 4 m square at the altitude where tracking starts: north, east, south, west, with a short
# hover at each corner. Every line is rest-to-rest (quintic speed ramps, 1 m/s cruise, peak
# acceleration 0.8 m/s^2), so the joins are smooth without blending. Yaw: no segment sets it,
# so the vehicle keeps the heading it had when tracking started.
name: square
description: "4 m square, 1 m/s legs, 2 s hover at each corner, heading kept"
frame: relative
start_altitude: 3.0
segments:
  - {type: hold, duration: 3.0}
  - {name: north, type: line, by: [4.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 2.0}
  - {name: east, type: line, by: [0.0, 4.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 2.0}
  - {name: south, type: line, by: [-4.0, 0.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 2.0}
  - {name: west, type: line, by: [0.0, -4.0, 0.0], speed: 1.0, accel: 0.8}
  - {type: hold, duration: 3.0}
