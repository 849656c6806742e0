# `offboard reproduce table1`: Section 5 / Table 1 of Lee et al. (continuous-time simulation).
# Every value the paper does not give is marked ASSUMED with the reason; the paper's results
# are under `paper:` and are printed beside ours.
airframe: paper_sim        # Section 5: m = 1 kg, I = diag(0.0093, 0.0107, 0.0195) kg m^2
gains: paper_sim           # Section 5 gains, eps = (0.18, 1e-3, 1e-4), initial U_R and estimates
sim: paper_sim             # sigma_X = -3 sin 2t, sigma_Theta = cos t on every axis
mission: paper_sim         # x_r = [5 sin t, 5 cos t, 5 sin t], psi_d = 0 (absolute frame)
controllers: [ehgo-rls-di, ehgo-fl, dob-csmc]

# ASSUMED: the input-Jacobian perturbation. The paper says only "the same diagonal matrix is
# added on each of the input Jacobian". We add D = perturbation * diag(B_d(0)) to the plant's
# true B_d (B_d(0) = I^-1 at level attitude), i.e. the real torque effectiveness is
# (1 + perturbation) times what all three controllers assume, on every axis. +0.5 (50 % more
# effective actuators than modelled) is large enough to matter for a controller with a fixed
# nominal Jacobian and small enough that the continuous EHGO-FL loop analysis still predicts
# stability (FL with a fast disturbance estimate is stable for perturbation > -1); the sweep
# below shows the whole range.
perturbation: 0.5
sweep: [-0.9, -0.75, -0.65, -0.6, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0]  # 0.5: headline runs

# ASSUMED: where D sits. The sentence above is one reading ("plant"). Section 5 also speaks of
# "the perturbed input Jacobian of the FL method" and credits RLS-DI's P of (7), which reads as
# D in each controller's own Jacobian term ("controller": the B_d EHGO-FL inverts, RLS-DI's P0,
# DOB-CSMC's nominal B; plant nominal). The observers' input model (EHGO (3), DOB-CSMC's ESO)
# is a separate choice: nominal, or perturbed like the controller's. p0_rule: how a diagonal
# of units 1/(kg m^2) perturbs P0 (units kg m^2): "inverse" P0 / (1 + p), the same relative
# change FL's inverse Jacobian gets (default); "additive" P(0) + D, the numbers literally
# (offboard/repro/perturbed.py has the reasons and the predicted gains). The first entry is
# the headline (top-level JSON keys); `reproduce table1 --placements a,b` picks others.
placements:
  plant:               {jacobian: plant, observer_model: nominal}
  plant_obs:           {jacobian: plant, observer_model: perturbed}
  controller:          {jacobian: controller, observer_model: nominal}
  controller_obs:      {jacobian: controller, observer_model: perturbed}
  both:                {jacobian: both, observer_model: nominal}
  both_obs:            {jacobian: both, observer_model: perturbed}
  controller_additive: {jacobian: controller, observer_model: nominal, p0_rule: additive}
# controller_additive runs with --placements all (it gives the controller reading's numbers:
# RLS-DI's root does not depend on P0).
default_placements: [plant, plant_obs, controller, controller_obs, both, both_obs]
# Every placement but the first sweeps these (fewer points than `sweep` to keep the default
# run at a few minutes on 2 cores; p = 0 is the same nominal run for every placement and is in
# the first one's sweep; --placement-sweep overrides).
placement_sweep: [-0.5, 0.5, 1.0, 2.0]

# ASSUMED: the RMSe window. The paper says "over the experiment time duration" without giving
# it. We integrate t_end = 10 s and report RMSe over [0, 10] s (about 1.6 periods of the 2 pi s
# reference, including the initial transient from the printed initial conditions, which
# dominates the sum), and also over the extra windows: [0, 5] (more transient) and [5, 10]
# (steady tracking only). missions/paper_sim.yaml runs 20 s; 10 s keeps the whole table,
# sweep included, inside the 60 s budget.
t_end: 10.0
window: [0.0, 10.0]
extra_windows: [[0.0, 5.0], [5.0, 10.0]]
sweep_t_end: 10.0

# Section 5 initial conditions as printed: x1 = y1 = z1 = 1, x2 = 0.2, y2 = -0.1, z2 = 0.1,
# all angles and rates 0 (world velocity NED, Euler rates = body rates at level attitude).
initial_state:
  position: [1.0, 1.0, 1.0]
  velocity: [0.2, -0.1, 0.1]
  euler: [0.0, 0.0, 0.0]
  euler_rates: [0.0, 0.0, 0.0]

# Stiff solver (see offboard/repro/continuous.py). Radau (implicit, L-stable, order 5); BDF
# and LSODA were 10-100x slower here (the saturations (11) and the tilt limit make the
# right-hand side non-smooth, which the multistep methods handle badly). Tolerance study
# (p = 0.5, RMSe over 0-10 s): rtol = atol from 1e-3 down to 1e-6 changed the RMSe of every
# controller by < 1e-4 relative (EHGO-RLS-DI 1.49687 at 1e-3, 1.49689 at 5e-5), so the cheap
# 1e-3 is used; --check-accuracy re-runs the headline with both halved and prints the change.
solver:
  method: Radau
  rtol: 1.0e-3
  atol: 1.0e-3
  max_step: 0.05           # s
  sample_dt: 0.004         # s, output grid for RMSe and plots (the 250 Hz control grid)
  max_evals: 200000        # right-hand-side evaluations; a run that needs more is stopped and
                           # reported as unfinished (normal 10 s runs need 10-35k, the long
                           # oscillatory transients at p = 6..9 up to 165k; a sustained ~kHz
                           # torque oscillation collapses the step size and uses them up)
  wall_budget_s: 300.0     # wall-clock backstop for the same (max_evals is the load-independent
                           # limit: on a loaded 2-core machine a normal 14k-evaluation run took
                           # 60 s, so a 60 s backstop stopped healthy runs)
  divergence_m: 50.0       # position error that counts as diverged (also: tilt > 90 deg)

paper:                     # Table 1 (RMSe, sum of four rms terms)
  ehgo-rls-di: 3.1233
  ehgo-fl: 3.7084
  dob-csmc: degraded       # printed "Degrated", no number
  improvement_pct: 15.78   # (3.7084 - 3.1233) / 3.7084
