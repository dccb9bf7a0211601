"""The batched launcher's work. Hydra's plugin scan skips `_` modules, so numpy, rich and
apfcli load only when a sweep asks for `hydra/launcher=batched`.

launch() in four steps:
1. compose every job's config as the basic launcher does (load_sweep_config, hydra.job.id
   = hydra.job.num = idx; a copy of apf's check's composition of it when apf started the
   sweep, see _load_sweep_config) and plan it: validate its task config (unless apf's check
   did, `_checked`). A job that fails validation is left alone: it fails in its own task
   function, exactly as with the basic launcher;
2. every seed of every planned job becomes an agent of one training pool (apfcli/run/feed.py,
   apfcli/learn/pool.py): its world (one per distinct map and field, shared by the jobs on
   it), its AgentSpec and Shared settings. Agents that are exactly equal (a job repeated, or
   differing only in plots) are one agent. With n_jobs = N the queue is dealt over N forked
   pool processes; in a reproduction (apfcli/report/reproduce.py, the APF_POOL variable)
   the pool is the reproduction's, shared by all its presets;
3. the writers are forked (n_plot_jobs, one per core by default), niced below the pool:
   the moment all seeds of a job have their results, the job goes to a writer, which draws
   on the cycles the pool leaves, while the pool trains on;
4. a writer runs the job through Hydra's run_job, its task function apf's own
   `apfcli.run.cli.run_job(cfg, trained=run, validated=True)`, so the job only writes the
   outputs (its config was validated once: by apf's check, or else in its plan). JobReturns
   come back in job order.
If the pool fails (a trainer error, a pool process killed), the jobs it has not finished
train one by one inside their task functions, as with the basic launcher. A seed's results
are the same bits in any pool (docs/model.md §10), so the outputs are the basic launcher's.

A job to be trained holds its directory's lock (apfcli/run/lock.py) from its plan to its
write: another apf running into the same sweep directory leaves it alone (and this one
leaves alone the jobs another holds). The pool's width keeps the agents trained at once
within limits.memory_gb (apfcli/run/limits.py). On SIGINT or SIGTERM the pool stops at once,
every job whose seeds all finished is still written (a second signal stops that too), and
every other planned job gets its interrupted.json. Writers and pool processes die with this
process (apfcli.run.feed.die_with_parent) and are killed and reaped in a finally.
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import copy
import dataclasses
import functools
import io
import logging
import multiprocessing
import os
import pickle
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, configure_log, filter_overrides, run_job, setup_globals
from omegaconf import DictConfig, OmegaConf, open_dict, read_write
from rich.console import Console

from apfcli.learn.pool import PoolAgent, pool_width
from apfcli.learn.spec import AgentSpec
from apfcli.run import feed as apffeed
from apfcli.run import lock, signals
from apfcli.run import training as apfrun
from apfcli.run.config import ApfConfig, ConfigError, map_rows, to_plain, validate

log = logging.getLogger(__name__)

# Keys that may differ between the agents of one trainer batch (AgentSpec), or that do not
# change training (plots, progress, resume, logger). Configs that agree on every other key
# share the world (setup, potential, reward, goal, vmax) and the trainer's Shared settings
# (max_steps, eval_every, potential prior/outside, start, ...); the pool holds agents of any
# world and Shared settings, and tests/test_launcher.py checks that these keys change only
# the AgentSpecs.
AGENT_KEYS = (*(f.name for f in dataclasses.fields(ApfConfig)  # what agent_specs reads
                if f.name in {a.name for a in dataclasses.fields(AgentSpec)}),
              "seeds", "plots", "progress", "resume", "quiet", "logger")


@dataclass
class Job:
    """One job of the sweep: its composed config, its plan, its agents and how far it got."""

    idx: int  # hydra.job.num
    config: DictConfig  # the composed sweep config, handed to run_job unchanged
    task: DictConfig | None = None  # what the task function gets: config minus hydra
    plain: dict | None = None  # task, resolved
    outdir: str = ""  # the job's directory, as run_job will name it
    planned: bool = False  # to be trained in the pool (not: failed validation, resumed, held)
    world_key: str | None = None
    keys: list = field(default_factory=list)  # its agents' keys in the pool, seed order
    sent: bool = False  # handed to a writer
    written: bool = False  # its writer returned

    @property
    def agents(self) -> int:
        return int(self.task.seeds)


def launch(launcher: Any, job_overrides: Sequence[Sequence[str]],
           initial_job_idx: int) -> Sequence[JobReturn]:
    """BatchedLauncher.launch: compose, pool, write each job as it is trained; on
    SIGINT/SIGTERM, the finished jobs written and a note for every other planned one."""
    jobs: list[Job] = []
    stage: dict[str, Any] = {"name": "composing the jobs", "t0": time.time(), "feed": None}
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
    from apfcli.run.rundir import INTERRUPTED, read_summary, write_interrupted

    signals.stopping()
    notes = []
    feed = stage.get("feed")
    kept = 0
    for j in jobs:
        d = Path(j.outdir) if j.outdir else None
        if not j.planned or d is None:
            continue
        if read_summary(d) is not None:
            kept += 1
            continue
        if (d / INTERRUPTED).exists():
            continue
        notes.append(write_interrupted(d, {
            "reason": signals.Stop.name(), "stage": stage["name"], "episodes_done": None,
            "episodes_total": int(j.task.episodes) * j.agents,
            "pool_moves_done": round(feed.moves_done) if feed is not None else None,
            "pool_moves_expected": round(feed.expected) if feed is not None else None,
            "seconds": round(time.time() - stage["t0"], 3), "config": j.plain}))
    if notes and not signals.Stop.reported:
        sweep = Path(notes[0]).parent.parent
        Console(stderr=True).print(
            f"[bold yellow]apf: interrupted ({signals.Stop.name()})[/] while "
            f"{stage['name']}: {len(notes)} job(s) have interrupted.json"
            + (f", {kept} finished job(s) are written" if kept else "")
            + f"; finish the sweep with resume=true hydra.sweep.dir={sweep}",
            highlight=False, soft_wrap=True)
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
    log.info(f"Launching {n} jobs in one training pool")
    console = Console(stderr=True)
    visible = launcher.progress and not cfg.get("quiet", False)
    times: dict[str, float] = {}

    # 1. compose and plan (a job that fails to compose ends the sweep after the jobs
    # before it, as in the basic launcher)
    t = time.perf_counter()
    compose_error: BaseException | None = None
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
        _plan(jobs[-1], checked=_checked(launcher, overrides))

    # 2. the pool's agents
    worlds: dict[str, Any] = {}
    agents: dict[Any, PoolAgent] = {}
    for j in jobs:
        if j.planned:
            _agents_of(j, worlds, agents)
    planned = [j for j in jobs if j.planned]
    units = {j.idx: j.keys for j in planned}
    remote = apffeed.remote_address()
    workers = _workers(launcher.n_jobs, len(agents), pool=True)
    if remote is not None:
        feed: Any = apffeed.RemoteFeed(
            remote, [(k, k[0], a.spec, a.shared) for k, a in agents.items()], units,
            {j.world_key: j.plain for j in planned}, name=str(cfg.hydra.sweep.dir))
    else:
        feed = apffeed.Feed(agents.values(), units)
    stage["feed"] = feed
    width = _width(launcher.max_agents, list(agents.values()), [j.task for j in planned],
                   workers)
    times["compose"] = time.perf_counter() - t

    # 3. train and write: the pool processes are forked before the writers (no thread runs
    # yet), a remote pool's reader thread starts after them
    t = time.perf_counter()
    writers = _Writers(launcher, jobs, worlds, _workers(launcher.n_plot_jobs, len(jobs)), console)
    stage["name"] = "training in the pool"
    by_idx = {j.idx: j for j in jobs}
    try:
        if feed.forks:
            feed.start(workers=workers, width=width)
            writers.start()
        else:
            writers.start()
            feed.start(workers=workers, width=width)
        for j in jobs:  # not pooled: they run (skip, fail, or train alone) in their task
            if not j.planned:
                writers.submit(j)
        with _bar(console, visible) as bar:
            line = bar.add_task(_label(len(planned), len(agents), writers, feed),
                                total=max(feed.expected, 1.0), unit="agent-moves")

            def tick(done: float = 0.0, total: float = 0.0) -> None:
                writers.poll()
                d = feed.moves_done
                bar.update(line, completed=d, total=max(feed.expected, d, 1.0),
                           description=_label(len(planned), len(agents), writers, feed))

            def trained(idx: Any, results: dict) -> None:
                writers.submit(by_idx[idx], [results[k] for k in by_idx[idx].keys])

            try:
                feed.wait(trained, progress=tick, should_stop=signals.Stop.requested)
            except apffeed.PoolError as e:
                log.warning(f"batched launcher: {e}; its jobs train one by one")
                for j in planned:
                    if not j.sent:
                        writers.submit(j)
            finally:
                feed.stop()
            times["train"] = time.perf_counter() - t
            stage["name"] = "writing the job directories"
            writers.drain(tick)
        times["write"] = time.perf_counter() - t - times["train"]
    except KeyboardInterrupt:
        # stop training at once; every job whose seeds all finished is still written
        # (a second signal raises here again and ends that too)
        feed.stop()
        with contextlib.suppress(apffeed.PoolError):  # a writer that died: its job is noted
            writers.drain(lambda: None)
        raise
    finally:
        feed.stop()
        writers.stop()
    rate = feed.rate() if remote is None and feed.moves_trained else ""
    if visible:
        console.print(f"[dim]batched launcher: {len(jobs)} jobs, one pool of {len(agents)} "
                      f"agents{' (a reproduction' + chr(39) + 's)' if remote else ''}, "
                      f"{feed.processes if remote is None else max(workers, 1)} process(es), "
                      f"{writers.n} writer(s) · "
                      + " · ".join(f"{k} {v:.2f} s" for k, v in times.items())
                      + (f" · {rate}" if rate else "") + "[/]", highlight=False, soft_wrap=True)
    elif rate:  # quiet or progress=false: the pool's figure, one line
        console.print(f"batched launcher: {rate}", highlight=False, soft_wrap=True)
    if compose_error is not None:
        raise compose_error
    return writers.returns()


def _label(planned: int, agents: int, writers: _Writers, feed) -> str:
    return (f"pool: {agents} agents of {planned} jobs · {len(feed.done_units)} trained · "
            f"{writers.written} written")


def _bar(console: Console, enabled: bool):
    """apf's progress display: a live bar on a terminal, plain lines in a log."""
    from apfcli.run.ui.console import progress

    return progress(console, enabled=enabled)


