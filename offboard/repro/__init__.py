"""Reproductions of the paper's simulation results (`offboard reproduce ...`).

- continuous.py: plant + continuous-time controller integrated together with a stiff solver.
- table1.py: Section 5 / Table 1 (EHGO-RLS-DI vs EHGO-FL vs DOB-CSMC under one input-Jacobian
  perturbation, plus a sweep over its size).
- discrete.py: Section 6.1 (discrete controller at T = 0.004 s; rise, peak, settling times).
- settings.py: the reproduction settings (config/reproduce/*.yaml), validated.

Every number the paper leaves open (perturbation size, RMSe window, step axis) lives in those
YAML files with the reason next to it; reports always print the paper's value beside ours.
"""
