# Section 5 of the paper: f_r = [5 sin t, 5 cos t, 5 sin t] (NED, absolute), psi_d = 0.
# Written as the per-axis sinusoid offset + A sin(w t + phi) with A = 5, w = 1 rad/s,
# phi = (0, pi/2, 0) (cos t = sin(t + pi/2)); velocity and acceleration are the analytic
# derivatives [5 cos t, -5 sin t, 5 cos t] and [-5 sin t, -5 cos t, -5 sin t].
#
# Duration: the paper does not state it. We use 20 s: a bit more than three periods of the
# 2 pi s reference, long enough that the EHGO peaking at the start (Fig. 3, first ~0.1 s) is a
# small part of the RMSe window while the stiff continuous-time reproduction (eps3 = 1e-4)
# stays well inside its time budget. Say which window you compute the RMSe over.
#
# This is an offline-simulation reference: z = 5 sin t goes 5 m below the NED origin, so do
# not fly it on a vehicle that starts on the ground at the origin.
name: paper_sim
description: "Section 5: [5 sin t, 5 cos t, 5 sin t] NED, psi 0, absolute, 20 s (offline only)"
frame: absolute
start_altitude: 0.0        # not used offline; the paper's sim starts at (1, 1, 1) in the air
joins: exact
segments:
  - name: sinusoid
    type: sinusoid
    duration: 20.0
    amplitude: [5.0, 5.0, 5.0]
    frequency: [1.0, 1.0, 1.0]   # rad/s
    phase: [0.0, pi/2, 0.0]      # rad
    offset: [0.0, 0.0, 0.0]
    clock: mission
    yaw: 0.0
