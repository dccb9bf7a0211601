"""Check a command line before Hydra runs it (docs/model.md §9): one line per bad input, nothing on disk.

Hydra reports its own errors (unknown key, wrong type, unknown group option) on several
lines with exit status 1, and only after it has made the run or sweep directory. `check_command_line`
composes the config of every job the command line asks for, with Hydra's own config loader
(initialised through the Compose API with the search path `@hydra.main` builds for
apfcli.run.cli), and runs `validate` on each — a sweep is checked job by job before its first
job starts. Any problem becomes one `ConfigError("<key or file>: <what is wrong>")`.

It also quotes numeric config-group choices (`level=2` -> `level='2'`): Hydra's override
parser reads `2` as an int and rejects it for a group ("Config group override must be a
string or a list"), so without this no numbered level or setup could be chosen.

    checked = check(sys.argv[1:])   # raises ConfigError
    launch(checked, task)            # or, if not checked.runnable: Hydra's own @hydra.main

Composed once: `@hydra.main` would compose the config of a run twice more (to find the
mode, then to run it), a sweep's master config twice more, and each job of a basic sweep
twice (the sweeper's check, the launcher); a composition costs about 0.1 s. The check
composes a sweep's jobs fast (`_SweepComposer`), the launcher gets the same configs from
it (`ComposedLoader`), and the sweeper's check skips them (`_skip_checked`). `launch`
runs the config `check_command_line` composed as `@hydra.main` runs it, through Hydra's
public pieces: `hydra.core.utils.run_job` for a run, the configured sweeper
(`Plugins.instantiate_sweeper`) for a sweep, the config's callbacks around them
(tests/test_console.py checks the job files are those Hydra writes). Hydra's public API
only (tests/test_architecture.py): no `hydra._internal`.

HYDRA_FULL_ERROR=1 re-raises Hydra's own exception (with its traceback); APF_NO_PREFLIGHT=1
skips the check (each job is still validated when it starts).
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

from hydra.core.config_loader import ConfigLoader

from .config import SINGLE_GROUPS, ConfigError, validate
from .hydra_errors import hydra_error_line
from .override_checks import check_dicts, check_groups
from .overrides import apply_values, quote_group_numbers, sweep_jobs

CONFIG_MODULE = "apfcli.conf"  # @hydra.main(config_path="pkg://apfcli.conf") in apfcli/run/cli.py
CONFIG_NAME = "config"


def args_parser() -> argparse.ArgumentParser:
    """The flags of `@hydra.main`'s command line (Hydra 1.3), for check to read argv as
    Hydra will; tests/test_console.py compares them with Hydra's own parser."""
    p = argparse.ArgumentParser(add_help=False, prog="apf")
    p.add_argument("overrides", nargs="*")
    for flags in (("--help", "-h"), ("--hydra-help",), ("--resolve",), ("--run", "-r"),
                  ("--multirun", "-m"), ("--shell-completion", "-sc")):
        p.add_argument(*flags, action="store_true")
    p.add_argument("--version", action="store_true")  # apfcli.run.cli.main answers it first (ui/version.py)
    p.add_argument("--cfg", "-c", choices=["job", "hydra", "all"])
    for flags in (("--package", "-p"), ("--config-path", "-cp"), ("--config-name", "-cn"),
                  ("--config-dir", "-cd"), ("--experimental-rerun",)):
        p.add_argument(*flags)
    p.add_argument("--info", "-i", const="all", nargs="?",
                   choices=["all", "config", "defaults", "defaults-tree", "plugins", "searchpath"])
    return p


def _initialize(args) -> list[str]:
    """GlobalHydra initialised through the Compose API as `@hydra.main` (config_path
    "pkg://apfcli.conf") in apfcli.run.cli initialises it (config module apfcli.conf, job
    name cli); --config-path and --config-dir as Hydra reads them. Returns overrides every composition of the
    check needs (--config-dir's search path)."""
    from hydra import initialize_config_dir, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    if args.config_path is None:
        initialize_config_module(CONFIG_MODULE, job_name="cli", version_base="1.3")
    else:  # absolute, or relative to apfcli/run/ (the folder of cli.py, as Hydra reads it)
        d = os.path.join(os.path.dirname(os.path.abspath(__file__)), args.config_path)
        if not os.path.isdir(d):
            raise ConfigError(f"--config-path: {os.path.abspath(d)!r} is not a directory")
        initialize_config_dir(os.path.abspath(d), job_name="cli", version_base="1.3")
    if args.config_dir is None:
        return []
    d = os.path.abspath(args.config_dir)
    if not os.path.isdir(d):
        raise ConfigError(f"--config-dir: {d!r} is not a directory")
    return [f"hydra.searchpath=[file://{d}]"]


