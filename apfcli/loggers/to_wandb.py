"""logger=wandb: one Weights & Biases run per job, grouped by sweep; offline unless told otherwise.

`mode: offline` (the default) needs no account and no network: the run is written to
`<job>/wandb/offline-run-*/` and `wandb sync <job>/wandb/offline-run-*` uploads it later;
`mode: online` logs to the W&B server directly. The config is the run's config, the step
metrics are logged per step, the final metrics are the run's summary and each figure is an
image. The group is the sweep directory. A rerun of the job replaces its offline run.

W&B takes about a millisecond per logged step, so `every` defaults to 10 here.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from .registry import backend

MODES = ("offline", "online", "disabled")


@dataclass
class WandbOptions:
    """conf/logger/wandb.yaml."""

    project: str = "apf"
    entity: Optional[str] = None  # None: the account's default
    mode: str = "offline"  # offline | online | disabled
    group: Optional[str] = None  # None: the sweep directory ("apf" for a single run)
    tags: list[str] = field(default_factory=list)
    every: int = 10  # log the mean of each block of `every` episodes
    per_seed: bool = True  # also each seed's series (jobs of several seeds)
    figures: bool = True  # the run's figures as images

    def check(self) -> Optional[str]:
        """What is wrong, as "<key>: <what>", or None."""
        if self.mode not in MODES:
            return f"mode: must be one of {', '.join(MODES)}, got {self.mode!r}"
        return None


@backend("wandb", WandbOptions, requires=("wandb",), extra="wandb")
def write_wandb(rec, opts: WandbOptions) -> str:
    """Log the job as one W&B run (module docstring)."""
    import wandb

    job_dir = rec.context.job_dir
    if opts.mode == "offline":
        shutil.rmtree(job_dir / "wandb", ignore_errors=True)
    settings = wandb.Settings(silent=True, console="off", save_code=False, disable_git=True,
                              x_disable_stats=True, x_disable_machine_info=True)
    run = wandb.init(project=opts.project, entity=opts.entity, mode=opts.mode,
                     group=opts.group or rec.context.experiment, name=rec.context.run_name,
                     dir=str(job_dir), config=rec.config, tags=list(opts.tags) or None,
                     job_type="train", settings=settings)
    try:
        by_step: dict[int, dict] = {}
        for s in rec.series(opts.every, opts.per_seed):
            for step, v in zip(s.steps.tolist(), s.values.tolist()):
                by_step.setdefault(step, {})[s.name] = v
        last = rec.episodes
        if opts.figures and rec.figures:
            by_step.setdefault(last, {}).update(
                {f"figures/{p.stem}": wandb.Image(str(p)) for p in rec.figures})
        for step in sorted(by_step):
            run.log(by_step[step], step=step)
        run.summary.update(rec.finals(opts.per_seed))
    except BaseException:
        run.finish(exit_code=1)
        raise
    where = Path(run.dir).parent if opts.mode == "offline" else (run.url or opts.project)
    run.finish()
    return str(where)
