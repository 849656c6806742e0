# written by offboard tune on 2026-12-16 12:24 UTC.
# Rerun: offboard tune --spec tune
# Search: config/sweep/tune.yaml, 8 random candidates, seed 1, factors log-uniform on paper_hw_ekf's values;
# grid tune_grid: objective median total RMSe 0.0521 (max 0.1267, no divergence) against 0.0781 for paper_hw_ekf (0 diverged); candidate 6, factors translational.k1 x2.65982, translational.k2 x0.729709, rotational.k1 x1.04043, rotational.k2 x0.945187, eps1 x0.626499, rls_di.P0 x1.21643, rate_lookahead x1.63044.
extends: paper_hw_ekf
name: paper_hw_ekf_tuned
source: offboard tune config/sweep/tune.yaml (candidate 6); not from the paper
translational:
  k1:
  - 10.6393
  - 10.6393
  - 13.2991
  k2:
  - 3.64855
  - 3.64855
  - 5.47282
rotational:
  k1: 2.08086
  k2: 3.78075
eps1: 0.11277
rls_di:
  P0: 0.218958
rate_lookahead: 0.0815223
