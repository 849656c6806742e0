# Tiny sweep for tests and a first try (a few seconds per flight on one core): 2 controllers x
# 2 winds x 2 delays, 1.5 s of the mission. delay 10 periods (40 ms) makes DOB-CSMC diverge
# (measured: tilt beyond 90 deg at 0.6 s), so the divergence path is exercised too.
name: smoke
source: "issue 8 smoke grid (not from the paper)"
mission: hold_circle_hold_smooth
t_end: 1.5
sim: windy
controllers: [ehgo-rls-di, dob-csmc]
gains:
  ehgo-rls-di: paper_hw_ekf
seeds: [0]
grid:
  wind: [0.0, 6.0]
  delay_periods: [0, 10]
fixed:
  position_error_m: 0.5
heatmap: {x: wind, y: delay_periods}