# --------------------------------------------------------------------------- compose

def _load_sweep_config(launcher: Any, overrides: list[str]) -> DictConfig:
    """The job's config as the basic launcher composes it (load_sweep_config; when apf
    started the sweep, a copy of the check's composition: ComposedLoader in
    apfcli/run/preflight.py)."""
    return launcher.hydra_context.config_loader.load_sweep_config(launcher.config, overrides)


# --------------------------------------------------------------------------- processes

_FORK: dict[str, Any] = {}  # what forked writers inherit (see _Writers.start)


def _workers(n_jobs: int, n: int, pool: bool = False) -> int:
    """Processes for n agents (`pool`: pool processes, feed.auto_workers) or n jobs (writers:
    one per core); n_jobs >= 1 as given, at most n."""
    if n_jobs >= 1:
        want = n_jobs
    else:
        want = apffeed.auto_workers(n) if pool else (os.cpu_count() or 1)
    want = min(want, max(n, 1))
    if want > 1 and not apffeed.fork_available():
        log.warning("batched launcher: worker processes need fork(); running in one process")
        return 1
    return max(want, 1)


def _width(max_agents: int, agents: list, tasks: list, workers: int) -> int | None:
    """The pool's width: max_agents (0: any), lowered so that `workers` pools at once stay
    within the memory limit (apfcli/run/limits.py)."""
    if not agents:
        return None
    fits = pool_width(agents, apffeed.memory_budget(tasks, min(workers, len(agents))))
    return fits if max_agents <= 0 else min(max_agents, fits)


