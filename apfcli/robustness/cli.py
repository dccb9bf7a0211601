"""`apf-robustness`: the Hydra entry point of a robustness study (docs/robustness.md).

    apf-robustness family=setup1 maps=64 seeds=4 out=DIR
    apf-robustness family=setup2 maps=200 resume=true
    apf-robustness -m family=setup1 maps=200 shards=20 hydra/launcher=submitit_slurm

A single run studies every map in worker processes on this machine. A multirun (-m) is one
job per shard of the maps (`shard=range(shards)` is added if the command line names no
`shard`), so any Hydra launcher spreads the maps, e.g. over a Slurm cluster; when every
shard is done, the Aggregate callback writes DIR/robustness.json and DIR/ROBUSTNESS.md.
Bad input: one line, exit status 2, nothing written (docs/model.md §9).
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import sys
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, List, Optional

import hydra
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.markup import escape

from ..atomic import atomic_write_json
from ..report.thesis.context import ALPHA
from ..report.thesis.provenance import code_version
from ..run.config import ConfigError, to_plain
from ..world.families import Family, member
from . import figures, outputs, power
from .plan import make_plan, shipped_study
from .runner import STUDY, done_maps, run_maps, shard_of, workers_of
from .store import checked_maps, inspect_out, prepare, read_study

PROG = "apf-robustness"
err_console = Console(stderr=True)
# the most maps a study may plan: they are drawn (milliseconds each) and held before the
# first trains; a larger study is several, each with its own map_seed
MAX_MAPS = 10_000
SEED_MAX = 2**63 - 1  # generator and training seeds: numpy's and JSON readers' int64


@dataclass
class RobustnessConf:
    """The study's keys and their types; their values are conf/robustness.yaml's, written
    there once (a field without a default is MISSING until the YAML sets it). The family is
    the `mapfamily` group."""

    mapfamily: Any
    maps: int
    map_seed: int
    seeds: int
    seed: int
    episodes: int
    claims: Any
    set: List[str]
    out: str
    resume: bool
    workers: int
    progress: bool
    plots: bool
    shard: Optional[int]
    shards: int


def register() -> None:
    """The schema under the name conf/robustness.yaml's defaults list uses."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="robustness_schema", node=RobustnessConf)


def fail(msg: str) -> None:
    """One line on stderr, exit status 2 (a control character in the input shown escaped)."""
    msg = "".join(c if c.isprintable() else repr(c)[1:-1] for c in msg)
    err_console.print(f"[bold red]{PROG}: error:[/] {escape(msg)}", highlight=False, soft_wrap=True)
    sys.exit(2)


def check_study(cfg) -> Family:
    """The keys' ranges and the family itself; ConfigError names what is wrong."""
    from omegaconf.errors import OmegaConfBaseException

    for k in list(cfg.keys()):  # an interpolation that does not resolve: name its key
        try:
            v = cfg[k]
            if OmegaConf.is_config(v):
                OmegaConf.to_container(v, resolve=True)
        except OmegaConfBaseException as e:
            raise ConfigError(f"{k}: {str(getattr(e, 'msg', e)).strip().splitlines()[0]}") from None
    for k in ("maps", "seeds", "episodes", "shards"):
        if int(cfg[k]) < 1:
            raise ConfigError(f"{k}: must be >= 1, got {cfg[k]}")
    for k in ("seed", "map_seed", "workers"):
        if int(cfg[k]) < 0:
            raise ConfigError(f"{k}: must be >= 0, got {cfg[k]}")
    for k in ("maps", "shards"):
        if int(cfg[k]) > MAX_MAPS:
            raise ConfigError(f"{k}: at most {MAX_MAPS} (maps are drawn before the first one "
                              f"trains), got {cfg[k]}; study more maps as several studies with "
                              "their own map_seed")
    # the seeds a study uses: seed .. seed + seeds - 1, and map_seed on (repeats skipped)
    for k, used in (("seed", int(cfg.seeds)), ("map_seed", 100 * int(cfg.maps))):
        if int(cfg[k]) + used > SEED_MAX:
            raise ConfigError(f"{k}: too large, got {cfg[k]}: the seeds it starts must stay "
                              "below 2**63")
    if int(cfg.workers) > 4 * (os.cpu_count() or 1) + 64:
        raise ConfigError(f"workers: at most {4 * (os.cpu_count() or 1) + 64} processes "
                          f"(0 = one per CPU), got {cfg.workers}")
    if cfg.shard is not None and not 0 <= int(cfg.shard) < int(cfg.shards):
        raise ConfigError(f"shard: must be in 0..{int(cfg.shards) - 1} (shards={cfg.shards}), got {cfg.shard}")
    from .store import out_problem

    problem = out_problem(Path(str(cfg.out)))
    if problem:
        raise ConfigError(problem)
    return Family.of(to_plain(cfg.mapfamily) if isinstance(cfg.mapfamily, DictConfig) else cfg.mapfamily)


