# EHGO-RLS-DI / EHGO-FL gains for flying PX4 (v1.14+, rates output) on PX4's SIH quadrotor
# (config/airframes/px4_sih.yaml). The paper's hardware set (paper_hw) with three changes, each
# forced by what PX4 is, not tuned toward a number:
#
# 1. Observer. PX4's EKF velocity wanders 0.16-0.24 m/s (std) away from both the time derivative
#    of its own position estimate and the ground truth (hover in SITL, ULog), while its position
#    estimate is smooth (~1 cm high-frequency content) and its gyro rates are clean. Velocity
#    feedback from the EKF (paper_hw_ekf) turns that wander into 0.3-0.5 m position wander, the
#    same the PX4 position controller shows. So x, y, z use the paper's own output feedback: the
#    third-order EHGO (3) from position alone (velocity and disturbance estimated), poles at
#    -5 1/s (triple; (s + 5)^3 = s^3 + 15 s^2 + 75 s + 125 scaled by eps3: alpha_i = c_i eps3^i),
#    slow enough that 1 cm of position noise gives ~0.25 m/s^2 in sigma_X. phi, theta, psi observe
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
#    margin and 12 dB gain margin. Roll and pitch keep the paper's gains (30 deg, 12 dB through
#    the motor lag alone).
# 4. Nothing else: translational (12) gains, eps1, eps2, P0 and the DI form are the paper's.
extends: paper_hw
name: px4_sih
source: "paper_hw (Lee et al., Section 6.4) with a position-output translational EHGO, a gyro-output rotational EHGO and PX4's rate-loop lookahead (derivation above)"
observer:
  order: {translational: 3, rotational: 2}
  output: {translational: position, rotational: velocity}
  translational: [0.018, 1.08e-4, 2.16e-7]     # (s + 5)^3 with eps3 = 0.0012
  rotational: [0.066, 3.6e-4]                  # (s + 50)(s + 5) with eps3 = 0.0012
rotational:
  yaw: {k1: 0.2025, k2: 0.9}
rate_lookahead: [0.079, 0.079, 0.375]
saturation:
  # Not in the paper: the torque applied (and fed to the observer) is clamped to what the rotors
  # give at hover (1.96 N m roll/pitch, 0.20 N m yaw here). Without it the EHGO books the missing
  # torque as disturbance and winds up: the first SITL flight grew a yaw oscillation to 8 N m of
  # command and a 62 deg tilt within 4 s.
  torque: airframe