def _noop() -> None:
    return None


WRITER_NICE = 10  # a writer's niceness above the launcher's (and the pool's)


def _writer_init() -> None:
    """A writer: dies with the launcher, and is not stopped by a signal in the middle of a
    job (Ctrl-C reaches the whole process group, and apf passes signals on to its
    children): the launcher decides, and kills it when it must."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # run_job installs apf's handler: in a writer it would turn the launcher's signal into
    # this job's interrupt and leave the worker ignoring the next ones
    signals.install = lambda main=False: None  # type: ignore[assignment]
    apffeed.die_with_parent()
    # below the pool: the training is the critical path, a writer takes the cycles it
    # leaves (and all of them once it is done), so writers never slow the pool down
    with contextlib.suppress(OSError):
        os.nice(WRITER_NICE)


class _Writers:
    """Jobs through Hydra's run_job, in `n` forked writer processes (in this process where
    fork is not available); the JobReturns in job order."""

    def __init__(self, launcher: Any, jobs: list[Job], worlds: dict, n: int, console):
        self.launcher, self.jobs, self.worlds, self.console = launcher, jobs, worlds, console
        self.n = n if apffeed.fork_available() else 0
        self.pool: cf.ProcessPoolExecutor | None = None
        self.futures: dict[cf.Future, Job] = {}
        self.out: dict[int, JobReturn] = {}
        self.index = {id(j): i for i, j in enumerate(jobs)}

    @property
    def written(self) -> int:
        return sum(j.written for j in self.jobs)

    def start(self) -> None:
        """Fork the writers now (before any thread of this process starts)."""
        if self.n < 1:
            return
        _FORK.update(launcher=self.launcher, jobs=self.jobs, worlds=self.worlds)
        self.pool = cf.ProcessPoolExecutor(self.n, mp_context=multiprocessing.get_context("fork"),
                                           initializer=_writer_init)
        self.pool.submit(_noop).result()  # the first submit forks all n (fork context)

    def submit(self, job: Job, results: list | None = None) -> None:
        """Write a job: with its seeds' results, or (None) through its task function alone."""
        if job.sent:
            return
        job.sent = True  # before anything else: a job is never written twice
        i = self.index[id(job)]
        if self.pool is None:
            self.out[i] = _run_one(self.launcher, job, _run_of(job, results, self.worlds))
            job.written = True
            return
        self.futures[self.pool.submit(_write, i, results)] = job

    def poll(self, timeout: float = 0.0) -> None:
        """Collect the writers that returned."""
        if not self.futures:
            return
        done, _ = cf.wait(list(self.futures), timeout=timeout, return_when=cf.FIRST_COMPLETED)
        for fut in done:
            job = self.futures.pop(fut)
            try:
                i, ret, text = fut.result()
            except cf.process.BrokenProcessPool as e:
                raise apffeed.PoolError(f"a writer process died ({e})") from None
            self.out[i] = ret
            sys.stdout.write(text)
            job.written = True

    def drain(self, tick) -> None:
        """Wait for every job handed to a writer."""
        while self.futures:
            self.poll(timeout=0.2)
            tick()

    def stop(self) -> None:
        """Kill the writers (after drain: idle) and reap them: none outlives the launcher."""
        if self.pool is None:
            return
        procs = list((self.pool._processes or {}).values())  # no public way to reach them
        for p in procs:
            with contextlib.suppress(OSError):
                p.kill()
        for p in procs:
            p.join(timeout=10)
        self.pool.shutdown(wait=False, cancel_futures=True)
        self.pool = None
        _FORK.clear()

    def returns(self) -> list[JobReturn]:
        return [self.out[i] for i in range(len(self.jobs))]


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


