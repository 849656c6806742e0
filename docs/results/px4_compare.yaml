# PX4 SITL (PX4 main 2026-03, SIH quad, calm air, SIH's sensor noise told to EKF2, rates output),
# flown 2026-12-17 with one command per mission:
#   offboard compare --vehicle px4 --mission M --controllers ehgo-rls-di,ehgo-fl,pid,px4-native --json
# (--controllers ehgo-rls-di,px4-native for figure_eight and square). RMSe is the paper's total
# (m + rad) and its axes; against "estimate": the EKF estimate the controllers fly on, "ground
# truth": the ULog's vehicle_local_position_groundtruth over the same window. The EHGO gains
# are px4_sih unless the label says otherwise. Numbers transcribed 2026-12-21 from the tables those runs
# printed; docs' tables are generated from this file (python -m tools.doc_tables).
controllers: [ehgo-rls-di, ehgo-fl, pid, px4-native]
ratio: [ehgo-rls-di, px4-native]
runs:
  - id: smooth
    label: hold_circle_hold_smooth
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1113, x: 0.038, y: 0.042, z: 0.024, psi: 0.007}
      ehgo-fl: {total: 0.1119}
      pid: {total: 0.5820}
      px4-native: {total: 0.5871, x: 0.229, y: 0.253, z: 0.100, psi: 0.005}
  - id: literal
    label: hold_circle_hold (literal, 2.5 m jumps)
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.4486, x: 0.041, y: 0.359, z: 0.035, psi: 0.014}
      ehgo-fl: {total: 0.4515}
      pid: {total: 0.8408}
      px4-native: {total: 0.8808, x: 0.221, y: 0.552, z: 0.103, psi: 0.004}
  - id: smooth_gt
    label: hold_circle_hold_smooth
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.519, x: 0.081, y: 0.112, z: 0.302}
      ehgo-fl: {total: 0.585}
      pid: {total: 0.914}
      px4-native: {total: 0.847}
  - id: literal_gt
    label: hold_circle_hold (literal)
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.784, x: 0.073, y: 0.374, z: 0.299}
      ehgo-fl: {total: 0.827}
      pid: {total: 1.155}
      px4-native: {total: 1.200}
  - id: figure_eight
    label: figure_eight (not used to choose gains)
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.136, x: 0.045, y: 0.063, z: 0.019, psi: 0.008}
      px4-native: {total: 0.688, x: 0.331, y: 0.280, z: 0.072, psi: 0.005}
  - id: square
    label: square (not used to choose gains)
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.120, x: 0.039, y: 0.053, z: 0.019, psi: 0.010}
      px4-native: {total: 0.438, x: 0.200, y: 0.163, z: 0.070, psi: 0.006}
  - id: figure_eight_gt
    label: figure_eight
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.318}
      px4-native: {total: 0.823}
  - id: square_gt
    label: square
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.294}
      px4-native: {total: 0.580}
  - id: literal_2
    label: hold_circle_hold (literal), a second run (fresh clone, later the same day)
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.451, x: 0.042, y: 0.361, z: 0.035, psi: 0.013}
      ehgo-fl: {total: 0.446}
      pid: {total: 0.839}
      px4-native: {total: 0.843, x: 0.204, y: 0.510, z: 0.123, psi: 0.005}
  - id: smooth_paper
    label: hold_circle_hold_smooth, the paper's gains (px4_sih_paper)
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.169}
      ehgo-fl: {total: 0.173}
      pid: {total: 0.570}
      px4-native: {total: 0.584}
  - id: literal_paper
    label: hold_circle_hold (literal), the paper's gains (px4_sih_paper)
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.533}
      ehgo-fl: {total: 0.533}
      pid: {total: 0.862}
      px4-native: {total: 0.878}
