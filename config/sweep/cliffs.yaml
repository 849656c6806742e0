# Looking for cliffs (issue 8): control delay x motor lag, starting 90 deg off the reference
# heading in 3.2 m/s mean wind with gusts (the start the issue reports DOB-CSMC diverging on
# another plant); the first 20 s of hold_circle_hold_smooth. 4 controllers x 12 points = 48.
name: cliffs
source: "issue 8 (grid chosen here, not from the paper)"
mission: hold_circle_hold_smooth
t_end: 20.0
sim: windy
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc, pid]
gains:
  ehgo-rls-di: paper_hw_ekf
  ehgo-fl: paper_hw_ekf
seeds: [7]
grid:
  delay_periods: [0, 3, 6, 10]            # control periods of 4 ms
  motor_time_constant: [0.03, 0.06, 0.12] # s (paper_hw assumes 0.03)
fixed:
  wind: 3.2
  gusts: true
  heading_error_deg: 90.0
heatmap: {x: delay_periods, y: motor_time_constant}
