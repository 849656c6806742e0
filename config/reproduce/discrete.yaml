# `offboard reproduce discrete`: Section 6.1 of Lee et al. (discrete controller, T = 0.004 s).
# ASSUMED values are marked with the reason; the paper's results are under `paper:`.
gains: paper_discrete      # k = 22 / 6, k1 = 50, k2 = 10, eps = (0.21, 0.03, 0.025), P0 = I
# The literal form of (27) (one DI step per period, P stepped with T/eps2), flown beside.
literal_gains: paper_discrete_literal
# ASSUMED: the vehicle. Section 6.1 does not restate it; like config/gains/paper_discrete.yaml
# we pair it with the Section 5 airframe (Section 6.1 is a numerical simulation, as Section 5).
# A translational step with feedback linearization (12) does not depend on the mass; the DI
# contraction factor (T/eps2) P B_d does depend on I (about 14 here, 10 with paper_hw).
airframe: paper_sim
sim: default               # calm, no disturbance, no noise (Section 6.1 mentions none)
dt: 0.004                  # s, T of Section 6.1
physics_dt: 0.001          # s, plant RK4 step
t_step: 0.5                # s of hover before the reference steps (the controller settles)
t_end: 5.0                 # s recorded after the step
hover_altitude: 5.0        # m above the origin where the step starts
# ASSUMED: which response the times are measured on. The paper does not say. A unit position
# step from hover (reference jumps by 1 m, zero reference velocity/acceleration) on the z axis
# (upwards) is the primary one: rise 0-100 % of s^2 + 6 s + 22 (kz2 = 6, kz1 = 22) is
# (pi - acos(zeta)) / omega_d = 0.628 s exactly, the paper's number, which suggests they used a
# translational unit step and the 0-100 % definition. The x step (through the attitude loop)
# is reported beside it.
steps:
  z: [0.0, 0.0, -1.0]      # m, NED offset of the reference (1 m up)
  x: [1.0, 0.0, 0.0]       # m, 1 m north
settling_band: 0.02        # 2 % band
paper:
  rise_s: 0.628
  peak_s: 0.848
  settling_s: 1.5
