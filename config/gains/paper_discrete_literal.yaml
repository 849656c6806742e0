# paper_discrete.yaml with the literal discrete RLS-DI (27) of Section 6.1: one step per period,
# P stepped with T/eps2. Diverges at first (DESIGN.md trap); loads with a one-line warning.
extends: paper_discrete
name: paper_discrete_literal
rls_di:
  form: literal
  p_law: discrete
