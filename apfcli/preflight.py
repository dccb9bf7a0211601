"""Check a command line before Hydra runs it (docs/model.md §9): one line per bad input, nothing on disk.

Hydra reports its own errors (unknown key, wrong type, unknown group option) on several
lines with exit status 1, and only after it has made the run or sweep directory. `check`
composes the config of every job the command line asks for, with Hydra's own machinery
(the same search path, defaults and overrides as `@hydra.main`), and runs `validate` on
each — a sweep is checked job by job before its first job starts. Any problem becomes one
`ConfigError("<key or file>: <what is wrong>")`.

It also quotes numeric config-group choices (`level=2` -> `level='2'`): Hydra's override
parser reads `2` as an int and rejects it for a group ("Config group override must be a
string or a list"), so without this no numbered level or setup could be chosen.

    checked = check(sys.argv[1:])   # raises ConfigError
    launch(checked, task)            # or, if not checked.runnable: Hydra's own @hydra.main

Composed once: Hydra would compose the config of a run twice more (`get_mode`, then
`Hydra.run`), and a sweep's master config twice more. `launch` hands the config `check`
composed to Hydra's own `Hydra.run`/`Hydra.multirun` instead, exactly as Hydra would have
composed it (`_reuse`); everything else — callbacks, run_job, the sweeper, the launcher —
is Hydra's.

HYDRA_FULL_ERROR=1 re-raises Hydra's own exception (with its traceback); APF_NO_PREFLIGHT=1
skips the check (each job is still validated when it starts).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Callable

from .config import ConfigError, validate
from .hydra_errors import hydra_error_line
from .override_checks import check_dicts, check_groups
from .overrides import quote_group_numbers

CONFIG_MODULE_PATH = "conf"  # as in @hydra.main(config_path="conf") in apfcli/cli.py
CONFIG_NAME = "config"


def _hydra(args):
    """A Hydra instance with the search path @hydra.main builds for apfcli.cli."""
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_automatic_config_search_path
    from hydra.core.config_search_path import SearchPathQuery

    config_path = args.config_path if args.config_path is not None else CONFIG_MODULE_PATH
    search_path = create_automatic_config_search_path(None, "apfcli.cli", config_path)
    if args.config_dir is not None:
        d = os.path.abspath(args.config_dir)
        if not os.path.isdir(d):
            raise ConfigError(f"--config-dir: {d!r} is not a directory")
        search_path.prepend(provider="command-line", path=f"file://{d}",
                            anchor=SearchPathQuery(provider="schema"))
    return Hydra.create_main_hydra2(task_name="cli", config_search_path=search_path)


def _job_label(job: list[str], swept: set[str]) -> str:
    shown = [o for o in job if o.split("=", 1)[0] in swept] or job
    return " ".join(shown)


@dataclass
class Checked:
    """A checked command line: the argv to give Hydra and, when `runnable`, the config
    composed for it (a run's, or a sweep's master config) and the Hydra that composed it
    (still GlobalHydra's), for `launch`."""

    argv: list[str]
    runnable: bool = False
    hydra: Any = None
    config_name: str = CONFIG_NAME
    overrides: list[str] = field(default_factory=list)
    cfg: Any = None
    multirun: bool = False  # the -m flag


def check(argv: list[str]) -> Checked:
    """Compose and validate every job of the command line; returns what to run."""
    from hydra._internal.utils import get_args_parser
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    # intermixed: `apf kappa=1 -m level=1,2` is fine (Hydra's own parse_args would refuse
    # overrides after a flag; the returned argv puts them last). A bad flag: argparse says
    # so, exit 2.
    args = get_args_parser().parse_intermixed_args(argv)
    if os.environ.get("APF_NO_PREFLIGHT"):
        return Checked(argv)
    chosen = [flag for flag, on in (("--run", args.run), ("--multirun", args.multirun),
                                    ("--cfg", args.cfg), ("--info", args.info),
                                    ("--shell-completion", args.shell_completion)) if on]
    if len(chosen) > 1:  # Hydra would raise this with a traceback
        raise ConfigError(f"{' and '.join(chosen)}: give only one of --run, --multirun, --cfg, "
                          "--info and --shell-completion")
    keep = False
    try:
        hydra = _hydra(args)
        repo = hydra.config_loader.repository
        overrides = quote_group_numbers(list(args.overrides), repo.group_exists)
        check_groups(overrides, repo.group_exists)
        name = args.config_name or CONFIG_NAME
        new_argv = _replace(argv, args.overrides, overrides)
        if args.help or args.hydra_help or args.shell_completion:
            return Checked(new_argv)
        if args.cfg or args.info:  # Hydra shows the config, nothing runs: composing is enough
            hydra.compose_config(name, overrides, run_mode=RunMode.RUN,
                                 validate_sweep_overrides=not args.multirun)
            return Checked(new_argv)
        multirun = bool(args.multirun)
        if not multirun:
            try:
                cfg = hydra.compose_config(name, overrides, run_mode=RunMode.RUN)
            except Exception:  # a sweep without -m is fine if the config sets hydra.mode
                if hydra.get_mode(config_name=name, overrides=overrides) != RunMode.MULTIRUN:
                    raise
                multirun = True
            else:
                multirun = cfg.hydra.mode == RunMode.MULTIRUN
        if not multirun:
            HydraConfig.instance().set_config(cfg)
            check_dicts(cfg, overrides)
            validate(cfg)
        else:
            cfg = _check_sweep(hydra, name, overrides)
        # Hydra itself warns and switches a config that sets hydra.mode=RUN to a sweep
        # under -m; a rerun composes from its pickle: those go Hydra's own way
        keep = args.experimental_rerun is None and not (
            args.multirun and cfg.hydra.mode == RunMode.RUN)
        return Checked(new_argv, keep, hydra, name, overrides, cfg, bool(args.multirun))
    except ConfigError:
        raise
    except Exception as ex:  # Hydra's and OmegaConf's own errors
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        raise ConfigError(hydra_error_line(ex)) from ex
    finally:
        if not keep:
            GlobalHydra.instance().clear()


def launch(checked: Checked, task_function: Callable) -> None:
    """Run a runnable Checked as Hydra's @hydra.main would (`_run_hydra` after `get_mode`),
    with the config `check` composed: one composition instead of three."""
    from hydra._internal.utils import run_and_report
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    hydra, cfg = checked.hydra, checked.cfg
    overrides = list(checked.overrides)
    try:
        # as hydra._internal.utils._run_app: a config that does not set hydra.mode gets it
        # from the flag, and the override that says so
        if cfg.hydra.mode is None:
            mode = RunMode.MULTIRUN if checked.multirun else RunMode.RUN
            overrides.append(f"hydra.mode={mode.name}")
            _set_mode(cfg, mode)
        else:
            mode = cfg.hydra.mode
        _reuse(hydra.config_loader, cfg, checked.config_name, overrides)
        if mode == RunMode.RUN:
            run_and_report(lambda: hydra.run(config_name=checked.config_name,
                                             task_function=task_function, overrides=overrides))
        else:
            run_and_report(lambda: hydra.multirun(config_name=checked.config_name,
                                                  task_function=task_function,
                                                  overrides=overrides))
    finally:
        GlobalHydra.instance().clear()


def _set_mode(cfg, mode) -> None:
    """cfg as if composed with the override `hydra.mode=<mode>` added last: the mode set,
    and the override recorded after the others (hydra.overrides.hydra)."""
    from omegaconf import open_dict, read_write

    with read_write(cfg.hydra), open_dict(cfg.hydra):
        cfg.hydra.mode = mode
        cfg.hydra.overrides.hydra.append(f"hydra.mode={mode.name}")


def _reuse(loader, cfg, config_name: str, overrides: list[str]) -> None:
    """The loader's next composition of (config_name, overrides) returns `cfg` instead of
    composing it again; any other composition (a sweep's jobs) composes as usual."""
    load = loader.load_configuration

    def load_configuration(*args: Any, **kw: Any):
        asked = {**dict(zip(("config_name", "overrides"), args)), **kw}
        if asked.get("config_name") == config_name and list(asked.get("overrides") or []) == overrides:
            loader.load_configuration = load  # once
            return cfg
        return load(*args, **kw)

    loader.load_configuration = load_configuration


def _check_sweep(hydra, name: str, overrides: list[str]) -> Any:
    """Every job of a basic sweep (as BasicSweeper expands it); other sweepers choose their
    values while they run: check their fixed part here, each job again when it starts.
    Returns the sweep's master config."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode
    from omegaconf import OmegaConf, open_dict

    master = hydra.compose_config(name, overrides, run_mode=RunMode.MULTIRUN)
    sweeper = master.hydra.sweeper
    task = list(OmegaConf.to_container(master.hydra.overrides.task, resolve=False))
    parser = OverridesParser.create(config_loader=hydra.config_loader)
    if str(sweeper.get("_target_", "")).endswith("basic_sweeper.BasicSweeper"):
        params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
        parsed = parser.parse_overrides(params + task)
        for o in parsed:
            if o.is_sweep_override() and not o.is_discrete_sweep():
                raise ConfigError(f"{o.get_key_element()}: the basic sweeper takes lists "
                                  "(a,b,c) and range(); interval() needs a sweeper that "
                                  "samples, e.g. hydra/sweeper=optuna")
        jobs = BasicSweeper.split_arguments(parsed, None)[0]
        swept = {o.get_key_element() for o in parsed if o.is_sweep_override()}
    else:
        parsed = parser.parse_overrides(task)
        jobs = [[o.input_line for o in parsed if not o.is_sweep_override()]]
        swept = set()
    bad: list[tuple[int, list[str], str]] = []
    compose = _SweepComposer(hydra, master, parser)
    basic = bool(swept) or str(sweeper.get("_target_", "")).endswith("basic_sweeper.BasicSweeper")
    dirname_conf = OmegaConf.to_container(master.hydra.job.config.override_dirname, resolve=True)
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
                subs.append(_job_subdir(cfg, num, job, dirname_conf))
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
    return master


def _job_subdir(cfg, num: int, job: list[str], dirname_conf: dict) -> str:
    """The directory a basic sweep's job `num` writes into, below hydra.sweep.dir: its
    hydra.sweep.subdir resolved as the launcher resolves it (job num, id, override_dirname
    set; apfcli/verify.py builds override_dirname as Hydra does)."""
    from omegaconf import OmegaConf, open_dict, read_write

    from .verify import override_dirname

    with read_write(cfg.hydra), open_dict(cfg.hydra):
        cfg.hydra.job.id = num
        cfg.hydra.job.override_dirname = override_dirname(job, dirname_conf)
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

    from .verify import collisions, nums_text, subdirs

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
    """A sweep job's config as the launcher composes it (ConfigLoader.load_sweep_config),
    fast: jobs that choose the same config-group options share one composition, and each
    job's value overrides are applied to a copy of it, as Hydra applies them after the
    defaults list (ConfigLoaderImpl._apply_overrides_to_config)."""

    def __init__(self, hydra, master, parser):
        self.hydra, self.master, self.parser = hydra, master, parser
        self.repo = hydra.config_loader.repository
        self.bases: dict[tuple[str, ...], Any] = {}

    def __call__(self, job: list[str]):
        import copy

        from hydra._internal.config_loader_impl import ConfigLoaderImpl

        parsed = self.parser.parse_overrides(job)
        groups = tuple(o.input_line for o in parsed
                       if self.repo.group_exists(o.key_or_group) and not isinstance(o.value(), dict))
        values = [o for o in parsed if o.input_line not in groups]
        base = self.bases.get(groups)
        if base is None:
            try:
                base = self.hydra.config_loader.load_sweep_config(self.master, list(groups))
            except Exception as ex:
                base = ex
            self.bases[groups] = base
        if isinstance(base, Exception):
            raise base
        cfg = copy.deepcopy(base)
        ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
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


__all__ = ["Checked", "check", "launch", "hydra_error_line"]