def settings_of(cfg) -> dict:
    """What the study's results depend on, besides the family and the claims."""
    return {"maps": int(cfg.maps), "map_seed": int(cfg.map_seed), "seeds": int(cfg.seeds),
            "seed": int(cfg.seed), "episodes": int(cfg.episodes), "set": list(cfg.set)}


def prepare_dir(out: Path, plan, resume: bool, multirun: bool) -> dict[int, dict]:
    """Make DIR ready; the maps it already holds for this study (resume), else none."""
    done = inspect_out(out, plan, resume, multirun)
    prepare(out, resume, multirun)
    return done


# what preflight planned and found in DIR, for the run that follows in this process (a
# plan of the setup-1 family's 41 configs takes seconds to compose)
_PLANNED: dict[str, Any] = {}


def plan_of(cfg):
    """The study's plan (ConfigError), composed once per process for the same settings and
    thesis data."""
    from . import plan as planning

    thesis = planning.load_thesis()
    key = json.dumps([to_plain_any(cfg.mapfamily), settings_of(cfg), to_plain_any(cfg.claims),
                      thesis], sort_keys=True, default=str)
    if _PLANNED.get("key") != key:
        _PLANNED.clear()
        plan = make_plan(to_plain(cfg.mapfamily), settings_of(cfg), to_plain_any(cfg.claims),
                         thesis=thesis, extra=list(cfg.set))
        _PLANNED.update(key=key, plan=plan)
    return _PLANNED["plan"]


def _fixed_map(fam: Family) -> str:
    """Is the family's fixed setup map a member of it?"""
    if fam.setup is None:
        return ""
    try:
        import yaml

        rows = yaml.safe_load(resources.files("apfcli.conf").joinpath("setup", f"{fam.setup}.yaml")
                              .read_text())["map"]
    except (OSError, KeyError, TypeError):
        return ""
    found = member(fam, rows)
    if found is None:
        return "**no**"
    return "yes (" + ", ".join(f"{k} = {v}" for k, v in found.items() if k not in ("W", "H")) + ")"


def aggregate(out: Path, plots: bool = True, wall: Optional[float] = None) -> dict:
    """robustness.json, ROBUSTNESS.md and the figures from DIR/study.json and DIR/maps/."""
    study = read_study(out)
    results = list(checked_maps(out, claims=[c["id"] for c in study["claims"]]).values())
    meta = dict(study["meta"])
    if wall is not None:
        meta["wall_time_s"] = wall
    meta["map_wall_s"] = sum(r.get("wall_s") or 0.0 for r in results)
    summary = outputs.summarize(meta, study["claims"], results)
    figs = figures.draw(out, summary) if plots and results else []
    outputs.write(out, summary, figs)
    return summary


