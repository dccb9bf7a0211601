# @package _global_
# Multi-objective tuning of level 1 (pip install 'apf[tune]'): Optuna's NSGA-II searches
# κ ∈ [0, 35] for the Pareto front of (r_avg ↑, safmet ↓), the two numbers `apf` returns
# (apfcli.run.cli.run_job), i.e. the κ trade-off of thesis Fig. 7.8 found by a tuner.
#     apf -m +experiment=tune_level1                        # 40 trials
#     apf -m +experiment=tune_level1 hydra.sweeper.n_trials=200 seeds=8
#     apf -m +experiment=tune_level1 "hydra.sweeper.params.kappa='interval(5,20)'"
#     python -m apfcli.report.pareto outputs/tune/level1 outputs/thesis/kappa_tradeoff
# The sweep directory gets one job directory per trial and optimization_results.yaml (the
# Pareto solutions). Trials run hydra.sweeper.n_jobs at a time through the launcher, so
# `hydra/launcher=joblib` on the command line runs them in parallel.
defaults:
  - override /setup: "1"
  - override /level: "1"
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: nsgaii

seeds: 4          # seeds per trial: the objectives are means over these
episodes: 2500
plots: false      # trials are many; figures are for the runs you pick afterwards
progress: false

hydra:
  sweep:
    dir: outputs/tune/level1
  sweeper:
    direction: [maximize, minimize]   # (r_avg, safmet), in the order run_job returns them
    study_name: apf_level1
    storage: null     # e.g. sqlite:///outputs/tune/level1.db to keep and resume the study
    n_trials: 40      # change with hydra.sweeper.n_trials=N
    n_jobs: 2         # trials asked of Optuna at once (one launcher batch)
    sampler:
      seed: 0
      population_size: 10   # NSGA-II generation size: 40 trials = 4 generations
    params:
      kappa: interval(0, 35)
