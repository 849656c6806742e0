# Section 6.4's hold / circle / hold with the same shape and timing (hold 15 s, a 2.5 m circle
# with a 20 s period for 40 s, hold 15 s; psi_r = 0) but WITHOUT the 2.5 m jumps of the literal
# formula (see hold_circle_hold.yaml): the circle is placed so that it passes through x_init.
# It starts at x_init heading north (+x), as the paper's circle heads at t = 15 s, so it is the
# paper's circle shifted 2.5 m east (center = x_init + (0, 2.5, 0)). After two full turns it is
# back at x_init at t = 55 s.
# Joins are smooth: the velocity step at 15 s (0 -> 0.785 m/s) and at 55 s (back to 0) and the
# centripetal acceleration (0.247 m/s^2) are removed by quintic blends over the first 3 s of the
# next segment, so position, velocity and acceleration are continuous everywhere. Price of the
# blend: while it lasts the reference speed peaks at 1.16 m/s (the circle's own is 0.785) and
# its acceleration at 1.03 m/s^2. At t = 0 the yaw blends from the heading where tracking
# started to psi_r = 0 over the same 3 s.
name: hold_circle_hold_smooth
description: "Section 6.4 shape without the jumps: circle through x_init, quintic-blended joins"
frame: relative
start_altitude: 5.0        # m above home (NED z = -5)
joins: smooth
blend: 3.0                 # s
segments:
  - name: hold
    type: hold
    duration: 15.0
    position: [0.0, 0.0, 0.0]
    yaw: 0.0
  - name: circle
    type: circle
    duration: 40.0
    radius: 2.5
    period: 20.0
    direction: cw
    phase: 3pi/2             # start on the circle where the paper's does (heading north)
    yaw: 0.0
  - name: hold_end
    type: hold
    duration: 15.0           # holds where the circle ended: x_init
    yaw: 0.0
