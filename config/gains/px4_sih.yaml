# EHGO-RLS-DI / EHGO-FL gains for flying PX4 (v1.14+, rates output) on PX4's SIH quadrotor
# (config/airframes/px4_sih.yaml). The paper's hardware set (paper_hw) with these changes, each
# forced by what PX4 and this vehicle are (1-3) or by what the paper's gains leave unused (4):
#
# 1. Observer. PX4's EKF velocity wanders away from both the time derivative of its own position
#    estimate and the ground truth, while its position estimate is smooth and its gyro rates are
#    clean. Velocity feedback from the EKF (paper_hw_ekf) turns that wander into position wander:
#    even with SIH's IMU noise told to EKF2 (config/sim/px4_sitl.yaml) a velocity-output
#    observer held 0.04-0.08 m in a hover where this one holds 0.02-0.04 (SITL, 2026-12-17). So
#    x, y, z use the paper's own output feedback: the third-order EHGO (3) from position alone
#    (velocity and disturbance estimated), poles at -8 1/s (triple; (s + 8)^3 = s^3 + 24 s^2 +
#    192 s + 512 scaled by eps3: alpha_i = c_i eps3^i), twice the translational loop's fastest
#    pole (4) so the output feedback keeps the state-feedback behaviour. phi, theta, psi observe
#    (rate, sigma_Theta) from the gyro rates (velocity output), poles (s + 50)(s + 5): the rate
#    estimate fast, sigma_Theta at 5 1/s. A disturbance observer faster than the lags it cannot
#    model (50 ms motors; on yaw also PX4's 80 ms torque filter) closes a high-gain loop around
#    them: with (s + 20)^2 SITL flew a 0.64 s yaw limit cycle, torque saturated both ways.
# 2. rate_lookahead from PX4's own rate loop (README, "Rates output"): t_r = (I + K D S) / (K P S)
#    with MC_*RATE_P/D/K and S the N m per unit of PX4-normalised torque that PX4's control
#    allocator gives this airframe (offboard.allocation.px4_torque_scale: 2 sqrt(2) f_max d = 2.83
#    N m roll/pitch, 4 c f_max = 0.4 N m yaw). PX4 defaults P 0.15 / D 0.003 (roll, pitch), P 0.2
#    (yaw): (0.025 + 0.0085) / 0.424 = 0.079 s, 0.03 / 0.08 = 0.375 s. `offboard fly` recomputes
#    these from the parameters the autopilot reports (MC_*RATE_*) and says so in events.txt.
# 3. Yaw gains. PX4 low-passes the yaw torque (MC_YAW_TQ_CUTOFF = 2 Hz: 80 ms) on top of the
#    50 ms motor lag. The paper's (10) k_psi1 = 61.7, k_psi2 = 22.2 has no phase margin through
#    those lags (loop L = (k2 s + k1) / (s^2 (1 + 0.08 s)(1 + 0.05 s)) with 10 ms latency: gain
#    margin -2.9 dB): SITL flew a +-0.08 rad, 0.6 s yaw limit cycle with the torque saturated both
#    ways. (s + 2.5)^2 (k_psi1 = 6.25, k_psi2 = 5; k1 = 6.25 eps1^2, k2 = 5 eps1) gives 39 deg phase
#    margin and 12 dB gain margin.
# 4. Translational (12) (s + 2)(s + 4) on x, y and z (k1 = 8, k2 = 6) instead of the paper's
#    (s + 1)(s + 4) (x, y) and (s + 0.74)(s + 6.76) (z): the paper's slow poles make every
#    position error decay with a 1-1.35 s time constant, far slower than this vehicle (2:1
#    thrust to weight, 50 ms motors) can move; the fast pole stays where the paper put it.
#    max_tilt 0.785 rad = PX4's own MPC_TILTMAX_AIR default (45 deg; in offboard rates PX4
#    applies no tilt limit of its own).
# 5. Roll and pitch keep the paper's (10) s^2 + 22.2 s + 61.7. A faster-looking (s + 8)^2
#    (k1 2.0736, k2 2.88) tracked a little better in calm air but lost delay tolerance: offline
#    (`offboard.simulate`, Scenario(delay_periods=8), 32 ms) it diverged where the paper's
#    gains fly 0.094, and on PX4 SITL 10 % loss + 20 +- 10 ms cost +111 % against +30 % with
#    the paper's (`offboard campaign --vehicle px4 --faults clean,loss10 --gains G`); it also
#    swung yaw 0.2 rad in the literal mission's jumps. Faster still, (s + 10)^2 .. (s + 12)^2,
#    saturates the rotors in a 2.5 m jump (z sags).
#    How it was chosen (offline, `offboard simulate --airframe px4_sih --output rotors`, calm
#    air, total RMSe literal / smooth / figure_eight / square; then PX4 SITL):
#      the paper's (px4_sih_paper)                          0.501 / 0.111 / 0.221 / 0.137
#      this file: (s + 2)(s + 4), 45 deg, (s + 8)^3 observer 0.423 / 0.043 / 0.087 / 0.059
#      with (s + 8)^2 roll/pitch                            0.416 / 0.037 / 0.075 / 0.050
#      with (s + 12)^2 roll/pitch                           0.514 / 0.033 / 0.068 / 0.044
#      (s + 3)(s + 4), (s + 12)^2, (s + 10)^3 observer      2.025 (z 1.26: rotors saturate)
#    The hold/circle/hold missions and the link-fault mission took part in that choice;
#    figure_eight and square were flown on PX4 SITL only afterwards, as the check (README).
# Nothing else: eps1, eps2, P0 and the DI form are the paper's.
extends: paper_hw
name: px4_sih
source: "paper_hw (Lee et al., Section 6.4) with a position-output translational EHGO, a gyro-output rotational EHGO, PX4's rate-loop lookahead, (s + 2)(s + 4) x/y/z and PX4's 45 deg tilt limit (derivation above)"
observer:
  order: {translational: 3, rotational: 2}
  output: {translational: position, rotational: velocity}
  translational: [0.0288, 2.7648e-4, 8.84736e-7]   # (s + 8)^3 with eps3 = 0.0012
  rotational: [0.066, 3.6e-4]                  # (s + 50)(s + 5) with eps3 = 0.0012
translational:
  k1: [8, 8, 8]               # (s + 2)(s + 4), 1/s^2
  k2: [6, 6, 6]               # 1/s
  max_tilt: 0.785             # rad, PX4's MPC_TILTMAX_AIR default (45 deg)
rotational:
  yaw: {k1: 0.2025, k2: 0.9}  # (s + 2.5)^2; roll and pitch: the paper's k1 = 2, k2 = 4
rate_lookahead: [0.079, 0.079, 0.375]
saturation:
  # Not in the paper: the torque applied (and fed to the observer) is clamped to what the rotors
  # give at hover (1.96 N m roll/pitch, 0.20 N m yaw here). Without it the EHGO books the missing
  # torque as disturbance and winds up: the first SITL flight grew a yaw oscillation to 8 N m of
  # command and a 62 deg tilt within 4 s.
  torque: airframe
