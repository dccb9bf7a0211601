# apf primary config: every group is named here; the schema (apfcli/run/config.py) comes first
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

# The top-level keys (kappa, q, tau, alpha, gamma, episodes, max_steps, ...) and their
# defaults are the schema's, written once there (apfcli/run/config.py, ApfConfig): apf --help
# and the README's key table list them.

hydra:
  run:
    # apf_name: only letters, digits and ._+- of a name reach the path (apfcli/run/config.py)
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_setup${apf_name:${setup.name}}_L${apf_name:${level.name}}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    # the end of a sweep: one table of every job and what to run next (apfcli/run/ui/sweep.py)
    apf_sweep_summary:
      _target_: apfcli.run.ui.sweep.SweepSummary
    apf_guard:  # locks the run directory and checks the output location before Hydra writes
      _target_: apfcli.run.guard.RunDirGuard
