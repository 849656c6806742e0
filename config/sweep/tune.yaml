# Gains search for EHGO-RLS-DI (issue 8): random candidates around the paper's hardware set as
# flown (paper_hw_ekf), scored on config/sweep/tune_grid.yaml; objective the grid-median total
# RMSe, and no divergence anywhere on the grid. Writes config/gains/paper_hw_ekf_tuned.yaml
# (never one of the paper's files). Rerun: offboard tune --spec tune
name: paper_hw_ekf_tuned
controller: ehgo-rls-di
base_gains: paper_hw_ekf
grid: tune_grid
compare: [ehgo-fl, dob-csmc, pid]
search:
  candidates: 8
  seed: 1
parameters:                    # factor ranges on paper_hw_ekf's values (log-uniform)
  translational.k1: [0.7, 3.0]
  translational.k2: [0.7, 2.0]
  rotational.k1: [0.5, 2.0]
  rotational.k2: [0.5, 2.0]
  eps1: [0.6, 1.2]
  rls_di.P0: [0.5, 2.0]
  rate_lookahead: [0.5, 2.0]