class Aggregate(Callback):
    """After a multirun (every shard done): aggregate its study (hydra.callbacks)."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        out = Path(str(config.out))
        if (out / STUDY).exists():
            try:
                s = aggregate(out, plots=bool(config.plots))
            except ConfigError as e:
                fail(str(e))
            err_console.print(f"{PROG}: {s['maps_done']}/{s['maps_planned']} maps; wrote "
                              f"{out / outputs.MARKDOWN}", highlight=False)


def _bar(enabled: bool):
    """One progress display for the study's pool: a live bar on a terminal, plain lines in
    a log (apfcli/run/ui/console.py)."""
    from ..run.ui.console import progress

    return progress(err_console, enabled=enabled)


def study(cfg: DictConfig) -> Optional[dict]:
    """One study (or one shard of it): plan, train map by map, write; the summary."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    t0 = time.perf_counter()
    multirun = HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    out = Path(str(cfg.out))
    try:
        fam = check_study(cfg)
        plan = plan_of(cfg)
        design = power.power_of(plan.claims, int(cfg.seeds))
        warning = power.check_seeds(design, int(cfg.seeds))
        done = prepare_dir(out, plan, bool(cfg.resume), multirun)
    except ConfigError as e:
        _clean(out)
        fail(str(e))
    if warning:
        err_console.print(f"[bold yellow]{PROG}: {escape(warning)}[/]", highlight=False, soft_wrap=True)
    mine = shard_of(len(plan.maps), None if cfg.shard is None else int(cfg.shard), int(cfg.shards))
    todo = [i for i in mine if i not in done]
    workers = workers_of(int(cfg.workers), plan.agents * len(todo))
    meta = {"family": fam.name, "setup": fam.setup, **plan.settings, "alpha": ALPHA, "power": design,
            "claims_selected": [c["id"] for c in plan.claims], "configs": len(plan.configs),
            "agents": plan.agents, "workers": workers,
            "cpus": os.cpu_count(), "fixed_map": _fixed_map(fam), "code": code_version()}
    atomic_write_json(out / STUDY, {"signature": plan.signature(), "meta": meta, "claims": plan.claims})
    label = f"{fam.name}" + (f" shard {cfg.shard}/{cfg.shards}" if cfg.shard is not None else "")
    err_console.print(f"{PROG}: family {fam.name}, {len(mine)} maps ({len(mine) - len(todo)} done), "
                      f"{len(plan.claims)} claims, {len(plan.configs)} configs = {plan.agents} agents "
                      f"per map, {min(workers, max(1, len(todo)))} process(es) -> {out}", highlight=False)
    try:
        with _bar(bool(cfg.progress)) as bar:
            maps = [len(mine) - len(todo)]

            def what() -> str:
                return f"{label}: {maps[0]}/{len(mine)} maps"
            task = bar.add_task(what(), total=None, unit="agent-moves")

            def finished(r: dict) -> None:
                maps[0] += 1
                bar.update(task, description=what())

            def moved(done: float, expected: float) -> None:
                bar.update(task, completed=done, total=max(done, expected, 1.0))
            rate = run_maps(plan, out, todo, workers, on_done=finished, progress=moved)
    except KeyboardInterrupt:  # what is done is kept, and summarised for a look
        if not multirun and done_maps(out):
            try:
                aggregate(out, plots=False, wall=time.perf_counter() - t0)
            except ConfigError:
                pass  # a map file that does not check: resume will say so
        raise
    if multirun:
        if rate:
            err_console.print(f"{PROG}: {label}: {rate}", highlight=False, soft_wrap=True)
        return None
    s = aggregate(out, plots=bool(cfg.plots), wall=time.perf_counter() - t0)
    print(outputs.table(s), end="")
    err_console.print(f"{PROG}: wrote {out / outputs.MARKDOWN} and {out / outputs.JSON} "
                      f"({time.perf_counter() - t0:.0f} s)", highlight=False)
    if rate:
        err_console.print(f"{PROG}: {rate}", highlight=False, soft_wrap=True)
    return s


def to_plain_any(v: Any) -> Any:
    """A config value as plain Python (lists of a ListConfig)."""
    return OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v


def _clean(out: Path) -> None:
    """After bad input: leave nothing behind (Hydra made DIR/.hydra already)."""
    if out.is_dir() and all(p.name == ".hydra" for p in out.iterdir()):
        shutil.rmtree(out, ignore_errors=True)


@hydra.main(version_base="1.3", config_path="pkg://apfcli.conf", config_name="robustness")
def _hydra_main(cfg: DictConfig):
    try:
        return study(cfg)
    except ConfigError as e:  # found only late (a shard's job in another process)
        fail(str(e))


def _split(text: str) -> list[str]:
    """Text split at its top-level commas (not inside brackets, braces or quotes)."""
    items, depth, quote, cur = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        cur += ch
    return [*items, cur]


def _quoted(item: str) -> str:
    item = item.strip()
    if len(item) >= 2 and item[0] == item[-1] and item[0] in "'\"":
        return item
    return "'" + item.replace("\\", "\\\\").replace("'", "\\'") + "'"


