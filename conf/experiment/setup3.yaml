# @package _global_
# Thesis ch. 8, "Setup 3" (Figs. 8.7-8.11): the barrier with a one-cell gap, level 1 with
# κ = 14 (the conditioned path goes through the gap, Fig. 8.7), a higher κ = 18 (a different
# path, Fig. 8.9; the field still acts: |P_act| reaches 19.5 just above S and 21 at most) and
# κ = 25 (above every |P_act| of this map, 21: level 4, the path without the field), 8 seeds
# each.
#     apf -m +experiment=setup3      then  apf-report outputs/thesis/setup3
defaults:
  - override /setup: "3"
  - override /level: "1"

seeds: 8
episodes: 2500
plots: true

hydra:
  sweep:
    dir: outputs/thesis/setup3
  sweeper:
    params:
      kappa: 14,18,25
