# Check of the tuned gains (config/gains/paper_hw_ekf_tuned.yaml, from `offboard tune`) away
# from the search: the whole 70 s hold_circle_hold_smooth and a gust seed (8) the search never
# flew, EHGO-RLS-DI with the tuned set beside EHGO-FL with the paper's and the baselines.
# 4 controllers x 12 points = 48 flights.
name: tuned_check
source: "issue 8 (grid chosen here, not from the paper)"
mission: hold_circle_hold_smooth
sim: windy
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc, pid]
gains:
  ehgo-rls-di: paper_hw_ekf_tuned
  ehgo-fl: paper_hw_ekf
seeds: [8]
grid:
  wind: [0.0, 4.0, 8.0, 12.0]
  jacobian_error: [-0.5, 0.0, 0.5]
fixed:
  gusts: true
  jacobian_placement: plant
heatmap: {x: wind, y: jacobian_error}