def _group_exists(loader) -> Callable[[str], bool]:
    """Whether a name is a config group of the loader's search path."""
    sources = loader.get_sources()
    return lru_cache(maxsize=None)(lambda g: any(src.is_group(g) for src in sources))


def check_job_dir(cfg, multirun: bool) -> None:
    """A job's directory (hydra.run.dir, or hydra.sweep.dir/subdir) can be made: not a
    file, not inside one, no name too long (apfcli/run/lock.py); else ConfigError. Hydra
    makes it before any of apf's code runs in the job."""
    from .lock import directory_problem

    h = cfg.hydra
    key, d = (("hydra.sweep.dir", os.path.join(str(h.sweep.dir), str(h.sweep.subdir)))
              if multirun else ("hydra.run.dir", str(h.run.dir)))
    problem = directory_problem(d)
    if problem:
        raise ConfigError(f"{key}: cannot write to {os.path.abspath(d)}: {problem}")


def _job_label(job: list[str], swept: set[str]) -> str:
    shown = [o for o in job if o.split("=", 1)[0] in swept] or job
    return " ".join(shown)


@dataclass
class Checked:
    """A checked command line: the argv to give Hydra and, when `runnable`, the config
    composed for it (a run's, or a sweep's master config) and the config loader that
    composed it (still GlobalHydra's), for `launch`."""

    argv: list[str]
    runnable: bool = False
    loader: Any = None
    config_name: str = CONFIG_NAME
    overrides: list[str] = field(default_factory=list)
    cfg: Any = None
    multirun: bool = False  # the -m flag
    # a basic sweep's jobs (their overrides) and what composed them for the check, exactly
    # as Hydra's load_sweep_config does: the sweeper and the launcher get their configs so
    jobs: frozenset[tuple[str, ...]] = frozenset()
    composer: Any = None


def _get_mode(loader, name: str, overrides: list[str]):
    """The hydra.mode a config sets (None: the flag decides), as @hydra.main finds it."""
    from hydra.types import RunMode

    try:
        return loader.load_configuration(name, overrides, run_mode=RunMode.MULTIRUN,
                                         validate_sweep_overrides=False).hydra.mode
    except Exception:
        return None


