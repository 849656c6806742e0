# paper_hw.yaml with the paper's literal discrete RLS-DI (27): one step per period, P stepped
# with T/eps2. It does not contract at T = 0.004 until P has decayed (DESIGN.md trap), so it
# loads with a one-line warning and blows U_R up in flight. Kept runnable as the paper wrote it.
extends: paper_hw
name: paper_hw_literal
rls_di:
  form: literal
  p_law: discrete
