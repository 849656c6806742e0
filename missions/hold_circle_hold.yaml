# Section 6.4 of the paper, LITERALLY (Lee, Seo, Lee, Boss, Choi):
#   0 <= t < 15:   x_r = x_init, y_r = y_init, z_r = z_init, psi_r = 0
#   15 <= t < 55:  x_r = x_init + 2.5 cos(pi t / 10), y_r = y_init + 2.5 sin(pi t / 10),
#                  z_r = z_init, psi_r = 0          (t = mission time, so `clock: mission`)
#   t >= 55:       x_r = x_init, y_r = y_init, z_r = z_init, psi_r = 0   (until 70 s here)
# x_init is where tracking starts (relative frame: the app calls Mission.with_origin(x_init)).
# The reference velocity and acceleration of the circle are its analytic derivatives
# (2.5 pi/10 = 0.785 m/s along the circle, 2.5 (pi/10)^2 = 0.247 m/s^2 towards the centre).
#
# NOTE: taken as printed, this reference JUMPS. At t = 15 s the circle formula gives
# x_init + 2.5 cos(1.5 pi) = x_init and y_init + 2.5 sin(1.5 pi) = y_init - 2.5: a 2.5 m step
# in y (and a velocity step of 0.785 m/s in x). At t = 55 s it is again at (x_init, y_init - 2.5)
# and the final hold steps back to (x_init, y_init). `joins: exact` keeps both steps on purpose
# (it is what the paper's RMSe was computed against). hold_circle_hold_smooth.yaml flies the
# same shape without them.
name: hold_circle_hold
description: "Section 6.4 literal: hold 15 s, circle r 2.5 m T 20 s for 40 s (2.5 m jumps at 15/55 s), hold 15 s"
frame: relative
start_altitude: 5.0        # m above home for the takeoff before tracking (NED z = -5)
joins: exact
segments:
  - name: hold
    type: hold
    duration: 15.0
    position: [0.0, 0.0, 0.0]
    yaw: 0.0
  - name: circle
    type: circle
    duration: 40.0
    center: [0.0, 0.0, 0.0]  # the circle is centred on x_init (the paper's formula)
    radius: 2.5
    period: 20.0             # pi t / 10 = 2 pi t / 20
    direction: cw            # cos, sin: north -> east
    phase: 0.0
    clock: mission           # the formula is written in mission time t, not t - 15
    yaw: 0.0
  - name: hold_end
    type: hold
    duration: 15.0           # 55 -> 70 s (the paper gives no end time; 70 s = a 15 s hold, as at the start)
    position: [0.0, 0.0, 0.0]
    yaw: 0.0
