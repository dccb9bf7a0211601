# @package _global_
# Table 7.1 row "4 (κ = 35)": plain epsilon-greedy Q-learning. kappa is not read by level 4;
# it is set to the thesis' 35 only so that the run's config names the row as the thesis does.
defaults:
  - override /level: "4"
kappa: 35.0
