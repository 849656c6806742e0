# Designed by `offboard gains design --airframe sih_light_id` (rule: offboard/gains_design.py, the derivation of config/gains/px4_sih.yaml as code).
# Airframe: m 0.6 kg, 4 F = 15.59 N: T/W 2.649; motor lag 0.02699 s; measured delay 0.0033 s, 0.0 ms beyond SIH's 4 ms; yaw torque filter 0.0796 s (2 Hz).
# 1. max_tilt = min(45 deg, acos(1 / (0.8 T/W)) = 61.8 deg) = 45.0 deg
# 2. roll/pitch: paper's (10) x lam = 1: gain margin 7.1 dB (>= 6) through 0.02699 s at 20.0 ms
# 3. yaw: (s + 3)^2: gain margin 13.5 dB (>= 12) through (0.02699, 0.0796) s at 10.0 ms
# 4. x, y: a = g tan(tilt) = 9.802 m/s^2 (PX4 SIH quad 9.802), s = min(lam, sqrt(a / a0)) = 1: (s + 2)(s + 4); z: a = g (0.8 T/W - 1) = 10.979 (6.190), s = 1: (s + 2)(s + 4)
# 5. observers: (s + 8)^3 translational; (s + 50)(s + 5) rotational (q = min(5, 0.25 / tau))
# 6. rate_lookahead from PX4's default rate gains: (0.0591, 0.059, 0.291) s from MC_*RATE_P/D/K; gain margin (7.08, 7.08, 11.2) dB through lags roll/pitch (0.027) s, yaw (0.027, 0.0796) s and 0.02 s latency; all >= 6 dB, kept: t_r (0.0591, 0.059, 0.291) s
extends: paper_hw
name: sih_light_id
source: "offboard gains design --airframe sih_light_id (rule and numbers above)"
observer:
  order: {translational: 3, rotational: 2}
  output: {translational: position, rotational: velocity}
  translational: [0.0288, 0.00027648, 8.84736e-07]  # (s + 8)^3, eps3 0.0012
  rotational: [0.066, 0.00036]   # (s + 50)(s + 5)
translational:
  k1: [8, 8, 8]   # x, y / z: (s + 2)(s + 4), (s + 2)(s + 4), 1/s^2
  k2: [6, 6, 6]   # 1/s
  max_tilt: 0.785
rotational:
  k1: 2                 # paper's (10) time-scaled by 1
  k2: 4
  yaw: {k1: 0.2916, k2: 1.08}   # (s + 3)^2
rate_lookahead: [0.059, 0.059, 0.291]
saturation:
  torque: airframe
