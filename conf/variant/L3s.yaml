# @package _global_
# Level 3s (beyond the thesis): softmax exp(Q/tau + q P(s_a)) with tau = 5, q = 40, the
# values of the thesis' 3b/3c rows (§7.2), so that 3s differs from 3b only by its
# action-dependent potential.
defaults:
  - override /level: 3s
tau: 5.0
q: 40.0