def _checked(launcher: Any, overrides: Sequence[str]) -> bool:
    """Did apf's check compose and validate this job's config before the sweep started
    (ComposedLoader.composed in apfcli/run/preflight.py)?"""
    composed = getattr(launcher.hydra_context.config_loader, "composed", None)
    return composed is not None and composed(launcher.config, overrides)


def _plan(job: Job, checked: bool = False) -> None:
    """Plan the job (Job.planned): its task config, validated unless apf's check did,
    its directory held, not already complete (resume)."""
    try:
        job.task, job.plain, job.outdir = _task_config(job.config)
        if not checked:
            validate(job.task)
        rows = map_rows(job.task)[0]
    except Exception:  # ConfigError or a broken config: the job reports it when it runs
        return
    if not _hold(Path(job.outdir)):  # another apf runs it: its run_job says so, skips it
        return
    if job.plain.get("resume"):  # a complete run of this config is there: the job skips it
        from apfcli.run.rundir import resume_check

        if resume_check(Path(job.outdir), job.plain, rows)[0] is not None:
            return
    job.planned = True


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


@functools.cache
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



# --------------------------------------------------------------------------- pool

def _agents_of(job: Job, worlds: dict, agents: dict) -> None:
    """The job's seeds as pool agents (its world built once per distinct world config); a
    job whose world cannot be built is left to fail in its task function."""
    key = apfrun.world_key(job.plain)
    if key not in worlds:
        try:
            worlds[key] = apfrun.world_from_config(job.task)
        except ConfigError:
            worlds[key] = None
    world = worlds[key]
    if world is None:
        job.planned = False
        return
    shared = apfrun.shared_of(job.task)
    job.world_key = key
    for spec in apfrun.agent_specs(job.task):
        k = (key, repr(shared), repr(spec))  # the world key first (a remote pool builds it)
        agents.setdefault(k, PoolAgent(k, world, spec, shared))
        job.keys.append(k)


