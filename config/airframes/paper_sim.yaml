# Section 5 of the paper (continuous-time simulation).
name: paper_sim
source: "Lee et al., Section 5: m = 1 kg, I = diag(0.0093, 0.0107, 0.0195)"
mass: 1.0                        # kg
inertia: [0.0093, 0.0107, 0.0195]  # kg m^2
g: 9.81
# Not given in Section 5; the hardware values of Section 6.3 are reused (assumption).
arm_length: 0.153                # m, d of (28)
yaw_coefficient: 0.1             # m, c of (28)
rotor:
  max_thrust: 8.0                # N per rotor (assumed; only the rotor-level plant uses it)
  min_thrust: 0.0
  time_constant: 0.0             # s, ideal motors in Section 5
drag:                            # Section 5 has no aerodynamic drag
  linear: [0.0, 0.0, 0.0]
  quadratic: [0.0, 0.0, 0.0]
