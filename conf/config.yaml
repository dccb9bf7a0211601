# apf primary config: every group is named here; the schema (apfcli/config.py) comes first
# so every key is type-checked. Top-level keys are documented in the README.
defaults:
  - apf_schema
  - setup: "1"
  - level: "1"
  - potential: thesis
  - reward: thesis
  - epsilon: thesis
  - escape: none
  - logger: none
  - limits: default
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

kappa: 15.0       # level 1: follow the potential action where |P_act| >= kappa
q: 40.0           # levels 2, 3x: potential gain
tau: 5.0          # levels 3x: softmax temperature
alpha: 0.1        # learning rate (not stated in the thesis)
gamma: 0.9        # discount (not stated in the thesis)
episodes: 2500
max_steps: 50     # moves per episode at most
eval_every: 100   # every N-th episode runs with eps = 0 (§7.1)
vmax: 3           # velocity bound per axis
seed: 0           # seeds are seed, seed+1, ..., seed+seeds-1
seeds: 1
plots: true       # false skips the figures
figures:          # how figures are written (apfcli/figures/style.py)
  format: png     # png | svg | pdf (vector: text stays text)
  dpi: 200        # pixels per inch of a PNG (print-ready)
progress: true    # rich progress bar
resume: false     # true: skip a job whose directory holds a complete run of the same config
q_init: uniform   # uniform (Appendix A) | potential: + q * P(s_a) of the initial belief (Wiewiora 2003)
quiet: false      # true: print nothing but warnings and errors

hydra:
  run:
    # apf_name: only letters, digits and ._+- of a name reach the path (apfcli/config.py)
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_setup${apf_name:${setup.name}}_L${apf_name:${level.name}}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    # the end of a sweep: one table of every job and what to run next (apfcli/ui/sweep.py)
    apf_sweep_summary:
      _target_: apfcli.ui.sweep.SweepSummary
    apf_guard:  # locks the run directory and checks the output location before Hydra writes
      _target_: apfcli.guard.RunDirGuard
