# logger=csv: <job>/csv/{metrics,final,params}.csv (apfcli/loggers/to_csv.py, docs/tracking.md)
csv:
  every: 1          # log the mean of each block of `every` episodes (1: every episode)
  per_seed: true    # also each seed's series (jobs of several seeds)
