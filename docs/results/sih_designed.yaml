# Gains designed from each identified SIH airframe, flown on that airframe (issue 17): PX4 SITL
# (PX4 main 2026-03, SIH quad, calm air, SIH's sensor noise told to EKF2, rates output), flown
# 2026-12-21 10:13-10:58 with the files re-identified by the 2SLS fit (quiet host, 1-min load
# 0.4-3.3 at each command's start). One command per vehicle and mission M (hold_circle_hold_smooth,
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
      ehgo-rls-di: {total: 0.1433, x: 0.0442, y: 0.0543, z: 0.0373, psi: 0.0075}
      px4-native: {total: 0.3782, x: 0.0949, y: 0.1642, z: 0.1083, psi: 0.0108}
  - id: heavy_literal
    label: "heavy SIH, hold_circle_hold"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.5288, x: 0.0571, y: 0.3856, z: 0.0748, psi: 0.0113}
      px4-native: {total: 0.7141, x: 0.1562, y: 0.4498, z: 0.0857, psi: 0.0224}
  - id: heavy_figure_eight
    label: "heavy SIH, figure_eight"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1610, x: 0.0486, y: 0.0647, z: 0.0394, psi: 0.0083}
      px4-native: {total: 0.4990, x: 0.1513, y: 0.2404, z: 0.0976, psi: 0.0097}
  - id: heavy_square
    label: "heavy SIH, square"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1578, x: 0.0376, y: 0.0687, z: 0.0426, psi: 0.0088}
      px4-native: {total: 0.3579, x: 0.0768, y: 0.1798, z: 0.0887, psi: 0.0125}
  - id: light_smooth
    label: "light SIH, hold_circle_hold_smooth"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1170, x: 0.0459, y: 0.0445, z: 0.0207, psi: 0.0059}
      px4-native: {total: 0.7749, x: 0.3301, y: 0.3396, z: 0.1004, psi: 0.0048}
  - id: light_literal
    label: "light SIH, hold_circle_hold"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.4596, x: 0.0461, y: 0.3790, z: 0.0275, psi: 0.0070}
      px4-native: {total: 1.0716, x: 0.3488, y: 0.6020, z: 0.1161, psi: 0.0047}
  - id: light_figure_eight
    label: "light SIH, figure_eight"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1782, x: 0.0611, y: 0.0876, z: 0.0219, psi: 0.0076}
      px4-native: {total: 1.0576, x: 0.5360, y: 0.4288, z: 0.0883, psi: 0.0045}
  - id: light_square
    label: "light SIH, square"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1390, x: 0.0531, y: 0.0602, z: 0.0200, psi: 0.0056}
      px4-native: {total: 0.7311, x: 0.3147, y: 0.3292, z: 0.0810, psi: 0.0062}
  - id: default_smooth
    label: "default SIH, hold_circle_hold_smooth"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1067, x: 0.0365, y: 0.0418, z: 0.0224, psi: 0.0061}
      px4-native: {total: 0.5973, x: 0.2473, y: 0.2313, z: 0.1151, psi: 0.0035}
  - id: default_literal
    label: "default SIH, hold_circle_hold"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.4401, x: 0.0437, y: 0.3481, z: 0.0365, psi: 0.0118}
      px4-native: {total: 0.8368, x: 0.1860, y: 0.5328, z: 0.1117, psi: 0.0063}
  - id: default_figure_eight
    label: "default SIH, figure_eight"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1391, x: 0.0437, y: 0.0653, z: 0.0209, psi: 0.0091}
      px4-native: {total: 0.7539, x: 0.3254, y: 0.3408, z: 0.0824, psi: 0.0053}
  - id: default_square
    label: "default SIH, square"
    against: estimate
    rmse:
      ehgo-rls-di: {total: 0.1197, x: 0.0431, y: 0.0449, z: 0.0227, psi: 0.0090}
      px4-native: {total: 0.5182, x: 0.2049, y: 0.2047, z: 0.1030, psi: 0.0057}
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
      ehgo-rls-di: {total: 0.4555, x: 0.1406, y: 0.1359, z: 0.1502, psi: 0.0288}
      px4-native: {total: 0.5971, x: 0.0986, y: 0.2315, z: 0.2481, psi: 0.0189}
  - id: heavy_literal_gt
    label: "heavy SIH, hold_circle_hold"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.7667, x: 0.1113, y: 0.4103, z: 0.2288, psi: 0.0163}
      px4-native: {total: 0.8488, x: 0.1703, y: 0.4772, z: 0.1718, psi: 0.0295}
  - id: heavy_figure_eight_gt
    label: "heavy SIH, figure_eight"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3461, x: 0.1087, y: 0.0937, z: 0.1159, psi: 0.0278}
      px4-native: {total: 0.7346, x: 0.1664, y: 0.3011, z: 0.2449, psi: 0.0221}
  - id: heavy_square_gt
    label: "heavy SIH, square"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3112, x: 0.0695, y: 0.0993, z: 0.1216, psi: 0.0208}
      px4-native: {total: 0.5569, x: 0.0819, y: 0.2502, z: 0.1975, psi: 0.0274}
  - id: light_smooth_gt
    label: "light SIH, hold_circle_hold_smooth"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.4191, x: 0.0830, y: 0.0868, z: 0.2205, psi: 0.0288}
      px4-native: {total: 0.9753, x: 0.3155, y: 0.3477, z: 0.2514, psi: 0.0607}
  - id: light_literal_gt
    label: "light SIH, hold_circle_hold"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.7238, x: 0.0809, y: 0.3900, z: 0.2354, psi: 0.0175}
      px4-native: {total: 1.3294, x: 0.3520, y: 0.6217, z: 0.3454, psi: 0.0103}
  - id: light_figure_eight_gt
    label: "light SIH, figure_eight"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.4178, x: 0.0820, y: 0.1357, z: 0.1835, psi: 0.0166}
      px4-native: {total: 1.1558, x: 0.5317, y: 0.4562, z: 0.1416, psi: 0.0262}
  - id: light_square_gt
    label: "light SIH, square"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.2721, x: 0.0771, y: 0.1010, z: 0.0755, psi: 0.0185}
      px4-native: {total: 0.8264, x: 0.3104, y: 0.3157, z: 0.1795, psi: 0.0209}
  - id: default_smooth_gt
    label: "default SIH, hold_circle_hold_smooth"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3334, x: 0.0683, y: 0.0895, z: 0.1466, psi: 0.0291}
      px4-native: {total: 0.8766, x: 0.2667, y: 0.2711, z: 0.2678, psi: 0.0711}
  - id: default_literal_gt
    label: "default SIH, hold_circle_hold"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.5964, x: 0.0800, y: 0.3574, z: 0.1324, psi: 0.0267}
      px4-native: {total: 1.0263, x: 0.1926, y: 0.5260, z: 0.2844, psi: 0.0232}
  - id: default_figure_eight_gt
    label: "default SIH, figure_eight"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3861, x: 0.0664, y: 0.0882, z: 0.1871, psi: 0.0444}
      px4-native: {total: 0.9240, x: 0.3250, y: 0.3752, z: 0.1847, psi: 0.0390}
  - id: default_square_gt
    label: "default SIH, square"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.3712, x: 0.0688, y: 0.1160, z: 0.1639, psi: 0.0225}
      px4-native: {total: 0.7539, x: 0.2068, y: 0.2238, z: 0.2755, psi: 0.0477}
  - id: px4_sih_literal_today_gt
    label: "default SIH, hold_circle_hold, px4_sih's hand-made gains (2026-12-21)"
    against: ground truth
    rmse:
      ehgo-rls-di: {total: 0.6772, x: 0.0810, y: 0.3644, z: 0.2062, psi: 0.0256}
      px4-native: {total: 0.9580, x: 0.1779, y: 0.4957, z: 0.2544, psi: 0.0300}
