# @package _global_
# Multi-objective tuning of the softmax levels (pip install 'apf[tune]'): NSGA-II searches
# τ and q (the axes of thesis Table 7.2, §7.3) and the level, 3b or 3c, for the Pareto front
# of (r_avg ↑, safmet ↓).
#     apf -m +experiment=tune_level3
#     apf -m +experiment=tune_level3 hydra.sweeper.n_trials=200
#     apf -m +experiment=tune_level3 '~hydra.sweeper.params.level' level=3c    # one level only
#     apf -m +experiment=tune_level3 "hydra.sweeper.params.q='interval(20,60)'"  # another range
# In 3b q cancels (q·P(s) is the same for every action, docs/model.md §6.4): its trials differ by τ
# only, so the front shows whether a potential-weighted softmax (3c) earns its q at all.
# τ is searched on a log scale over the thesis' range (1 to 30; 0 is not allowed).
defaults:
  - override /setup: "1"
  - override /level: 3c
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: nsgaii

seeds: 4
episodes: 2500
plots: false
progress: false

hydra:
  sweep:
    dir: outputs/tune/level3
  sweeper:
    direction: [maximize, minimize]   # (r_avg, safmet)
    study_name: apf_level3
    storage: null
    n_trials: 40      # change with hydra.sweeper.n_trials=N
    n_jobs: 2
    sampler:
      seed: 0
      population_size: 10
    params:
      level: choice(3b, 3c)
      tau: tag(log, interval(1, 30))
      q: interval(0, 100)
