# @package _global_
# Thesis Table 7.1 (§7.2): setup 1, level 1 κ = 0, level 1 κ = 15, level 4, 3b and 3c (τ = 5,
# q = 40), 8 seeds each.      apf -m +experiment=table7_1      then  apf-report outputs/thesis/table7_1
# The five points are not a grid, so each is one option of the `variant` group
# (conf/variant/*.yaml) and the basic sweeper sweeps that group.
defaults:
  - override /setup: "1"

seeds: 8
episodes: 2500
plots: true

hydra:
  sweep:
    dir: outputs/thesis/table7_1
  sweeper:
    params:
      +variant: L1_kappa0,L1_kappa15,L4,L3b,L3c
