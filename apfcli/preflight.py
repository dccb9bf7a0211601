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
import re
from dataclasses import dataclass, field
from typing import Any, Callable

from .config import ConfigError, validate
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


def _first_line(text: Any) -> str:
    lines = [ln.strip() for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[0] if lines else str(text)


_CONVERT = re.compile(r"Value '(.*)' of type '\w+' could not be converted to (\w+)")
_TYPES = {"Integer": "an integer", "Float": "a number", "Boolean": "true or false",
          "String": "a string"}


def hydra_error_line(ex: BaseException) -> str:
    """One line naming the key (or override) and what is wrong, for a Hydra/OmegaConf error."""
    from hydra.errors import MissingConfigException, OverrideParseException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

    if isinstance(ex, ConfigError):
        return str(ex)
    if isinstance(ex, MissingConfigException) and ex.missing_cfg_file:
        group, _, option = ex.missing_cfg_file.rpartition("/")
        if group and ex.options:
            return (f"{group}: unknown option {option!r} "
                    f"(choose from {', '.join(sorted(map(str, ex.options)))})")
        return _first_line(ex)
    if isinstance(ex, OverrideParseException):
        return (f"{ex.override}: cannot parse this override ({_first_line(ex.message)}); "
                "quote a value with special characters: key='a#b'")
    cause = ex.__cause__ if isinstance(ex.__cause__, OmegaConfBaseException) else ex
    if isinstance(cause, OmegaConfBaseException):
        key = getattr(cause, "full_key", None) or ""
        msg = _first_line(getattr(cause, "msg", None) or cause)
        if isinstance(cause, (ConfigKeyError, ConfigAttributeError)) \
                and re.match(r"Key '.*' not in", msg):
            return f"{key}: unknown key (apf --cfg job lists every key)"
        m = _CONVERT.search(msg)
        if m:
            msg = f"must be {_TYPES.get(m.group(2), m.group(2))}, got {m.group(1)!r}"
        m = re.match(r"Value '(.*)' is not a valid bool", msg)
        if m:
            msg = f"must be true or false, got {m.group(1)!r}"
        return f"{key}: {msg}" if key else msg
    msg = " ".join(str(ex).split())
    if "Ambiguous value for argument" in msg:
        arg = re.search(r"argument '([^']*)'", msg)
        return (f"{arg.group(1) if arg else 'override'}: several values need -m (--multirun) "
                "to sweep, or key=[a,b] for a list")
    return msg


def check_job_dir(cfg, multirun: bool) -> None:
    """A job's directory (hydra.run.dir, or hydra.sweep.dir/subdir) can be made: not a
    file, not inside one, no name too long (apfcli/lock.py); else ConfigError. Hydra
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
            check_job_dir(cfg, multirun=False)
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


def launch(checked: Checked, task_function: Callable,
           around: Callable[[Callable[[], Any]], Any] = lambda run: run()) -> None:
    """Run a runnable Checked as Hydra's @hydra.main would (`_run_hydra` after `get_mode`),
    with the config `check` composed: one composition instead of three. `around(run)`
    runs Hydra's run or multirun (apfcli/cli.py: what Hydra itself fails to write)."""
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
            run_and_report(lambda: around(lambda: hydra.run(
                config_name=checked.config_name, task_function=task_function,
                overrides=overrides)))
        else:
            run_and_report(lambda: around(lambda: hydra.multirun(
                config_name=checked.config_name, task_function=task_function,
                overrides=overrides)))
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
    for num, job in enumerate(jobs):
        try:
            cfg = compose(list(job))
            with open_dict(cfg):
                cfg.hydra.job.num = num
            HydraConfig.instance().set_config(cfg)
            check_dicts(cfg, task + list(job))
            validate(cfg)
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
    return master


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
