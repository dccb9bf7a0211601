"""`hydra/launcher=apf_slurm`: an apf sweep as Slurm job arrays (submitit), resumable."""
