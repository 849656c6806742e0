# Designed by `offboard gains design --airframe sih_heavy_id` (rule: offboard/gains_design.py, the derivation of config/gains/px4_sih.yaml as code).
# Airframe: m 2.4 kg, 4 F = 35.98 N: T/W 1.528; motor lag 0.08077 s; measured delay 0.0019 s, 0.0 ms beyond SIH's 4 ms; yaw torque filter 0.0796 s (2 Hz).
# 1. max_tilt = min(45 deg, acos(1 / (0.8 T/W)) = 35.1 deg) = 35.1 deg
# 2. roll/pitch: paper's (10) x lam = 0.9: gain margin 6.1 dB (>= 6) through 0.08077 s at 20.0 ms
# 3. yaw: (s + 2)^2: gain margin 12.5 dB (>= 12) through (0.08077, 0.0796) s at 10.0 ms
# 4. x, y: a = g tan(tilt) = 6.902 m/s^2 (PX4 SIH quad 9.802), s = min(lam, sqrt(a / a0)) = 0.83: (s + 1.66)(s + 3.32); z: a = g (0.8 T/W - 1) = 2.185 (6.190), s = 0.59: (s + 1.18)(s + 2.36)
# 5. observers: (s + 6.64)^3 translational; (s + 30.95)(s + 3.095) rotational (q = min(5, 0.25 / tau))
# 6. rate_lookahead from PX4's default rate gains: (0.0978, 0.0974, 1.25) s from MC_*RATE_P/D/K; gain margin (6.13, 6.13, 11.1) dB through lags roll/pitch (0.0808) s, yaw (0.0808, 0.0796) s and 0.02 s latency; all >= 6 dB, kept: t_r (0.0978, 0.0974, 1.25) s
extends: paper_hw
name: sih_heavy_id
source: "offboard gains design --airframe sih_heavy_id (rule and numbers above)"
observer:
  order: {translational: 3, rotational: 2}
  output: {translational: position, rotational: velocity}
  translational: [0.023904, 0.000190467, 5.05881e-07]  # (s + 6.64)^3, eps3 0.0012
  rotational: [0.0408568, 0.000137957]   # (s + 30.95)(s + 3.095)
translational:
  k1: [5.5112, 5.5112, 2.7848]   # x, y / z: (s + 1.66)(s + 3.32), (s + 1.18)(s + 2.36), 1/s^2
  k2: [4.98, 4.98, 3.54]   # 1/s
  max_tilt: 0.6131
rotational:
  k1: 1.62                 # paper's (10) time-scaled by 0.9
  k2: 3.6
  yaw: {k1: 0.1296, k2: 0.72}   # (s + 2)^2
rate_lookahead: [0.098, 0.097, 1.255]
saturation:
  torque: airframe
