"""The apf Slurm launcher's work. Hydra's plugin scan skips `_` modules, so submitit, rich
and apfcli load only when a sweep asks for `hydra/launcher=apf_slurm`.

launch():
1. with `resume=true`, the jobs whose directory holds a complete run of the same config
   (apfcli.run.rundir.resume_check) are not submitted: each returns its stored objectives;
2. the others go to Slurm as one job array, exactly as submitit's launcher submits them
   (the executor built as hydra-submitit-launcher 1.2.0 builds it; each task runs Hydra's
   run_job in the launcher's own `__call__`);
3. the launcher waits for every task (sacct at most every POLL_S, one call for the whole
   array), not only up to the first that failed;
4. a task that left no result is classified by its Slurm state and its job directory: its
   interrupted.json (apf's own note, written when Slurm's SIGTERM arrived) gets the Slurm
   job id, state and log, or, if the task left none, one is written. Each such job is named
   on one line, and every failed job returns one line for the sweep (SlurmJobsFailed)
   saying how to finish it: the basic sweeper raises it (apf exits 1), Optuna's marks the
   trial failed. The jobs that completed keep their directories.
"""
from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, JobStatus, filter_overrides
from hydra.errors import CompactHydraException
from omegaconf import DictConfig, OmegaConf, open_dict, read_write

log = logging.getLogger(__name__)

POLL_S = 5.0  # sacct at most this often while waiting for the array
DEFAULT_SUBDIR = "${hydra.job.num}"
# Slurm's job states (sacct) of a task that ended without a result, as a sweep reports them
ENDED = {"TIMEOUT": "timed out", "CANCELLED": "cancelled", "OUT_OF_MEMORY": "out of memory",
         "PREEMPTED": "preempted", "NODE_FAIL": "lost with its node", "BOOT_FAIL": "not started",
         "DEADLINE": "past its deadline", "FAILED": "failed"}


class SlurmJobsFailed(CompactHydraException):
    """Some jobs of the sweep did not complete on Slurm (their lines were printed)."""


@dataclass
class _Job:
    idx: int
    overrides: list[str]
    outdir: Path | None = None
    what: str = ""  # its line, if it did not complete
    kind: str = ""  # how it ended, in a word or two: "timed out", "interrupted (SIGTERM)"


def launch(launcher: Any, job_overrides: Sequence[Sequence[str]],
           initial_job_idx: int) -> list[JobReturn]:
    """ApfSlurmLauncher.launch (module docstring)."""
    from rich.console import Console
    from rich.markup import escape

    cfg = launcher.config
    sweep = Path(str(cfg.hydra.sweep.dir))
    sweep.mkdir(parents=True, exist_ok=True)
    if "mode" in cfg.hydra.sweep:  # as submitit's launcher
        sweep.chmod(int(str(cfg.hydra.sweep.mode), 8))
    console = Console(stderr=True)
    jobs = [_Job(initial_job_idx + i, list(o)) for i, o in enumerate(job_overrides)]
    rets: dict[int, JobReturn] = {}
    if cfg.get("resume"):
        for j in jobs:
            got = _complete(launcher, j)
            if got is not None:
                rets[j.idx] = got
                log.info(f"\t#{j.idx} : {' '.join(filter_overrides(j.overrides))} (complete: not submitted)")
        if rets:
            console.print(f"apf_slurm: {len(rets)} of {len(jobs)} job(s) complete in {sweep} "
                          "(resume=true): not submitted", highlight=False, soft_wrap=True)
    todo = [j for j in jobs if j.idx not in rets]
    if todo:
        for j, ret in zip(todo, _run(launcher, todo, console)):
            rets[j.idx] = ret
    bad = [j for j in jobs if rets[j.idx].status != JobStatus.COMPLETED]
    for j in bad:
        console.print(f"[bold red]apf: error:[/] {escape(j.what)}", highlight=False, soft_wrap=True)
    if bad:  # every failed job returns the sweep's line: the sweeper decides (the basic
        # one raises the first failed job's return value, Optuna's marks the trial failed)
        kinds: dict[str, int] = {}
        for j in bad:
            kinds[j.kind] = kinds.get(j.kind, 0) + 1
        line = (f"apf: error: {len(bad)} of {len(jobs)} job(s) did not complete on Slurm ("
                + ", ".join(f"{n} {k}" for k, n in kinds.items())
                + f"); finish the sweep with resume=true hydra.sweep.dir={sweep} (only the "
                "jobs without a complete run are submitted again)")
        for j in bad:
            err = SlurmJobsFailed(line)
            own = rets[j.idx]._return_value
            err.__cause__ = own if isinstance(own, BaseException) else None
            rets[j.idx].return_value = err
    return [rets[j.idx] for j in jobs]


