# logger=tensorboard: <job>/tensorboard/events.out.tfevents.* (apfcli/loggers/to_tensorboard.py);
# tensorboard --logdir <sweep dir>. Needs the extra: pip install 'apf[tensorboard]'
tensorboard:
  every: 1          # log the mean of each block of `every` episodes (1: every episode)
  per_seed: true    # also each seed's series (jobs of several seeds)
  figures: true     # the run's figures as images
