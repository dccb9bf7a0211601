# @package _global_
# Thesis ch. 8, "Setup 2" (Figs. 8.1-8.6): the corridor, level 1 with κ = 2 (the field keeps
# the agent from the goal, Fig. 8.3), 12 (reaches it consistently, Figs. 8.2, 8.6), 20
# ("bouncing", Fig. 8.4) and 25 (above every |P_act| of this map, 21: level 4, the same map
# without the field, what "relatively low" collision speeds are measured against), 8 seeds
# each.
#     apf -m +experiment=setup2      then  apf-report outputs/thesis/setup2
defaults:
  - override /setup: "2"
  - override /level: "1"

seeds: 8
episodes: 2500
plots: true

hydra:
  sweep:
    dir: outputs/thesis/setup2
  sweeper:
    params:
      kappa: 2,12,20,25
