# Parallel jobs on this machine with joblib (pip install 'apf[parallel]'):
#     apf -m hydra/launcher=apf_local kappa=0,5,10,15,20,25,30,35
#     apf -m hydra/launcher=apf_local hydra.launcher.n_jobs=4 ...
# One job is one config (all its seeds train as one vectorised batch in one process), so
# run as many jobs at once as there are cores; more only makes them compete.
defaults:
  - joblib

n_jobs: -1            # one worker process per core (-1 = all cores)
prefer: processes     # loky worker processes: the trainer holds the GIL, threads would not help
batch_size: 1         # hand out one job at a time: jobs are seconds long, not milliseconds
pre_dispatch: 2*n_jobs
verbose: 0
