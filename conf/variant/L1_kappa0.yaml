# @package _global_
# Table 7.1 row "1 (κ = 0)": level 1 following the potential action wherever it is felt.
# A variant is one point of a heterogeneous sweep (conf/experiment/table7_1.yaml).
defaults:
  - override /level: "1"
kappa: 0.0
