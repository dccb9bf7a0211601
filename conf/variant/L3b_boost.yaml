# @package _global_
# Level 3b with the Pnet boost of thesis §5.2.2 / Fig. 5.15 (docs/model.md §6.5): the
# potential action's probability raised by pnet_boost·|P_act| = |P_act|/100 (footnote 6).
defaults:
  - override /level: 3b
tau: 5.0
q: 40.0
level:
  pnet_boost: 0.01
