# A horizontal figure-eight (lemniscate of Gerono) 6 m long (north-south) and 3 m wide, one
# figure every 20 s, flown twice; it starts and ends at the crossing point, which is where
# tracking started. Peak speed about 1.3 m/s. The joins from and to the hovers are blended
# (quintic, 4 s), so the reference is smooth. Yaw is kept at the starting heading.
name: figure_eight
description: "6 x 3 m figure-eight, 20 s per figure, twice, heading kept"
frame: relative
start_altitude: 3.0
joins: smooth
blend: 4.0
segments:
  - {type: hold, duration: 5.0}
  - {name: eight, type: figure_eight, duration: 40.0, length: 6.0, width: 3.0, period: 20.0}
  - {type: hold, duration: 5.0}