def set_arg(arg: str) -> str:
    """`set=[max_steps=60,kappa=5]`, as the docs write it and as bash leaves
    `set=['max_steps=60']`: Hydra's grammar takes no `=` inside an unquoted list item, so
    each item is quoted for it (`set=['max_steps=60','kappa=5']`); `set=max_steps=60` is a
    list of one. A form Hydra reads as a list already is left as it is."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    value = arg[len("set="):].strip()
    try:
        if isinstance(OverridesParser.create().parse_override(arg).value(), list):
            return arg
    except Exception:  # noqa: BLE001 — Hydra's parse error: quote the items below
        pass
    if value.startswith("[") and value.endswith("]"):
        value = value[1:-1]
    items = [i for i in _split(value) if i.strip()]
    return "set=[" + ",".join(_quoted(i) for i in items) + "]"


def _argv(argv: list[str]) -> list[str]:
    """`family=X` is `mapfamily=X`; `set=[k=v,...]` is quoted for Hydra (set_arg); -m without
    shard= sweeps shard=range(shards)."""
    out = ["mapfamily" + a[len("family"):] if a.startswith("family=") else a for a in argv]
    # a family named by a number is still a name (Hydra reads `1` as an int, no group option)
    out = [f"mapfamily='{a[10:]}'" if a.startswith("mapfamily=")
           and re.fullmatch(r"[-+.\deE_]+|nan|inf|true|false|null", a[10:], re.I) else a
           for a in out]
    out = [set_arg(a) if a.startswith("set=") else a for a in out]
    if any(a in ("-m", "--multirun") for a in out) and not any(a.startswith("shard=") for a in out):
        n = next((a.split("=", 1)[1] for a in out if a.startswith("shards=")), None)
        if n is None:
            n = str(shipped_study().shards)
        if not n.isdigit() or int(n) < 1:
            fail(f"shards: must be an integer >= 1, got {n}")
        out.append(f"shard=range({int(n)})")
    return out


def make_out(out: Path) -> None:
    """DIR made now, once the study is accepted: a directory that cannot be made (a
    read-only file system, /proc) is one line here, not Hydra's traceback; what this made
    is taken away again if it fails."""
    missing = [p for p in (out, *out.parents) if not p.exists()]
    made = []
    try:
        for p in reversed(missing):
            p.mkdir()
            made.append(p)
    except OSError as e:
        for p in reversed(made):
            with contextlib.suppress(OSError):
                p.rmdir()
        raise ConfigError(f"out: cannot make {out}: {e.strerror or e}") from None


def preflight(argv: list[str]) -> None:
    """Compose the config as Hydra will (sweep values left out) and check it: bad input
    fails here with one line, before Hydra makes any directory."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from ..run.preflight import hydra_error_line

    flags = {"-m", "--multirun"}
    overrides = [a for a in argv if not a.startswith("-") and a not in flags]
    if len(overrides) != len([a for a in argv if a not in flags]):
        return  # --help, --cfg, -c ...: Hydra's own
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
        multirun = any(a in flags for a in argv)
        for o in parsed:
            if o.is_sweep_override() and not multirun:
                raise ConfigError(f"{o.key_or_group}: several values need -m (--multirun) to "
                                  "sweep, or key=[a,b] for a list")
            if o.is_sweep_override() and o.key_or_group != "shard":
                raise ConfigError(f"{o.key_or_group}: a multirun sweeps shard= only (its jobs "
                                  "share one out=); run one study per value")
        fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
        with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
            cfg = compose(config_name="robustness", overrides=fixed)
        check_study(cfg)
        # the whole plan and DIR's state now, while nothing is written: Hydra writes
        # DIR/.hydra (a multirun DIR/shards) before the study's own code runs
        out = Path(str(cfg.out))
        plan = plan_of(cfg)
        power.check_seeds(power.power_of(plan.claims, int(cfg.seeds)), int(cfg.seeds))  # its warning: study()
        inspect_out(out, plan, bool(cfg.resume), multirun)
        make_out(out)
    except ConfigError as e:
        fail(str(e))
    except Exception as ex:  # noqa: BLE001 — Hydra's and OmegaConf's own errors
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        fail(hydra_error_line(ex))
    finally:
        GlobalHydra.instance().clear()


def main() -> None:
    """The `apf-robustness` command (`apf-robustness merge DIR...`: apfcli/robustness/merge.py)."""
    if sys.argv[1:2] == ["merge"]:
        from .merge import main as merge_main

        merge_main(sys.argv[2:], aggregate)
        return
    register()
    argv = _argv(sys.argv[1:])
    preflight(argv)
    sys.argv = [sys.argv[0], *argv]
    _SIGNAL.clear()
    signal.signal(signal.SIGTERM, _stop)  # SIGINT: Python's own KeyboardInterrupt
    try:
        _hydra_main()
    except KeyboardInterrupt:
        sig = _SIGNAL[0] if _SIGNAL else signal.SIGINT
        err_console.print(f"[bold yellow]{PROG}: interrupted ({signal.Signals(sig).name})[/]: "
                          "the maps done so far are in DIR/maps/ (and summarised in "
                          "DIR/robustness.json); rerun with resume=true to continue",
                          highlight=False)
        sys.exit(128 + sig)  # as apf: 130 for SIGINT, 143 for SIGTERM (apfcli/run/signals.py)


_SIGNAL: list[int] = []  # the first SIGINT/SIGTERM this process got


def _stop(signum, frame) -> None:
    """SIGTERM: stop the study now (what is done is kept); the exit status says which."""
    if not _SIGNAL:
        _SIGNAL.append(signum)
    raise KeyboardInterrupt


if __name__ == "__main__":
    main()