def _run(launcher: Any, todo: list[_Job], console) -> list[JobReturn]:
    """Submit `todo` as one array, wait for every task, each task's JobReturn."""
    executor = _executor(launcher)
    params = []
    for j in todo:
        log.info(f"\t#{j.idx} : {' '.join(filter_overrides(j.overrides))}")
        params.append((j.overrides, "hydra.sweep.dir", j.idx, f"job_id_for_{j.idx}",
                       Singleton.get_state()))
    t0 = time.perf_counter()
    subs = executor.map_array(launcher, *zip(*params))
    array = subs[0].job_id.split("_")[0]
    console.print(f"apf_slurm: {len(subs)} job(s) submitted as Slurm array {array} "
                  f"({time.perf_counter() - t0:.2f} s); waiting for them", highlight=False,
                  soft_wrap=True)
    try:
        _wait(subs)
    except KeyboardInterrupt:
        console.print(f"apf_slurm: stopped waiting; array {array} goes on running on Slurm "
                      f"(scancel {array} stops it)", highlight=False, soft_wrap=True)
        raise
    return [_outcome(launcher, j, s) for j, s in zip(todo, subs)]


def _executor(launcher: Any):
    """submitit's executor, set up as hydra-submitit-launcher 1.2.0's launch() sets it up."""
    import submitit

    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf

    params = dict(launcher.params)
    init = {"folder": params.pop("submitit_folder"),
            "slurm_max_num_timeout": params.pop("max_num_timeout")}
    executor = submitit.AutoExecutor(cluster="slurm", **init)
    base = set(OmegaConf.structured(BaseQueueConf).keys())
    executor.update_parameters(**{k if k in base else f"slurm_{k}": v for k, v in params.items()})
    return executor


def _wait(subs: list) -> None:
    """Until every task has a result or Slurm says it ended."""
    watcher = type(subs[0]).watcher
    last = 0.0
    while True:
        if time.monotonic() - last >= POLL_S:
            watcher.update()  # one sacct call for every task not known to have ended
            last = time.monotonic()
        if all(s.paths.result_pickle.exists() or watcher.is_done(s.job_id, mode="cache")
               for s in subs):
            return
        time.sleep(0.5)


def _outcome(launcher: Any, j: _Job, sub) -> JobReturn:
    """The task's JobReturn, or a FAILED one naming how it ended (j.what)."""
    from submitit.core.utils import UncompletedJobError

    state = sub.watcher.get_state(sub.job_id, mode="cache")
    label = f"sweep job {j.idx} ({' '.join(filter_overrides(j.overrides))})"
    if sub.paths.result_pickle.exists() or state == "COMPLETED":
        try:
            ret = sub.results()[0]
        except UncompletedJobError:
            ret = None
        except Exception as e:  # noqa: BLE001 — the task raised outside Hydra's run_job
            ret = JobReturn(overrides=j.overrides, status=JobStatus.FAILED, _return_value=e)
            j.kind = "failed"
            j.what = f"{label}: failed on Slurm ({type(e).__name__}); its log: {sub.paths.stdout}"
            return ret
        if ret is not None:
            if ret.status != JobStatus.COMPLETED:
                err = ret._return_value
                if isinstance(err, UncompletedJobError) and "timed-out" in str(err):
                    # submitit's own time-limit signal (signal_delay_s before the limit)
                    j.what = _ended(launcher, j, sub, "TIMEOUT", label)
                else:
                    j.kind = "failed"
                    msg = str(err).removeprefix("apf: error: ")
                    j.what = f"{label}: failed: {msg}" if label not in msg else msg
            return ret
    j.what = _ended(launcher, j, sub, state or "UNKNOWN", label)
    return JobReturn(overrides=j.overrides, status=JobStatus.FAILED,
                     _return_value=RuntimeError(j.what))