def check_command_line(argv: list[str]) -> Checked:
    """Compose and validate every job of the command line; returns what to run."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    # intermixed: `apf kappa=1 -m level=1,2` is fine (Hydra's own parse_args would refuse
    # overrides after a flag; the returned argv puts them last). A bad flag: argparse says
    # so, exit 2.
    args = args_parser().parse_intermixed_args(argv)
    if os.environ.get("APF_NO_PREFLIGHT") or args.version:
        return Checked(argv)
    chosen = [flag for flag, on in (("--run", args.run), ("--multirun", args.multirun),
                                    ("--cfg", args.cfg), ("--info", args.info),
                                    ("--shell-completion", args.shell_completion)) if on]
    if len(chosen) > 1:  # Hydra would raise this with a traceback
        raise ConfigError(f"{' and '.join(chosen)}: give only one of --run, --multirun, --cfg, "
                          "--info and --shell-completion")
    keep = False
    try:
        search = _initialize(args)
        loader = GlobalHydra.instance().config_loader()
        is_group = _group_exists(loader)
        overrides = quote_group_numbers(list(args.overrides), is_group)
        check_groups(overrides, lambda g: g in SINGLE_GROUPS and is_group(g))
        name = args.config_name or CONFIG_NAME
        new_argv = _replace(argv, args.overrides, overrides)
        if args.help or args.hydra_help or args.shell_completion:
            return Checked(new_argv)
        composing = search + overrides  # what the check composes (--config-dir's path too)
        if args.cfg or args.info:  # Hydra shows the config, nothing runs: composing is enough
            loader.load_configuration(name, composing, run_mode=RunMode.RUN,
                                      validate_sweep_overrides=not args.multirun)
            return Checked(new_argv)
        multirun, jobs, composer = bool(args.multirun), frozenset(), None
        if not multirun:
            try:
                cfg = loader.load_configuration(name, composing, run_mode=RunMode.RUN)
            except Exception:  # a sweep without -m is fine if the config sets hydra.mode
                if _get_mode(loader, name, composing) != RunMode.MULTIRUN:
                    raise
                multirun = True
            else:
                multirun = cfg.hydra.mode == RunMode.MULTIRUN
        if not multirun:
            HydraConfig.instance().set_config(cfg)
            check_dicts(cfg, overrides)
            validate(cfg)
            check_job_dir(cfg, multirun=False)
        else:
            cfg, jobs, composer = _check_sweep(loader, name, composing, is_group)
        # Hydra itself warns and switches a config that sets hydra.mode=RUN to a sweep
        # under -m; a rerun composes from its pickle; another search path (--config-path,
        # --config-dir) is composed by Hydra as it records it: those go Hydra's own way
        keep = args.experimental_rerun is None and not search and args.config_path is None \
            and not (args.multirun and cfg.hydra.mode == RunMode.RUN)
        return Checked(new_argv, keep, loader, name, overrides, cfg, bool(args.multirun),
                       jobs, composer)
    except ConfigError:
        raise
    except Exception as ex:  # Hydra's and OmegaConf's own errors
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        raise ConfigError(hydra_error_line(ex)) from ex
    finally:
        if not keep:
            GlobalHydra.instance().clear()


def launch(checked: Checked, task_function: Callable,
           around: Callable[[Callable[[], Any]], Any] = lambda run: run()) -> None:
    """Run a runnable Checked as `@hydra.main` would, with the config `check_command_line` composed:
    one composition instead of three. `around(run)` runs Hydra's run or multirun
    (apfcli/run/cli.py: what Hydra itself fails to write)."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.utils import configure_log, run_job
    from hydra.types import HydraContext, RunMode

    cfg = checked.cfg
    try:
        # as @hydra.main: a config that does not set hydra.mode gets it from the flag, and
        # the override that says so
        if cfg.hydra.mode is None:
            mode = RunMode.MULTIRUN if checked.multirun else RunMode.RUN
            _set_mode(cfg, mode)
        else:
            mode = cfg.hydra.mode
        configure_log(cfg.hydra.hydra_logging, cfg.hydra.verbose)
        callbacks = Callbacks(cfg)
        loader = ComposedLoader(checked.loader, cfg, checked.jobs, checked.composer)
        context = HydraContext(config_loader=loader, callbacks=callbacks)
        name = checked.config_name
        if mode == RunMode.RUN:
            def run() -> None:
                callbacks.on_run_start(config=cfg, config_name=name)
                ret = run_job(hydra_context=context, task_function=task_function, config=cfg,
                              job_dir_key="hydra.run.dir", job_subdir_key=None)
                callbacks.on_run_end(config=cfg, config_name=name, job_return=ret)
                _ = ret.return_value  # the job's exception, if it failed
        else:
            def run() -> None:
                from hydra.core.plugins import Plugins
                from omegaconf import OmegaConf

                callbacks.on_multirun_start(config=cfg, config_name=name)
                sweeper = Plugins.instance().instantiate_sweeper(
                    config=cfg, hydra_context=context, task_function=task_function)
                _skip_checked(sweeper, loader, cfg)
                sweeper.sweep(arguments=OmegaConf.to_container(cfg.hydra.overrides.task,
                                                               resolve=False))
                callbacks.on_multirun_end(config=cfg, config_name=name)
        _report(lambda: around(run))
    finally:
        GlobalHydra.instance().clear()


def _skip_checked(sweeper, loader: ComposedLoader, master) -> None:
    """The sweeper's own check of a batch (Sweeper.validate_batch_is_legal: compose every
    job, drop the result) only for jobs apf's check has not composed: those it has are
    known to compose."""
    check = getattr(sweeper, "validate_batch_is_legal", None)
    if loader.jobs and check is not None:
        sweeper.validate_batch_is_legal = \
            lambda batch: check([b for b in batch if not loader.composed(master, b)])


