# @package _global_
# Thesis Table 7.2 (§7.3) again, for three action-dependent variants of level 3b that apf can
# run, to test which of them gives a dependence on q of the size and shape the thesis'
# table shows (REPORT.md, "What the thesis' numbers say about its implementation"):
#   L3s       level 3s: the potential of the predicted cell, exp(Q/τ + q·P(ŝ_a)) (docs/model.md §6.7)
#   L3b_boost level 3b with the Pnet boost of Fig. 5.15, pnet_boost = 1/100 (§6.5)
#   L3b_pbrs  level 3b_pbrs: 3b's softmax, q·P in the learning target (§6.11)
# Setup 1, τ ∈ {1,5,15,20,30} × q ∈ {0,1,20,40,60,100}, 8 seeds per point, no per-run figures
# (the report draws what it needs).
#     apf -m +experiment=table7_2_variants hydra/launcher=batched
defaults:
  - override /setup: "1"

seeds: 8
episodes: 2500
plots: false

hydra:
  sweep:
    dir: outputs/thesis/table7_2_variants
  sweeper:
    params:
      +variant: L3s,L3b_boost,L3b_pbrs
      tau: 1,5,15,20,30
      q: 0,1,20,40,60,100
