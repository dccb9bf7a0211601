# @package _global_
# Thesis Fig. 7.8 (§7.2): level 1 on setup 1, κ from 1 to 35 in steps of 5 (the thesis' text:
# "range from 1 to 35, increasing in increments of 5"), 8 seeds per κ.
#     apf -m +experiment=kappa_tradeoff      then  apf-report outputs/thesis/kappa_tradeoff
# On setup 1 the largest |P_act| is 17.46, so κ = 20, 25, 30, 35 are all level 4.
defaults:
  - override /setup: "1"
  - override /level: "1"

seeds: 8
episodes: 2500
plots: true

hydra:
  sweep:
    dir: outputs/thesis/kappa_tradeoff
  sweeper:
    params:
      kappa: 1,5,10,15,20,25,30,35
