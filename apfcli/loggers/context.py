"""A job's place in the tracking stores, read from Hydra: one experiment per sweep, one run per job.

Inside a multirun the experiment (MLflow) or group (W&B) is the sweep directory and the run
is named by its job number and the overrides that set it apart from the sweep's other jobs
(those the sweep's own command line, kept in `<sweep dir>/multirun.yaml`, does not hold
verbatim: `kappa=10`, not the `kappa=0,10,20` that made it). A single run belongs to the
experiment "apf" and is named after its directory.
"""
from __future__ import annotations

from pathlib import Path

from .record import NAME_SKIPS, JobContext

SINGLE_EXPERIMENT = "apf"


def _key(override: str) -> str:
    return override.lstrip("+~").split("=", 1)[0].split(".", 1)[0].split("/", 1)[0]


def _sweep_overrides(sweep_dir: Path) -> list[str]:
    """The sweep's own command-line overrides, or [] if multirun.yaml cannot be read."""
    try:
        import yaml

        cfg = yaml.safe_load((sweep_dir / "multirun.yaml").read_text())
        return [str(o) for o in cfg["hydra"]["overrides"]["task"]]
    except Exception:  # noqa: BLE001 — only the run's name depends on it
        return []


def run_name(num: int, job_overrides: list[str], sweep_overrides: list[str]) -> str:
    """`<num>: <overrides of this job that the sweep's command line does not hold>`."""
    shown = [o for o in job_overrides if _key(o) not in NAME_SKIPS]
    own = [o for o in shown if o not in sweep_overrides] or shown
    return f"{num}: {' '.join(own)}" if own else str(num)


def context_of(job_dir: Path) -> JobContext:
    """The JobContext of the running Hydra job (or of a directory outside Hydra)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    job_dir = Path(job_dir)
    try:
        hc = HydraConfig.get()
        own = Path(str(hc.runtime.output_dir)).resolve() == job_dir.resolve()
    except Exception:  # noqa: BLE001 — outside Hydra: a library caller
        own = False
    if not own:  # not the running job's directory (or no job is running)
        return JobContext(job_dir, SINGLE_EXPERIMENT, job_dir.name)
    overrides = [str(o) for o in hc.overrides.task]
    if hc.mode != RunMode.MULTIRUN:
        return JobContext(job_dir, SINGLE_EXPERIMENT, job_dir.name, overrides=overrides)
    sweep = str(hc.sweep.dir)
    num = int(hc.job.num)
    return JobContext(job_dir, sweep, run_name(num, overrides, _sweep_overrides(Path(sweep))),
                      job_num=num, sweep_dir=sweep, overrides=overrides)
