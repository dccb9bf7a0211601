"""The batched launcher's work. Hydra's plugin scan skips `_` modules, so numpy, rich and
apfcli load only when a sweep asks for `hydra/launcher=batched`.

launch() in four steps:
1. compose every job's config as the basic launcher does (load_sweep_config, hydra.job.id
   = hydra.job.num = idx; the sweeper's own composition of the job when apf's config
   loader kept it, see _load_sweep_config) and plan it: validate its task config, and key it by the config
   without the per-agent keys (AGENT_KEYS). A job that fails validation is left alone: it
   fails in its own task function, exactly as with the basic launcher;
2. cut each group of jobs with the same key into batches (whole jobs; max_agents agents at
   most; up to one batch per worker process, of MIN_BATCH agents or more);
3. train the batches, n_jobs at once in forked processes, and keep every job's Run with
   the job;
4. run every job through Hydra's run_job in job order (by default in one forked process
   per core, n_plot_jobs), its task function apf's own `apfcli.cli.run_job(cfg,
   trained=run)`, so the job only validates its config and writes the outputs. The figures
   that depend on the map alone are drawn once per map before the fork, so every worker
   inherits them (apfcli.figures.draw_map_figures).
A batch that cannot train (its world fails to build, or the trainer raises) hands no Run to
its jobs: they train one by one inside their task functions, as with the basic launcher.
Any batching gives the same bits (apfcli.trainer), so how jobs are cut changes only time.

A job to be trained holds its directory's lock (apfcli/lock.py) from its plan to its
write: another apf running into the same sweep directory leaves it alone (and this one
leaves alone the jobs another holds). Batches are cut so that the estimated memory of
those trained at once stays within limits.memory_gb (apfcli/limits.py). On SIGINT or
SIGTERM every job planned but not written gets its interrupted.json.
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import copy
import functools
import io
import json
import logging
import math
import multiprocessing
import os
import pickle
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, configure_log, filter_overrides, run_job, setup_globals
from omegaconf import DictConfig, OmegaConf, open_dict, read_write
from rich.console import Console

from apfcli import cli as apfcli_cli
from apfcli import limits, lock, signals
from apfcli import run as apfrun
from apfcli.config import ConfigError, map_rows, to_plain, validate
from apfcli.learn import train as train_batch
from apfcli.run import world_from_config
from apfcli.world import parse_map

log = logging.getLogger(__name__)

# Keys that may differ between the agents of one trainer batch (AgentSpec), or that do not
# change training (plots, progress, resume, logger). Jobs whose configs agree on every other key
# share the world (setup, potential, reward, goal, vmax) and the trainer's Shared settings
# (max_steps, eval_every, potential prior/outside, start, ...). Any other key, including
# keys added to the schema later, splits groups: what is not known to be per-agent is not
# shared.
AGENT_KEYS = ("kappa", "q", "tau", "alpha", "gamma", "level", "epsilon", "episodes", "seed",
              "seeds", "q_init", "plots", "progress", "resume", "quiet", "logger")
# A group is split over worker processes only into batches of at least this many agents.
# A batch costs about a fixed part (the lock-step loop: ~5 s for 2500 episodes of setup 1)
# plus a small part per agent (~0.02 s): 120 agents take ~6.3 s of CPU, 60 take ~6 s, 480
# take ~14 s. Halving a batch of fewer than a few hundred agents nearly doubles the CPU it
# needs, so only a larger group, or several groups, use the worker processes.
MIN_BATCH = 256


@dataclass
class Job:
    """One job of the sweep: its composed config, its plan and, once trained, its Run."""

    idx: int  # hydra.job.num
    config: DictConfig  # the composed sweep config, handed to run_job unchanged
    task: Optional[DictConfig] = None  # what the task function gets: config minus hydra
    plain: Optional[dict] = None  # task, resolved
    outdir: str = ""  # the job's directory, as run_job will name it
    group: Optional[str] = None  # None: not batched (failed validation, resumed, held)
    run: Any = None  # its apfcli.run.Run, once its batch has trained
    batch: Any = None  # its Batch

    @property
    def agents(self) -> int:
        return int(self.task.seeds)


@dataclass
class Batch:
    """Jobs that train as one trainer batch."""

    id: int
    group: int
    jobs: list[Job]
    done: int = 0  # episodes trained so far
    total: int = field(init=False)

    def __post_init__(self) -> None:
        self.total = sum(int(j.task.episodes) * j.agents for j in self.jobs)


def launch(launcher: Any, job_overrides: Sequence[Sequence[str]],
           initial_job_idx: int) -> Sequence[JobReturn]:
    """BatchedLauncher.launch: compose, batch, train, then every job through run_job; on
    SIGINT/SIGTERM, a note for every job planned but not written."""
    jobs: list[Job] = []
    stage = {"name": "composing the jobs", "t0": time.time()}
    try:
        return _launch(launcher, job_overrides, initial_job_idx, jobs, stage)
    except KeyboardInterrupt:
        _interrupted(jobs, stage)
        raise
    except SystemExit:
        if signals.Stop.requested():  # a job reported its own interrupt and exited
            _interrupted(jobs, stage)
        raise
    finally:
        for j in jobs:
            if j.outdir:
                lock.release(Path(j.outdir))


def _interrupted(jobs: list[Job], stage: dict) -> None:
    """interrupted.json for every job that was to be trained and has no summary (or note)."""
    from apfcli.rundir import INTERRUPTED, read_summary, write_interrupted

    signals.stopping()
    notes = []
    for j in jobs:
        d = Path(j.outdir) if j.outdir else None
        if j.group is None or d is None or read_summary(d) is not None \
                or (d / INTERRUPTED).exists():
            continue
        b = j.batch
        notes.append(write_interrupted(d, {
            "reason": signals.Stop.name(), "stage": stage["name"], "episodes_done": None,
            "episodes_total": int(j.task.episodes) * j.agents,
            "batch_episodes_done": b.done if b else None,
            "batch_episodes_total": b.total if b else None,
            "seconds": round(time.time() - stage["t0"], 3), "config": j.plain}))
    if notes and not signals.Stop.reported:
        sweep = Path(notes[0]).parent.parent
        Console(stderr=True).print(
            f"[bold yellow]apf: interrupted ({signals.Stop.name()})[/] while "
            f"{stage['name']}: {len(notes)} job(s) have interrupted.json; finish the sweep "
            f"with resume=true hydra.sweep.dir={sweep}", highlight=False, soft_wrap=True)
        signals.Stop.reported = True


def _launch(launcher: Any, job_overrides: Sequence[Sequence[str]], initial_job_idx: int,
            jobs: list, stage: dict) -> Sequence[JobReturn]:
    """launch's work; `jobs` and `stage` are kept current for the notes of an interrupt."""
    setup_globals()
    assert launcher.config is not None and launcher.hydra_context is not None
    assert launcher.task_function is not None
    cfg = launcher.config
    configure_log(cfg.hydra.hydra_logging, cfg.hydra.verbose)
    Path(str(cfg.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
    n = len(job_overrides)
    workers = _workers(launcher.n_jobs, n)
    log.info(f"Launching {n} jobs in batches")
    console = Console(stderr=True)
    visible = launcher.progress and not cfg.get("quiet", False)
    times: dict[str, float] = {}

    # 1. compose and plan (a job that fails to compose ends the sweep after the jobs
    # before it, as in the basic launcher)
    t = time.perf_counter()
    compose_error: Optional[BaseException] = None
    for i, overrides in enumerate(job_overrides):
        idx = initial_job_idx + i
        log.info(f"\t#{idx} : {' '.join(filter_overrides(overrides))}")
        try:
            sweep_config = _load_sweep_config(launcher, list(overrides))
        except Exception as e:
            compose_error = e
            break
        with open_dict(sweep_config):
            sweep_config.hydra.job.id = idx
            sweep_config.hydra.job.num = idx
        jobs.append(Job(idx, sweep_config))
        _plan(jobs[-1])
    times["compose"] = time.perf_counter() - t

    # 2. batches, 3. train
    t = time.perf_counter()
    groups = _groups([j for j in jobs if j.group is not None])
    batches = [b for g, members in enumerate(groups)
               for b in _cut(members, g, _max_agents(launcher.max_agents, members, workers),
                             workers)]
    for i, b in enumerate(batches):
        b.id = i
        for j in b.jobs:
            j.batch = b
    stage["name"] = "training in batches"
    workers = min(workers, len(batches))
    pool = None
    if workers > 1:  # fork now: before the progress bar starts its thread
        _FORK["done"] = multiprocessing.get_context("fork").Array("q", len(batches),
                                                                  lock=False)
        pool = _pool(workers)
    ok = False
    try:
        with _bar(console, visible) as bar:
            lines = [bar.add_task(_label(g, members, [b for b in batches if b.group == g]),
                                  total=sum(b.total for b in batches if b.group == g),
                                  unit="episodes") for g, members in enumerate(groups)]

            def show() -> None:
                for g, line in enumerate(lines):
                    bar.update(line, completed=sum(b.done for b in batches if b.group == g))

            _train_all(pool, batches, show)
        ok = True
    finally:
        if pool is not None:
            _close(pool, ok)
        _FORK.clear()
    times["train"] = time.perf_counter() - t

    # 4. write: Hydra's run_job per job
    stage["name"] = "writing the job directories"
    t = time.perf_counter()
    runs = _run_jobs(launcher, jobs, console, visible)
    times["write"] = time.perf_counter() - t
    if visible:
        console.print(f"[dim]batched launcher: {len(jobs)} jobs, {len(groups)} group(s), "
                      f"{len(batches)} batch(es), {max(workers, 1)} process(es) · "
                      + " · ".join(f"{k} {v:.2f} s" for k, v in times.items()) + "[/]",
                      highlight=False, soft_wrap=True)
    if compose_error is not None:
        raise compose_error
    return runs


# --------------------------------------------------------------------------- compose

def _load_sweep_config(launcher: Any, overrides: list[str]) -> DictConfig:
    """The job's config exactly as the basic launcher composes it (load_sweep_config), or
    the sweeper's composition of it when apf's config loader kept it (KeepingLoader in
    apfcli/preflight.py: Hydra's sweepers compose every job once to check it, and a second
    composition costs about 0.1 s a job)."""
    loader = launcher.hydra_context.config_loader
    take = getattr(loader, "take", None)
    kept = take(launcher.config, overrides) if take is not None else None
    return kept if kept is not None else loader.load_sweep_config(launcher.config, overrides)


# --------------------------------------------------------------------------- processes

_FORK: dict[str, Any] = {}  # what forked workers inherit (see launch)


def _workers(n_jobs: int, n: int) -> int:
    want = (os.cpu_count() or 1) if n_jobs < 1 else n_jobs
    want = min(want, n)
    if want > 1 and "fork" not in multiprocessing.get_all_start_methods():
        log.warning("batched launcher: worker processes need fork(); running in one process")
        return 1
    return max(want, 1)


def _max_agents(max_agents: int, members: list, workers: int) -> int:
    """max_agents, lowered so that `workers` batches of the group at once stay within the
    memory limit (apfcli/limits.py); 0: no limit."""
    task = members[0].task
    try:
        grid = parse_map(*map_rows(task))
        fits = limits.max_agents(task, grid, max(int(j.task.episodes) for j in members),
                                 processes=min(workers, len(members)))
    except ConfigError:
        return max_agents
    if fits is None:
        return max_agents
    return fits if max_agents <= 0 else min(max_agents, fits)


def _quiet_worker() -> None:
    """Ctrl-C goes to the whole process group: the parent ends the pool, workers ignore it.
    SIGTERM (the parent's, passed on or ending the pool) ends a worker at once and quietly:
    the parent writes the notes of its jobs."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _noop() -> None:
    return None


def _pool(n: int) -> cf.ProcessPoolExecutor:
    """n forked workers, forked now (fork only while this process runs no other thread:
    not once a progress bar or the pool's own manager thread runs). A worker that dies
    makes the pool raise BrokenProcessPool; it does not hang."""
    pool = cf.ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork"),
                                  initializer=_quiet_worker)
    pool.submit(_noop).result()  # the first submit forks all n workers (fork context)
    return pool


def _close(pool: cf.ProcessPoolExecutor, ok: bool) -> None:
    """Shut the pool down; after an error or Ctrl-C, without waiting for running batches."""
    if not ok:
        for p in list((pool._processes or {}).values()):  # no public way to stop them
            p.terminate()
    pool.shutdown(wait=ok, cancel_futures=True)


def _picklable(e: BaseException) -> BaseException:
    try:
        pickle.loads(pickle.dumps(e))
        return e
    except Exception:
        return RuntimeError(f"{type(e).__name__}: {e}")


# --------------------------------------------------------------------------- plan

def _task_config(config: DictConfig) -> tuple[DictConfig, dict, str]:
    """The config the task function will get, resolved, and the job's directory: run_job
    deep-copies the job's config and deletes `hydra`, with HydraConfig set to the job's
    (for ${hydra:...}), and puts the job in hydra.sweep.dir/hydra.sweep.subdir."""
    hc = HydraConfig.instance()
    orig = hc.cfg
    hc.set_config(config)
    try:
        outdir = os.path.join(str(OmegaConf.select(config, "hydra.sweep.dir")),
                              str(OmegaConf.select(config, "hydra.sweep.subdir")))
        task = copy.deepcopy(config)
        with read_write(task), open_dict(task):
            del task["hydra"]
        return task, to_plain(task), outdir
    finally:
        hc.cfg = orig


def _plan(job: Job) -> None:
    try:
        job.task, job.plain, job.outdir = _task_config(job.config)
        validate(job.task)
        rows = map_rows(job.task)[0]
    except Exception:  # ConfigError or a broken config: the job reports it when it runs
        return
    if not _hold(Path(job.outdir)):  # another apf runs it: its run_job says so, skips it
        return
    if job.plain.get("resume"):  # a complete run of this config is there: the job skips it
        from apfcli.rundir import resume_check

        if resume_check(Path(job.outdir), job.plain, rows)[0] is not None:
            return
    shared = {k: v for k, v in job.plain.items() if k not in AGENT_KEYS}
    job.group = json.dumps(shared, sort_keys=True, default=repr)


def _hold(outdir: Path) -> bool:
    """Hold a job's directory from its plan to its write (False: another apf holds it).
    A lock is an open file: beyond _lock_budget() locks the directory is only checked,
    and its own run_job takes it, so that a long sweep does not run out of files."""
    try:
        lock.acquire(outdir)
    except lock.Busy:
        return False
    except OSError:  # it cannot be made here: its run_job reports that
        return True
    if len(lock.held_dirs()) > _lock_budget():
        lock.release(outdir)
    return True


@functools.lru_cache(maxsize=None)
def _lock_budget() -> int:
    """How many job locks this process may hold: its open-file limit (raised to the hard
    limit where it can be) less a reserve for the work itself."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = 65536 if hard == resource.RLIM_INFINITY else min(hard, 65536)
    if soft != resource.RLIM_INFINITY and soft < want:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_NOFILE, (want, hard))
            soft = want
    return max(0, (65536 if soft == resource.RLIM_INFINITY else soft) - 512)


def _groups(jobs: list[Job]) -> list[list[Job]]:
    """Jobs with the same shared config, in order of first appearance."""
    groups: dict[str, list[Job]] = {}
    for j in jobs:
        groups.setdefault(j.group, []).append(j)
    return list(groups.values())


def _cut(jobs: list[Job], group: int, max_agents: int, workers: int) -> list[Batch]:
    """A group's jobs as consecutive batches (a job's seeds stay together): one batch, or
    up to `workers` batches of MIN_BATCH agents or more, each of max_agents at most (0: no
    limit)."""
    agents = sum(j.agents for j in jobs)
    k = max(1, min(workers, agents // MIN_BATCH, len(jobs)))
    size = math.ceil(agents / k)
    if max_agents > 0:
        size = min(size, max_agents)
    out: list[list[Job]] = [[]]
    n = 0
    for j in jobs:
        if out[-1] and n + j.agents > size:
            out.append([])
            n = 0
        out[-1].append(j)
        n += j.agents
    return [Batch(-1, group, b) for b in out]


def _label(g: int, jobs: list[Job], batches: list[Batch]) -> str:
    c = jobs[0].task
    levels = ",".join(dict.fromkeys(str(j.task.level.name) for j in jobs))
    agents = sum(j.agents for j in jobs)
    cut = f" in {len(batches)} batches" if len(batches) > 1 else ""
    return (f"group {g + 1}: setup {c.setup.name} · level {levels} · {len(jobs)} jobs · "
            f"{agents} agents{cut}")


def _bar(console: Console, enabled: bool):
    """apf's progress display: a live bar on a terminal, plain lines in a log."""
    from apfcli.ui.console import progress

    return progress(console, enabled=enabled)


# --------------------------------------------------------------------------- train

def _train_all(pool, batches: list[Batch], show) -> None:
    """Train every batch (in the pool, largest first) and register its jobs' Runs."""
    if pool is None:
        for b in batches:
            def progress(done: int, _total: int, b: Batch = b) -> None:
                b.done = done
                show()
            _register(b, _train(b.id, [j.task for j in b.jobs], progress))
            b.done = b.total
            show()
        return
    done = _FORK["done"]
    pending = {pool.submit(_train, b.id, [j.task for j in b.jobs]): b
               for b in sorted(batches, key=lambda b: -b.total)}
    while pending:
        finished, _ = cf.wait(pending, timeout=0.1, return_when=cf.FIRST_COMPLETED)
        for fut in finished:
            b = pending.pop(fut)
            try:
                _register(b, fut.result())
            except cf.process.BrokenProcessPool as e:
                log.warning(f"batched launcher: a worker process died ({e}); "
                            "its jobs train one by one")
            b.done = b.total
        for b in pending.values():
            b.done = done[b.id]
        show()


def _train(batch_id: int, tasks: list[DictConfig], progress=None) -> Optional[tuple]:
    """Train every seed of every job of a batch at once (in a worker, or here).
    Returns (the world, the results of the distinct agents, each job's rows of them, the
    start time), or None when the batch cannot train: its jobs then train alone."""
    t0 = time.perf_counter()
    if progress is None and _FORK.get("done") is not None:
        done = _FORK["done"]

        def progress(d: int, _total: int) -> None:
            done[batch_id] = d
    try:
        world = world_from_config(tasks[0])
    except ConfigError:
        return None  # every job of the batch fails with this message in its task function
    shared = apfrun.shared_of(tasks[0])
    if any(apfrun.shared_of(t) != shared for t in tasks[1:]):  # AGENT_KEYS would be wrong
        log.warning("batched launcher: jobs of one group differ in Shared; they train alone")
        return None
    # agents that are exactly equal (a job repeated, or differing only in plots) train once
    unique: dict[str, int] = {}
    specs, index = [], []
    for task in tasks:
        rows = []
        for spec in apfrun.agent_specs(task):
            rows.append(unique.setdefault(repr(spec), len(specs)))
            if rows[-1] == len(specs):
                specs.append(spec)
        index.append(rows)
    try:
        results = train_batch(world, specs, shared, progress=progress)
    except Exception as e:  # KeyboardInterrupt passes; the jobs train (and fail) alone
        log.warning(f"batched launcher: a batch failed ({e!r}); its jobs train one by one")
        return None
    return world, results, index, t0


def _register(batch: Batch, trained: Optional[tuple]) -> None:
    """Each job of the batch gets its Run (its seeds' results and metrics)."""
    if trained is None:
        return
    world, results, index, t0 = trained
    for j, rows in zip(batch.jobs, index):
        j.run = apfrun.run_of(j.task, world, [results[r] for r in rows], t0)


# --------------------------------------------------------------------------- write

def _task_function(task_function, job: Job):
    """The job's task function: apf's run_job handed the job's Run when its batch trained
    it (and the task is apf's own), else the task function as Hydra gave it."""
    if job.run is None or getattr(task_function, "__module__", None) != apfcli_cli.__name__:
        return task_function

    @functools.wraps(task_function)
    def task(cfg: DictConfig):
        return apfcli_cli.run_job(cfg, trained=job.run)
    return task


def _run_one(launcher: Any, job: Job) -> JobReturn:
    """Hydra's run_job for one job, as the basic launcher calls it."""
    ret = run_job(hydra_context=launcher.hydra_context,
                  task_function=_task_function(launcher.task_function, job),
                  config=job.config, job_dir_key="hydra.sweep.dir",
                  job_subdir_key="hydra.sweep.subdir")
    configure_log(launcher.config.hydra.hydra_logging, launcher.config.hydra.verbose)
    return ret


def _run_jobs(launcher: Any, jobs: list[Job], console: Console, visible: bool) -> list[JobReturn]:
    """Every job through run_job; the returns in job order."""
    n = _workers(launcher.n_plot_jobs, len(jobs))
    if n <= 1:
        with _bar(console, visible) as bar:
            line = bar.add_task("job directories", total=len(jobs), unit="jobs")
            runs = []
            for job in jobs:
                runs.append(_run_one(launcher, job))
                bar.advance(line)
        return runs

    # forked workers inherit the jobs and their Runs, and the map figures drawn here; fork
    # before any display thread starts
    _draw_map_figures(jobs)
    _FORK.update(launcher=launcher, jobs=jobs)
    out: list[Optional[JobReturn]] = [None] * len(jobs)
    try:
        pool = _pool(n)
        ok = False
        try:
            futures = [pool.submit(_write, i) for i in range(len(jobs))]
            with _bar(console, visible) as bar:
                line = bar.add_task(f"job directories ({n} processes)", total=len(jobs),
                                    unit="jobs")
                for fut in cf.as_completed(futures):
                    i, ret, text = fut.result()
                    out[i] = ret
                    sys.stdout.write(text)
                    bar.advance(line)
            ok = True
        finally:  # after an interrupt, the jobs not begun are not written (nor waited for)
            _close(pool, ok)
    finally:
        _FORK.clear()
    return out  # type: ignore[return-value]


def _draw_map_figures(jobs: list[Job]) -> None:
    """Each map's map-only figures, once, in this process (the writers inherit them)."""
    from apfcli.figures import draw_map_figures

    seen = set()
    for job in jobs:
        run = job.run
        if run is None or not run.config.get("plots") or run.world.grid.rows in seen:
            continue
        seen.add(run.world.grid.rows)
        try:
            draw_map_figures(run.world, run.results, config=run.config)
        except Exception as e:  # noqa: BLE001 — the job draws them itself, and reports
            log.warning(f"batched launcher: map figures not drawn ahead ({e!r})")


def _write(i: int) -> tuple[int, JobReturn, str]:
    """In a forked worker: run job i, its stdout captured for the parent to print. The
    worker is one of several: it renders its job's figures alone."""
    from apfcli.figures import run_figures

    run_figures.PROCESSES = 1
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        ret = _run_one(_FORK["launcher"], _FORK["jobs"][i])
    ret.return_value = _picklable(ret._return_value) if isinstance(
        ret._return_value, BaseException) else ret._return_value
    return i, ret, buf.getvalue()
