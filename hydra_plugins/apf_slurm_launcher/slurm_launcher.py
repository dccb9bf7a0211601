"""`hydra/launcher=apf_slurm`: submitit's Slurm launcher, with what an apf sweep needs.

    apf -m hydra/launcher=apf_slurm hydra.launcher.partition=short kappa=0,5,10 seeds=8

The jobs run exactly as with `submitit_slurm` (conf/hydra/launcher/apf_slurm.yaml: one array
task per Hydra job, the same job directories and results). What differs is around them
(`_core.py`): `resume=true` submits only the jobs without a complete run; the launcher
waits for every array task, however the others end; and a task that did not complete is
named with how it ended — timed out, interrupted (its interrupted.json), cancelled, out of
memory, failed — on one line each, then the sweep fails with one line saying how to finish
it. docs/integrations.md, "On a Slurm cluster".

Imported by Hydra's plugin scan at every `apf` start: it imports nothing heavy (the
submitit plugin's module imports submitit only when it launches). Without the `cluster`
extra it defines nothing.
"""
from typing import Any, Sequence

try:
    from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher
except ImportError:  # pip install 'apf[cluster]'
    SlurmLauncher = None  # type: ignore[assignment,misc]

if SlurmLauncher is not None:

    class ApfSlurmLauncher(SlurmLauncher):  # type: ignore[valid-type,misc]
        """submitit's SlurmLauncher; launch() is apf's (resume, waiting, reporting)."""

        def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Any:
            from ._core import launch

            return launch(self, job_overrides, initial_job_idx)