def _run_of(job: Job, results: list | None, worlds: dict):
    """The job's Run from its seeds' results (None: it trains in its task function)."""
    if results is None:
        return None
    return apfrun.run_of(job.task, worlds[job.world_key], results, time.perf_counter())


# --------------------------------------------------------------------------- write

def _task_function(task_function, run):
    """The job's task function: apf's run_job handed the job's Run when the pool trained
    it (and the task is apf's own), else the task function as Hydra gave it."""
    if run is None or getattr(task_function, "__module__", None) != "apfcli.run.cli":
        return task_function
    # imported here, not with this module: @hydra.main in apfcli.run.cli sets Hydra's version
    # base for the process, which would change hydra.job.chdir for another app's jobs
    from apfcli.run import cli as apfcli_cli

    @functools.wraps(task_function)
    def task(cfg: DictConfig):  # (a trained job's config passed validate before it trained)
        return apfcli_cli.run_job(cfg, trained=run, validated=True)
    return task


def _run_one(launcher: Any, job: Job, run) -> JobReturn:
    """Hydra's run_job for one job, as the basic launcher calls it."""
    ret = run_job(hydra_context=launcher.hydra_context,
                  task_function=_task_function(launcher.task_function, run),
                  config=job.config, job_dir_key="hydra.sweep.dir",
                  job_subdir_key="hydra.sweep.subdir")
    configure_log(launcher.config.hydra.hydra_logging, launcher.config.hydra.verbose)
    return ret


def _write(i: int, results: list | None) -> tuple[int, JobReturn, str]:
    """In a forked writer: run job i (with its seeds' results), its stdout captured for the
    launcher to print. The writer is one of several: it renders its job's figures alone."""
    from apfcli.figures import run_figures

    run_figures.PROCESSES = 1
    job = _FORK["jobs"][i]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        ret = _run_one(_FORK["launcher"], job, _run_of(job, results, _FORK["worlds"]))
    ret.return_value = _picklable(ret._return_value) if isinstance(
        ret._return_value, BaseException) else ret._return_value
    return i, ret, buf.getvalue()
