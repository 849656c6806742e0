# px4_sih with the paper's own translational gains and tilt clamp (Section 6.4): what flew PX4
# SITL until 2026-12-17, kept so the paper's gains can be flown on PX4 beside the vehicle's own
# (`offboard fly ... --gains px4_sih_paper`; README, "Flying PX4"). Everything PX4 forces
# (position-output translational EHGO, gyro-output rotational EHGO, PX4's rate lookahead, the
# yaw gains behind PX4's yaw torque filter, the torque clamp) stays as in px4_sih.yaml; the
# translational observer is at -5 1/s, the speed it had beside the paper's 1 rad/s slow pole.
extends: px4_sih
name: px4_sih_paper
source: "px4_sih with paper_hw's translational (12) gains and the 0.6 rad tilt clamp"
observer:
  translational: [0.018, 1.08e-4, 2.16e-7]     # (s + 5)^3 with eps3 = 0.0012
translational:
  k1: [4, 4, 5]               # the paper's kx1, ky1, kz1
  k2: [5, 5, 7.5]             # kx2, ky2, kz2
  max_tilt: 0.6
