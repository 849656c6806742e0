# Throughput benchmark (README: flights/s with 1 and 2 workers): 4 controllers x 6 winds,
# 10 s of hold_circle_hold_smooth each, 24 flights. Run it twice into two --out directories,
# with --workers 1 and --workers 2, and compare this_run.flights_per_s of summary.json.
name: throughput
source: "issue 8 benchmark (not from the paper)"
mission: hold_circle_hold_smooth
t_end: 10.0
sim: windy
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc, pid]
gains:
  ehgo-rls-di: paper_hw_ekf
  ehgo-fl: paper_hw_ekf
seeds: [7]
grid:
  wind: [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
  position_error_m: [1.0]
