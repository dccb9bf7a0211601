"""`hydra/launcher=batched`: every job of an apf sweep trains in one training pool.

    apf -m hydra/launcher=batched level=3b tau=1,5,15,20,30 q=0,1,20,40,60,100 seeds=4

Every seed of every job, whatever its world or settings, is an agent of one pool
(apfcli/run/feed.py, apfcli/learn/pool.py). A job that fails validation is left to fail in its
own task function, as with the basic launcher. The moment all seeds of a job are trained,
the job runs through Hydra's own `run_job` in a writer process while the pool trains on,
exactly as with the basic launcher (same directories, same .hydra/ files, same JobReturn
list in job order); its task function is handed the results trained for it
(apfcli.run.cli.run_job(cfg, trained=run)) and only writes its outputs. A seed's results are
the same bits alone or in any pool, so the outputs are those of the basic launcher.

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
    # pool processes (forked; -1 = one per core but at most one per feed.PROCESS_MIN_AGENTS
    # agents, 1 = the pool in this process): the queue of agents is dealt over them by
    # expected cost. The same bits however it is dealt
    n_jobs: int = -1
    # agents trained at once per pool at most (memory; the limits group lowers it); 0 = no
    # limit of its own
    max_agents: int = 0
    # writer processes (forked) that write each job's directory as soon as its seeds are
    # trained, while the pool goes on (figures dominate a sweep with plots=true): -1 = one
    # per core, N = N of them
    n_plot_jobs: int = -1
    # one progress line on stderr: agent-moves of the whole pool, jobs trained and written
    progress: bool = True


ConfigStore.instance().store(group="hydra/launcher", name="batched", node=BatchedLauncherConf)


class BatchedLauncher(Launcher):
    """Trains every job of a sweep in one pool, and writes each job as Hydra does the moment
    its seeds are trained."""

    def __init__(self, *, n_jobs: int, max_agents: int, n_plot_jobs: int,
                 progress: bool) -> None:  # Hydra passes every key of BatchedLauncherConf
        self.config: Optional[DictConfig] = None
        self.task_function: Optional[TaskFunction] = None
        self.hydra_context: Optional[HydraContext] = None
        self.n_jobs = int(n_jobs)
        self.max_agents = int(max_agents)
        self.n_plot_jobs = int(n_plot_jobs)
        self.progress = bool(progress)

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction,
              config: DictConfig) -> None:
        """Keep Hydra's context for launch."""
        self.config = config
        self.hydra_context = hydra_context
        self.task_function = task_function

    def launch(self, job_overrides: Sequence[Sequence[str]],
               initial_job_idx: int) -> Sequence[JobReturn]:
        """Run the jobs (see _core.launch)."""
        from . import _core

        launcher: Any = self
        return _core.launch(launcher, job_overrides, initial_job_idx)
