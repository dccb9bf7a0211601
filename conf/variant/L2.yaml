# @package _global_
# Level 2 (Eq. 3): epsilon-greedy on Q(s,a) + q P(s_a), q = 40 (conf/experiment/beyond.yaml).
defaults:
  - override /level: "2"
q: 40.0
