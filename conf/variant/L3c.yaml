# @package _global_
# Table 7.1 row "3c": softmax exp(q P(s) Q / tau) with tau = 5, q = 40 (§7.2).
defaults:
  - override /level: 3c
tau: 5.0
q: 40.0