def _ended(launcher: Any, j: _Job, sub, state: str, label: str) -> str:
    """The line of a task that ended without a result; its note gets the Slurm facts."""
    from apfcli.atomic import atomic_write_json
    from apfcli.run.rundir import INTERRUPTED, SUMMARY, write_interrupted

    key = state.split()[0]  # "CANCELLED by 0"
    how = ENDED.get(key, key.lower())
    if key == "TIMEOUT":
        how += f" (timeout_min={launcher.params.get('timeout_min')})"
    elif key == "OUT_OF_MEMORY":
        how += f" (mem_gb={launcher.params.get('mem_gb')})"
    outdir = _outdir(launcher, j)
    slurm = {"job_id": sub.job_id, "state": state, "log": str(sub.paths.stdout)}
    note = outdir / INTERRUPTED
    found = _read_json(note)
    if isinstance(found, dict):
        if key not in ("TIMEOUT", "PREEMPTED", "OUT_OF_MEMORY"):
            how = f"interrupted ({found.get('reason', '?')})"
        atomic_write_json(note, {**found, "slurm": slurm, "complete": False})
    elif outdir.is_dir() and not (outdir / SUMMARY).exists():
        write_interrupted(outdir, {"reason": f"Slurm {state}", "stage": "ended by Slurm",
                                   "slurm": slurm, **_saved_config(outdir)})
    j.kind = how.split(" (timeout_min")[0].split(" (mem_gb")[0]
    where = f"see {note}" if note.exists() else f"its log: {sub.paths.stdout}"
    return (f"{label}: {how} on Slurm (array task {sub.job_id}, state {state}); no "
            f"summary.json, {where}")


def _outdir(launcher: Any, j: _Job) -> Path:
    """The job's directory: hydra.sweep.dir/<job number>, or its own subdir, composed."""
    if j.outdir is None:
        cfg = launcher.config
        sub = OmegaConf.to_container(cfg.hydra.sweep, resolve=False).get("subdir")
        if sub == DEFAULT_SUBDIR:
            j.outdir = Path(str(cfg.hydra.sweep.dir)) / str(j.idx)
        else:
            j.outdir = Path(_task(launcher, j)[1])
    return j.outdir


def _task(launcher: Any, j: _Job) -> tuple[DictConfig, str]:
    """The job's task config (as run_job hands it over, resolved) and its directory."""
    config = launcher.hydra_context.config_loader.load_sweep_config(launcher.config, j.overrides)
    with open_dict(config):
        config.hydra.job.id = f"job_id_for_{j.idx}"
        config.hydra.job.num = j.idx
    hc = HydraConfig.instance()
    orig = hc.cfg
    hc.set_config(config)
    try:
        outdir = str(Path(str(config.hydra.sweep.dir)) / str(config.hydra.sweep.subdir))
        task = OmegaConf.create(OmegaConf.to_container(config, resolve=True))
        with read_write(task), open_dict(task):
            del task["hydra"]
        return task, outdir
    finally:
        hc.cfg = orig


def _complete(launcher: Any, j: _Job) -> JobReturn | None:
    """With resume=true: the JobReturn of a job complete on disk (not submitted), else None."""
    from apfcli.run.config import map_rows, to_plain, validate
    from apfcli.run.rundir import SUMMARY, resume_check

    if not (_outdir(launcher, j) / SUMMARY).exists():
        return None
    try:
        task, outdir = _task(launcher, j)
        validate(task)
        rows = map_rows(task)[0]
        plain = to_plain(task)
    except Exception:  # noqa: BLE001 — a bad config: the job itself reports it on Slurm
        return None
    if not plain.get("resume"):
        return None
    done = resume_check(Path(outdir), plain, rows)[0]
    if done is None:
        return None
    m = done["metrics"]
    return JobReturn(overrides=j.overrides, cfg=task, working_dir=outdir, status=JobStatus.COMPLETED,
                     task_name=str(launcher.config.hydra.job.name),
                     _return_value=(m["r_avg"]["mean"], m["safmet"]["mean"]))


def _read_json(p: Path) -> Any:
    try:
        return json.loads(Path(p).read_text())
    except (OSError, ValueError):
        return None


def _saved_config(d: Path) -> dict:
    """{"config": ...} from the job's .hydra/config.yaml, {} if there is none."""
    import yaml

    try:
        c = yaml.safe_load((d / ".hydra" / "config.yaml").read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return {"config": c} if isinstance(c, dict) else {}
