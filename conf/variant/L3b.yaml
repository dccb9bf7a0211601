# @package _global_
# Table 7.1 row "3b": softmax exp(Q/tau + q P(s)) with tau = 5, q = 40 (§7.2).
defaults:
  - override /level: 3b
tau: 5.0
q: 40.0
