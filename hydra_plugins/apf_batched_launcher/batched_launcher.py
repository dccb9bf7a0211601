"""`hydra/launcher=batched`: the jobs of an apf sweep train together, as one batch per group.

    apf -m hydra/launcher=batched level=3b tau=1,5,15,20,30 q=0,1,20,40,60,100 seeds=4

Jobs whose configs agree on everything but the per-agent keys (kappa, q, tau, alpha, gamma,
level, epsilon, episodes, seed, seeds, q_init; _core.AGENT_KEYS) share a world and the
trainer's `Shared` settings, so all their seeds train in one vectorised batch
(apfcli.trainer.train). A job that fails validation is left to fail in its own task
function, as with the basic launcher. Then every job runs
through Hydra's own `run_job`, exactly as with the basic launcher (same directories, same
.hydra/ files, same JobReturn list in job order); its task function is handed the results
trained for it (apfcli.cli.run_job(cfg, trained=run)) and only writes its outputs. A seed's results are
the same bits alone or inside any batch, so the outputs are those of the basic launcher.

This module is imported by Hydra's plugin scan in every `apf` start, so it imports nothing
heavy; the work is in `_core.py`, which the scan skips. (No `from __future__ import
annotations` here: Hydra's scan runs the module before it is in sys.modules, and
dataclasses cannot read string annotations then.)
"""
from dataclasses import dataclass
from typing import Any, Optional, Sequence

from hydra.core.config_store import ConfigStore
from hydra.core.utils import JobReturn
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig


@dataclass
class BatchedLauncherConf:
    """hydra/launcher=batched: its options."""

    _target_: str = "hydra_plugins.apf_batched_launcher.batched_launcher.BatchedLauncher"
    # processes that train batches at once (forked workers; -1 = one per core, 1 = all in
    # this process): groups train side by side, and a group is split over them only into
    # batches of 256 agents or more. The same bits however the jobs are batched
    n_jobs: int = -1
    # agents (jobs x seeds) per trainer batch at most (memory); 0 = no limit
    max_agents: int = 0
    # processes that write the job directories after training (figures dominate a sweep
    # with plots=true): -1 = one per core (forked workers; one core: this process), 1 = in
    # this process, >1 = that many forked workers
    n_plot_jobs: int = -1
    # one rich progress line per group on stderr (the jobs' own bars are off)
    progress: bool = True


ConfigStore.instance().store(group="hydra/launcher", name="batched", node=BatchedLauncherConf)


class BatchedLauncher(Launcher):
    """Trains a sweep's compatible jobs as one numpy batch, then writes each job as Hydra does."""

    def __init__(self, n_jobs: int = -1, max_agents: int = 0, n_plot_jobs: int = -1,
                 progress: bool = True) -> None:
        self.config: Optional[DictConfig] = None
        self.task_function: Optional[TaskFunction] = None
        self.hydra_context: Optional[HydraContext] = None
        self.n_jobs = int(n_jobs)
        self.max_agents = int(max_agents)
        self.n_plot_jobs = int(n_plot_jobs)
        self.progress = bool(progress)

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction,
              config: DictConfig) -> None:
        """Keep Hydra's context for launch, and ask apf's config loader (apfcli.preflight.
        KeepingLoader, when apf started the sweep) to keep the sweeper's compositions."""
        self.config = config
        self.hydra_context = hydra_context
        self.task_function = task_function
        keep = getattr(hydra_context.config_loader, "keep", None)
        if keep is not None:
            keep(config)

    def launch(self, job_overrides: Sequence[Sequence[str]],
               initial_job_idx: int) -> Sequence[JobReturn]:
        """Run the jobs (see _core.launch)."""
        from . import _core

        launcher: Any = self
        return _core.launch(launcher, job_overrides, initial_job_idx)
