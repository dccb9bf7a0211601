# @package _global_
# Level 3b_pbrs (docs/model.md §6.11): 3b's softmax with q·P in the learning target.
defaults:
  - override /level: 3b_pbrs
tau: 5.0
q: 40.0