def _report(func: Callable[[], None]) -> None:
    """func(), its exception reported as @hydra.main reports it: a CompactHydraException as
    its message, anything else as the traceback from the task function on; exit status 1.
    HYDRA_FULL_ERROR=1 re-raises it."""
    import traceback

    from hydra.errors import CompactHydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        func()
    except Exception as ex:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        if isinstance(ex, CompactHydraException):
            sys.stderr.write(str(ex) + os.linesep)
            if isinstance(ex.__cause__, OmegaConfBaseException):
                sys.stderr.write(str(ex.__cause__) + os.linesep)
        else:
            tb, frames = ex.__traceback__, []
            while tb is not None:  # from below Hydra's run_job, when it is on the stack
                frames.append(tb)
                tb = tb.tb_next
            below = [i for i, t in enumerate(frames) if t.tb_frame.f_code.co_name == "run_job"
                     and t.tb_frame.f_globals.get("__name__") == "hydra.core.utils"]
            limit = -(len(frames) - below[0] - 1) if below and below[0] + 1 < len(frames) else None
            traceback.print_exception(ex, limit=limit)
            sys.stderr.write("\nSet the environment variable HYDRA_FULL_ERROR=1 for a complete "
                             "stack trace.\n")
        sys.exit(1)


class Callbacks:
    """The config's hydra.callbacks, called as Hydra calls them (start hooks in order, end
    hooks in reverse; a callback that raises is a warning): the HydraContext.callbacks
    of a run `launch` starts."""

    def __init__(self, config: Any = None) -> None:
        from hydra.utils import instantiate
        from omegaconf import OmegaConf

        self.callbacks = [instantiate(c) for c in
                          (OmegaConf.select(config, "hydra.callbacks") or {}).values()] \
            if config is not None else []

    def _notify(self, hook: str, reverse: bool = False, **kwargs: Any) -> None:
        for c in (reversed(self.callbacks) if reverse else self.callbacks):
            try:
                getattr(c, hook)(**kwargs)
            except Exception as e:
                warnings.warn(f"Callback {type(c).__name__}.{hook} raised {type(e).__name__}: {e}",
                              stacklevel=2)

    def on_run_start(self, config, **kw: Any) -> None:
        self._notify("on_run_start", config=config, **kw)

    def on_run_end(self, config, **kw: Any) -> None:
        self._notify("on_run_end", reverse=True, config=config, **kw)

    def on_multirun_start(self, config, **kw: Any) -> None:
        self._notify("on_multirun_start", config=config, **kw)

    def on_multirun_end(self, config, **kw: Any) -> None:
        self._notify("on_multirun_end", reverse=True, config=config, **kw)

    def on_job_start(self, config, *, task_function, **kw: Any) -> None:
        self._notify("on_job_start", config=config, task_function=task_function, **kw)

    def on_job_end(self, config, job_return, **kw: Any) -> None:
        self._notify("on_job_end", reverse=True, config=config, job_return=job_return, **kw)


class ComposedLoader(ConfigLoader):
    """Hydra's config loader, composing a basic sweep's jobs as the check did: Hydra's
    sweepers compose every job once to check it (Sweeper.validate_batch_is_legal) and the
    launcher composes it again, about 0.13 s a job each time, while the check's
    _SweepComposer gives the same config in a few ms (each set of config-group choices
    composed once, then the job's values set on a copy). A job of `master` the check
    composed comes from `composer`, with the master's resolver cache as Hydra's own
    load_sweep_config copies it; anything else is the loader's own. The
    HydraContext.config_loader of what `launch` runs."""

    def __init__(self, loader, master: Any = None, jobs: frozenset = frozenset(),
                 composer: Any = None) -> None:
        self.loader, self.master, self.jobs, self.composer = loader, master, jobs, composer

    def composed(self, master_config, sweep_overrides) -> bool:
        """Is this a job of `master` that the check composed (and validated)?"""
        return master_config is self.master and tuple(sweep_overrides) in self.jobs

    def load_sweep_config(self, master_config, sweep_overrides):
        from omegaconf import OmegaConf

        if not self.composed(master_config, sweep_overrides):
            return self.loader.load_sweep_config(master_config, sweep_overrides)
        cfg = self.composer(list(sweep_overrides))
        OmegaConf.copy_cache(from_config=master_config, to_config=cfg)
        return cfg

    def load_configuration(self, *a, **kw):
        return self.loader.load_configuration(*a, **kw)

    def get_search_path(self):
        return self.loader.get_search_path()

    def get_sources(self):
        return self.loader.get_sources()

    def list_groups(self, parent_name):
        return self.loader.list_groups(parent_name)

    def get_group_options(self, *a, **kw):
        return self.loader.get_group_options(*a, **kw)

    def compute_defaults_list(self, *a, **kw):
        return self.loader.compute_defaults_list(*a, **kw)

    def __getstate__(self):  # to another process (joblib, submitit): Hydra's own loader
        return {"loader": self.loader, "master": None, "jobs": frozenset(), "composer": None}


