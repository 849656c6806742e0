# The grid `offboard tune` (config/sweep/tune.yaml) scores every candidate on: the windy world,
# wind x input-Jacobian error in the plant, with a 90 deg initial heading error at the strongest
# wind; the first 30 s of hold_circle_hold_smooth (hold, then the circle starts). 9 flights per
# candidate. Also usable as a sweep: offboard sweep --spec tune_grid.
name: tune_grid
source: "issue 8 (grid chosen here, not from the paper)"
mission: hold_circle_hold_smooth
t_end: 30.0
sim: windy
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc, pid]
gains:
  ehgo-rls-di: paper_hw_ekf
  ehgo-fl: paper_hw_ekf
seeds: [7]
grid:
  wind: [0.0, 6.0, 12.0]
  jacobian_error: [-0.5, 0.0, 1.0]
fixed:
  gusts: true
  jacobian_placement: plant
heatmap: {x: wind, y: jacobian_error}
