# @package _global_
# Table 7.1 row "1 (κ = 15)": level 1, the potential action where |P_act| >= 15.
defaults:
  - override /level: "1"
kappa: 15.0