def _set_mode(cfg, mode) -> None:
    """cfg as if composed with the override `hydra.mode=<mode>` added last: the mode set,
    and the override recorded after the others (hydra.overrides.hydra)."""
    from omegaconf import open_dict, read_write

    with read_write(cfg.hydra), open_dict(cfg.hydra):
        cfg.hydra.mode = mode
        cfg.hydra.overrides.hydra.append(f"hydra.mode={mode.name}")


def _check_sweep(loader, name: str, overrides: list[str], is_group) -> tuple[Any, frozenset, Any]:
    """Every job of a basic sweep (as the basic sweeper expands it); other sweepers choose
    their values while they run: check their fixed part here, each job again when it
    starts. Returns the sweep's master config and, for a basic sweep, its jobs' overrides
    and the composer that composed them (for ComposedLoader)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode
    from omegaconf import OmegaConf, open_dict

    master = loader.load_configuration(name, overrides, run_mode=RunMode.MULTIRUN)
    if master.hydra.mode is None:  # as launch would set it, before the jobs are composed from it
        _set_mode(master, RunMode.MULTIRUN)
    sweeper = master.hydra.sweeper
    task = list(OmegaConf.to_container(master.hydra.overrides.task, resolve=False))
    parser = OverridesParser.create(config_loader=loader)
    if str(sweeper.get("_target_", "")).endswith("basic_sweeper.BasicSweeper"):
        params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
        parsed = parser.parse_overrides(params + task)
        for o in parsed:
            if o.is_sweep_override() and not o.is_discrete_sweep():
                raise ConfigError(f"{o.get_key_element()}: the basic sweeper takes lists "
                                  "(a,b,c) and range(); interval() needs a sweeper that "
                                  "samples, e.g. hydra/sweeper=optuna")
        jobs = sweep_jobs(parsed)
        swept = {o.get_key_element() for o in parsed if o.is_sweep_override()}
    else:
        parsed = parser.parse_overrides(task)
        jobs = [[o.input_line for o in parsed if not o.is_sweep_override()]]
        swept = set()
    bad: list[tuple[int, list[str], str]] = []
    compose = _SweepComposer(loader, master, parser, is_group)
    basic = bool(swept) or str(sweeper.get("_target_", "")).endswith("basic_sweeper.BasicSweeper")
    subs: list[str] = []
    for num, job in enumerate(jobs):
        try:
            cfg = compose(list(job))
            with open_dict(cfg):
                cfg.hydra.job.num = num
            HydraConfig.instance().set_config(cfg)
            check_dicts(cfg, task + list(job))
            validate(cfg)
            if basic:
                subs.append(_job_subdir(cfg, num))
            check_job_dir(cfg, multirun=True)
        except Exception as ex:
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            bad.append((num, job, hydra_error_line(ex)))
    if bad:
        num, job, msg = bad[0]
        more = f"; {len(bad)} of {len(jobs)} jobs are bad" if len(bad) > 1 else ""
        where = f"sweep job {num}: {_job_label(job, swept)}" if swept else "sweep"
        raise ConfigError(f"{msg} ({where}{more}; nothing was run)")
    _distinct_dirs(master, subs if basic else None)
    return master, frozenset(map(tuple, jobs)) if basic else frozenset(), compose


def _job_subdir(cfg, num: int) -> str:
    """The directory a basic sweep's job `num` writes into, below hydra.sweep.dir: its
    hydra.sweep.subdir resolved as the launcher resolves it (job num and id set; the job's
    override_dirname is composed as Hydra's, _SweepComposer)."""
    from omegaconf import OmegaConf, open_dict, read_write

    with read_write(cfg.hydra), open_dict(cfg.hydra):
        cfg.hydra.job.id = num
    try:
        return os.path.normpath(str(OmegaConf.select(cfg, "hydra.sweep.subdir",
                                                     throw_on_resolution_failure=True)))
    except Exception as ex:  # noqa: BLE001 — the launcher would fail on it after earlier jobs ran
        raise ConfigError(f"hydra.sweep.subdir: cannot be resolved ({_first(ex)})") from None


def _first(ex: BaseException) -> str:
    return (str(ex).strip().splitlines() or [type(ex).__name__])[0][:100]


def _distinct_dirs(master, subs) -> None:
    """ConfigError unless every job of the sweep gets a directory of its own: with
    hydra.sweep.subdir=same each job would overwrite the one before, and the sweep would
    look like one job. `subs`: each job's subdir (a basic sweep), None for a sweeper that
    samples (then the pattern must at least depend on the job)."""
    from omegaconf import OmegaConf

    from .sweep_dirs import collisions, nums_text, subdirs

    pattern = OmegaConf.to_container(master.hydra.sweep, resolve=False).get("subdir")
    if subs is None:
        try:
            subs = subdirs(master, [["_=0"], ["_=1"]])
        except ConfigError:  # names keys of the jobs' configs: they may differ
            return
        if subs[0] == subs[1]:
            raise ConfigError(f"hydra.sweep.subdir={pattern}: every job of the sweep would "
                              "write into one directory, each overwriting the one before; give "
                              "each its own, e.g. the default ${hydra.job.num} (nothing was run)")
        return
    clash = collisions(subs)
    if clash:
        d, nums = clash
        try:
            d = os.path.join(str(master.hydra.sweep.dir), d)
        except Exception:  # noqa: BLE001 — the subdir alone names it well enough
            pass
        raise ConfigError(f"hydra.sweep.subdir={pattern}: sweep jobs {nums_text(nums)} would "
                          f"all write into {d}, each overwriting the one before; give each its "
                          "own, e.g. the default ${hydra.job.num} (nothing was run)")


class _SweepComposer:
    """A sweep job's config exactly as the launcher composes it (ConfigLoader.load_sweep_config),
    fast: jobs that choose the same config-group options share one composition, and each
    job's value overrides are applied to a copy of it, as Hydra applies them after the
    defaults list (apfcli.run.overrides.apply_values); then its hydra.overrides.task and
    hydra.job.override_dirname are the job's, as Hydra records them. A job that overrides
    a hydra key is composed by Hydra itself."""

    def __init__(self, loader, master, parser, is_group):
        self.loader, self.master, self.parser, self.is_group = loader, master, parser, is_group
        self.bases: dict[tuple[str, ...], Any] = {}
        # each override line parsed once: Hydra's parser takes a few ms a line, and the jobs
        # of a sweep share most of their lines
        self.lines: dict[str, Any] = {}

    def _parse(self, job: list[str]) -> list:
        out = []
        for line in job:
            o = self.lines.get(line)
            if o is None:
                o = self.lines[line] = self.parser.parse_overrides([line])[0]
            out.append(o)
        return out

    def __call__(self, job: list[str]):
        import copy

        from omegaconf import OmegaConf, open_dict, read_write

        from .sweep_dirs import override_dirname

        parsed = self._parse(job)
        if any(o.is_hydra_override() for o in parsed):
            return self.loader.load_sweep_config(self.master, list(job))
        groups = tuple(o.input_line for o in parsed
                       if self.is_group(o.key_or_group) and not isinstance(o.value(), dict))
        values = [o for o in parsed if o.input_line not in groups]
        base = self.bases.get(groups)
        if base is None:
            try:
                base = self.loader.load_sweep_config(self.master, list(groups))
            except Exception as ex:
                base = ex
            self.bases[groups] = base
        if isinstance(base, Exception):
            raise base
        cfg = copy.deepcopy(base)
        apply_values(values, cfg)
        job_conf = cfg.hydra.job
        with read_write(cfg.hydra), open_dict(cfg.hydra):
            task = cfg.hydra.overrides.task
            task.clear()  # the groups' lines: now every line of the job, in its order
            task.extend([o.input_line for o in parsed])
            job_conf.override_dirname = override_dirname(job, OmegaConf.to_container(
                job_conf.config.override_dirname, resolve=True), parsed)
        return cfg


def _replace(argv: list[str], old: list[str], new: list[str]) -> list[str]:
    """argv with the overrides `old` (in order) taken out and `new` appended after the
    flags, where Hydra's argument parser expects them."""
    rest, j = [], 0
    for a in argv:
        if j < len(old) and a == old[j]:
            j += 1
        else:
            rest.append(a)
    return rest + list(new)


__all__ = ["Checked", "check_command_line", "launch", "hydra_error_line"]
