# @package _global_
# Level 2 (q = 40) knowing the whole map from the start (potential.prior = full): the
# P-table is Φ and never changes, the setting in which Wiewiora's equivalence of shaping and
# Q initialisation is stated (a fixed potential, known before learning). Compare with
# L4_qinit_full.
defaults:
  - override /level: "2"
q: 40.0
potential:
  prior: full
