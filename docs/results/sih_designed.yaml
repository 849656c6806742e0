# Gains designed from each identified SIH airframe, flown on that airframe (issue 17): PX4 SITL
# (PX4 main 2026-03, SIH quad, calm air, SIH's sensor noise told to EKF2, rates output), flown
# 2026-12-21 (2 cores shared with another helper's PX4 runs; 1-min load average at each
# command's start 1.2-3.9), one command per vehicle and mission M (hold_circle_hold_smooth,
# hold_circle_hold, figure_eight, square: run ids *_smooth, *_literal, *_figure_eight, *_square):
#   heavy:   offboard compare --vehicle px4 --px4-param SIH_MASS=2.4 --px4-param SIH_IXX=0.09
#            --px4-param SIH_IYY=0.09 --px4-param SIH_IZZ=0.15 --px4-param SIH_T_MAX=9
#            --px4-param SIH_Q_MAX=0.15 --px4-param SIH_L_ROLL=0.3 --px4-param SIH_L_PITCH=0.3
#            --px4-param SIH_T_TAU=0.08 --mission M --controllers ehgo-rls-di,px4-native
#            --airframe sih_heavy_id --gains sih_heavy_id --json
#   light:   the same with a --px4-param for each of SIH_MASS=0.6 SIH_IXX=0.008 SIH_IYY=0.008 SIH_IZZ=0.014 SIH_T_MAX=4
#            SIH_Q_MAX=0.06 SIH_L_ROLL=0.12 SIH_L_PITCH=0.12 SIH_T_TAU=0.03,
#            --airframe sih_light_id --gains sih_light_id
#   default: offboard compare --vehicle px4 --mission M --controllers ehgo-rls-di,px4-native
#            --airframe sih_default_id --gains sih_default_id --json
# (and --px4-instance 4 on the shared host). Airframes: config/airframes/sih_*_id.yaml (offboard
# identify); gains: config/gains/sih_*_id.yaml (offboard gains design, no hand edits). RMSe is
# the paper's total (m + rad) and its axes, against "estimate" (the EKF estimate the controllers
# fly on) or "ground truth" (the ULog's, same window). The px4_sih_* runs are px4_sih's
# hand-made gains on the default SIH quad, copied from px4_compare.yaml (flown 2026-12-17), but
# px4_sih_literal_today: offboard compare --vehicle px4 --mission hold_circle_hold
# --controllers ehgo-rls-di,px4-native --airframe px4_sih --gains px4_sih --json, 2026-12-21.
# Numbers written by script from each command's JSON; docs/identify.md's table is generated
# from this file (python -m tools.doc_tables).
controllers: [ehgo-rls-di, px4-native]
ratio: [ehgo-rls-di, px4-native]
runs:
  - id: heavy_smooth
    label: "heavy SIH, hold_circle_hold_smooth"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1515, x: 0.0485, y: 0.0567, z: 0.0380, psi: 0.0083}
      px4-native: {total: 0.4330, x: 0.1292, y: 0.1976, z: 0.0944, psi: 0.0118}
  - id: heavy_literal
    label: "heavy SIH, hold_circle_hold"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.5315, x: 0.0617, y: 0.3817, z: 0.0736, psi: 0.0145}
      px4-native: {total: 0.6699, x: 0.1319, y: 0.4420, z: 0.0883, psi: 0.0076}
  - id: heavy_figure_eight
    label: "heavy SIH, figure_eight"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1671, x: 0.0514, y: 0.0645, z: 0.0413, psi: 0.0099}
      px4-native: {total: 0.4559, x: 0.1722, y: 0.1720, z: 0.0979, psi: 0.0138}
  - id: heavy_square
    label: "heavy SIH, square"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1586, x: 0.0402, y: 0.0711, z: 0.0382, psi: 0.0091}
      px4-native: {total: 0.3714, x: 0.1005, y: 0.1977, z: 0.0606, psi: 0.0126}
  - id: light_smooth
    label: "light SIH, hold_circle_hold_smooth"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1300, x: 0.0508, y: 0.0467, z: 0.0251, psi: 0.0074}
      px4-native: {total: 0.7704, x: 0.3035, y: 0.3477, z: 0.1133, psi: 0.0059}
  - id: light_literal
    label: "light SIH, hold_circle_hold"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.4688, x: 0.0460, y: 0.3876, z: 0.0282, psi: 0.0071}
      px4-native: {total: 1.0737, x: 0.3450, y: 0.6228, z: 0.1013, psi: 0.0046}
  - id: light_figure_eight
    label: "light SIH, figure_eight"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1817, x: 0.0627, y: 0.0894, z: 0.0223, psi: 0.0072}
      px4-native: {total: 1.0804, x: 0.5240, y: 0.4346, z: 0.1174, psi: 0.0044}
  - id: light_square
    label: "light SIH, square"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1402, x: 0.0542, y: 0.0579, z: 0.0211, psi: 0.0069}
      px4-native: {total: 0.7444, x: 0.3276, y: 0.3051, z: 0.1057, psi: 0.0061}
  - id: default_smooth
    label: "default SIH, hold_circle_hold_smooth"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1065, x: 0.0367, y: 0.0404, z: 0.0232, psi: 0.0061}
      px4-native: {total: 0.5081, x: 0.1750, y: 0.2198, z: 0.1085, psi: 0.0049}
  - id: default_literal
    label: "default SIH, hold_circle_hold"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.4409, x: 0.0426, y: 0.3515, z: 0.0347, psi: 0.0121}
      px4-native: {total: 0.8043, x: 0.1868, y: 0.5121, z: 0.1004, psi: 0.0050}
  - id: default_figure_eight
    label: "default SIH, figure_eight"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1372, x: 0.0435, y: 0.0616, z: 0.0225, psi: 0.0096}
      px4-native: {total: 0.7307, x: 0.3311, y: 0.3210, z: 0.0741, psi: 0.0045}
  - id: default_square
    label: "default SIH, square"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1159, x: 0.0424, y: 0.0431, z: 0.0221, psi: 0.0083}
      px4-native: {total: 0.5470, x: 0.2233, y: 0.2102, z: 0.1066, psi: 0.0068}
  - id: px4_sih_smooth
    label: "default SIH, hold_circle_hold_smooth, px4_sih's hand-made gains (px4_compare.yaml smooth, 2026-12-17)"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1113, x: 0.0380, y: 0.0420, z: 0.0240, psi: 0.0070}
      px4-native: {total: 0.5871, x: 0.2290, y: 0.2530, z: 0.1000, psi: 0.0050}
  - id: px4_sih_literal
    label: "default SIH, hold_circle_hold, px4_sih's hand-made gains (px4_compare.yaml literal, 2026-12-17)"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.4486, x: 0.0410, y: 0.3590, z: 0.0350, psi: 0.0140}
      px4-native: {total: 0.8808, x: 0.2210, y: 0.5520, z: 0.1030, psi: 0.0040}
  - id: px4_sih_figure_eight
    label: "default SIH, figure_eight, px4_sih's hand-made gains (px4_compare.yaml figure_eight, 2026-12-17)"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1360, x: 0.0450, y: 0.0630, z: 0.0190, psi: 0.0080}
      px4-native: {total: 0.6880, x: 0.3310, y: 0.2800, z: 0.0720, psi: 0.0050}
  - id: px4_sih_square
    label: "default SIH, square, px4_sih's hand-made gains (px4_compare.yaml square, 2026-12-17)"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1200, x: 0.0390, y: 0.0530, z: 0.0190, psi: 0.0100}
      px4-native: {total: 0.4380, x: 0.2000, y: 0.1630, z: 0.0700, psi: 0.0060}
  - id: px4_sih_literal_today
    label: "default SIH, hold_circle_hold, px4_sih's hand-made gains (flown 2026-12-21 after the designed ones)"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.4562, x: 0.0438, y: 0.3638, z: 0.0374, psi: 0.0113}
      px4-native: {total: 0.8016, x: 0.1796, y: 0.5013, z: 0.1136, psi: 0.0071}
  - id: heavy_smooth_gt
    label: "heavy SIH, hold_circle_hold_smooth"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3975, x: 0.0808, y: 0.1290, z: 0.1705, psi: 0.0173}
      px4-native: {total: 0.6423, x: 0.1596, y: 0.2292, z: 0.2191, psi: 0.0344}
  - id: heavy_literal_gt
    label: "heavy SIH, hold_circle_hold"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.7063, x: 0.0934, y: 0.3964, z: 0.1852, psi: 0.0313}
      px4-native: {total: 0.8204, x: 0.1419, y: 0.4722, z: 0.1725, psi: 0.0338}
  - id: heavy_figure_eight_gt
    label: "heavy SIH, figure_eight"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.6713, x: 0.0891, y: 0.1720, z: 0.3832, psi: 0.0269}
      px4-native: {total: 0.6919, x: 0.2065, y: 0.2062, z: 0.2481, psi: 0.0312}
  - id: heavy_square_gt
    label: "heavy SIH, square"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3664, x: 0.0735, y: 0.1385, z: 0.1207, psi: 0.0337}
      px4-native: {total: 0.5179, x: 0.1152, y: 0.2265, z: 0.1519, psi: 0.0243}
  - id: light_smooth_gt
    label: "light SIH, hold_circle_hold_smooth"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.4151, x: 0.0864, y: 0.0879, z: 0.2118, psi: 0.0290}
      px4-native: {total: 1.1207, x: 0.2948, y: 0.3507, z: 0.3553, psi: 0.1199}
  - id: light_literal_gt
    label: "light SIH, hold_circle_hold"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.7385, x: 0.0840, y: 0.3954, z: 0.2416, psi: 0.0175}
      px4-native: {total: 1.2027, x: 0.3426, y: 0.6362, z: 0.2002, psi: 0.0237}
  - id: light_figure_eight_gt
    label: "light SIH, figure_eight"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3464, x: 0.0892, y: 0.1001, z: 0.1442, psi: 0.0130}
      px4-native: {total: 1.3884, x: 0.5351, y: 0.4600, z: 0.3376, psi: 0.0558}
  - id: light_square_gt
    label: "light SIH, square"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3140, x: 0.0729, y: 0.1100, z: 0.0941, psi: 0.0371}
      px4-native: {total: 0.9070, x: 0.3391, y: 0.3239, z: 0.1763, psi: 0.0678}
  - id: default_smooth_gt
    label: "default SIH, hold_circle_hold_smooth"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3831, x: 0.0749, y: 0.0904, z: 0.1866, psi: 0.0311}
      px4-native: {total: 0.6945, x: 0.1744, y: 0.2355, z: 0.2531, psi: 0.0316}
  - id: default_literal_gt
    label: "default SIH, hold_circle_hold"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.6654, x: 0.0653, y: 0.3939, z: 0.1726, psi: 0.0337}
      px4-native: {total: 0.9038, x: 0.1818, y: 0.5040, z: 0.1901, psi: 0.0278}
  - id: default_figure_eight_gt
    label: "default SIH, figure_eight"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3158, x: 0.0680, y: 0.1053, z: 0.1112, psi: 0.0313}
      px4-native: {total: 0.8889, x: 0.3480, y: 0.3427, z: 0.1849, psi: 0.0133}
  - id: default_square_gt
    label: "default SIH, square"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3541, x: 0.0682, y: 0.1055, z: 0.1593, psi: 0.0211}
      px4-native: {total: 0.7765, x: 0.2374, y: 0.2345, z: 0.2507, psi: 0.0539}
  - id: px4_sih_literal_today_gt
    label: "default SIH, hold_circle_hold, px4_sih's hand-made gains (2026-12-21)"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.6772, x: 0.0810, y: 0.3644, z: 0.2062, psi: 0.0256}
      px4-native: {total: 0.9580, x: 0.1779, y: 0.4957, z: 0.2544, psi: 0.0300}
