# @package _global_
# Thesis Table 7.2 (§7.3, Figs. 7.11-7.12): level 3b on setup 1, τ ∈ {1,5,15,20,30} × q ∈
# {0,1,20,40,60,100}, 8 seeds per point (the thesis ran 4).
#     apf -m +experiment=table7_2      then  apf-report outputs/thesis/table7_2
# Level 3b is plain softmax whatever q is (q·P(s) is the same for every action and cancels,
# docs/model.md §6.4): with the same seeds every q column of a τ row is the same run.
defaults:
  - override /setup: "1"
  - override /level: 3b

seeds: 8
episodes: 2500
plots: true

hydra:
  sweep:
    dir: outputs/thesis/table7_2
  sweeper:
    params:
      tau: 1,5,15,20,30
      q: 0,1,20,40,60,100
