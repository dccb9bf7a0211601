# A Slurm cluster through submitit (pip install 'apf[cluster]'); start from this and set
# your partition/account:
#     apf -m hydra/launcher=apf_slurm hydra.launcher.partition=short \
#         hydra.sweep.dir=/scratch/$USER/apf/sweep1 kappa='range(0,36)' seed='range(0,800,8)' seeds=8
# Hydra submits the sweep as one Slurm job array (one array task per Hydra job) and waits
# for it; hydra.sweeper.max_batch_size=N splits a long sweep into arrays of N (stay below
# the cluster's MaxArraySize). See docs/integrations.md.
defaults:
  - submitit_slurm

# submitit's SlurmLauncher with apf's launch(): resume=true submits only the jobs without a
# complete run, every array task is waited for, and one that did not complete is named with
# how it ended (timed out, interrupted, cancelled, out of memory, failed)
_target_: hydra_plugins.apf_slurm_launcher.slurm_launcher.ApfSlurmLauncher

timeout_min: 30        # per job; a setup-1 job of 2500 episodes and 8 seeds trains in seconds
cpus_per_task: 1       # the trainer is one numpy process; more cores do not speed a job up
tasks_per_node: 1
mem_gb: 1              # peak RSS: 11x11, 8 seeds ~0.07 GB (0.14 GB with plots); 41x41, 8 seeds ~0.33 GB
nodes: 1
name: apf              # the Slurm job name (squeue)
array_parallelism: 256 # at most this many array tasks run at once (Slurm's %N on --array)
partition: null        # your cluster's partition, e.g. hydra.launcher.partition=short
account: null
qos: null
max_num_timeout: 0     # a job cut by the time limit is not requeued
# no early warning signal (submitit's USR2): an apf job cannot checkpoint mid-training; at
# its time limit Slurm's SIGTERM stops it within a second, leaving its interrupted.json
signal_delay_s: 0
stderr_to_stdout: true
# per-job stdout/stderr and pickles: <sweep dir>/.submitit/<array id>_<task>/
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
setup:                 # shell lines run in the sbatch script before the job starts
  - export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
additional_parameters: {}   # any other sbatch option, e.g. {mail-type: END, mail-user: me@x}
