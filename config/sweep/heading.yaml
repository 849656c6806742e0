# Start-up cliffs (issue 8): the vehicle starts turned away from the reference heading and off
# its start point, in mean wind with gusts; the first 30 s of hold_circle_hold_smooth (the 15 s
# hold and the start of the circle). 4 controllers x 4 winds x 3 headings x 2 offsets = 96.
name: heading
source: "issue 8: DOB-CSMC reported to diverge at 3.2 m/s with a 90 deg initial heading error"
mission: hold_circle_hold_smooth
t_end: 30.0
sim: windy
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc, pid]
gains:
  ehgo-rls-di: paper_hw_ekf
  ehgo-fl: paper_hw_ekf
seeds: [7]
grid:
  wind: [0.0, 3.2, 8.0, 12.0]
  heading_error_deg: [0.0, 90.0, 179.0]
  position_error_m: [0.0, 2.0]
fixed:
  gusts: true
heatmap: {x: wind, y: heading_error_deg, facet: position_error_m}
