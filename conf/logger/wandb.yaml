# logger=wandb: one Weights & Biases run per job, grouped by sweep (apfcli/loggers/to_wandb.py).
# Offline by default: <job>/wandb/offline-run-*/, upload later with `wandb sync`.
# Needs: pip install 'apf[wandb]'
wandb:
  project: apf
  entity: null      # null: the account's default
  mode: offline     # offline | online | disabled
  group: null       # null: the sweep directory ("apf" for a single run)
  tags: []
  every: 10         # log the mean of each block of 10 episodes
  per_seed: true    # also each seed's series (jobs of several seeds)
  figures: true     # the run's figures as images
