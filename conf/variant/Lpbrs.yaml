# @package _global_
# Level pbrs (beyond the thesis): level 4 plus potential-based reward shaping
# F = gamma^n q P(s') - q P(s) in the learning target only, q = 40 (the gain of levels 2/3).
defaults:
  - override /level: pbrs
q: 40.0
