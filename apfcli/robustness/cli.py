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

import json
import os
import shutil
import signal
import sys
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, List, Optional

import hydra
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.markup import escape

from ..atomic import atomic_write_json
from ..config import ConfigError, to_plain
from ..world.families import Family, member
from . import figures, outputs
from .plan import make_plan
from .runner import MAPS, STUDY, done_maps, run_maps, shard_of, workers_of

PROG = "apf-robustness"
err_console = Console(stderr=True)


@dataclass
class RobustnessConf:
    """The study's keys (conf/robustness.yaml); the family is the `mapfamily` group."""

    mapfamily: Any = None
    maps: int = 64
    map_seed: int = 0
    seeds: int = 4
    seed: int = 0
    episodes: int = 2500
    claims: Any = "all"
    set: List[str] = field(default_factory=list)
    out: str = "outputs/robustness"
    resume: bool = False
    workers: int = 0
    progress: bool = True
    plots: bool = True
    shard: Optional[int] = None
    shards: int = 8


def register() -> None:
    """The schema under the name conf/robustness.yaml's defaults list uses."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="robustness_schema", node=RobustnessConf)


def fail(msg: str) -> None:
    """One line on stderr, exit status 2."""
    err_console.print(f"[bold red]{PROG}: error:[/] {escape(msg)}", highlight=False, soft_wrap=True)
    sys.exit(2)


def check(cfg) -> Family:
    """The keys' ranges and the family itself; ConfigError names what is wrong."""
    for k in ("maps", "seeds", "episodes", "shards"):
        if int(cfg[k]) < 1:
            raise ConfigError(f"{k}: must be >= 1, got {cfg[k]}")
    for k in ("seed", "map_seed", "workers"):
        if int(cfg[k]) < 0:
            raise ConfigError(f"{k}: must be >= 0, got {cfg[k]}")
    if cfg.shard is not None and not 0 <= int(cfg.shard) < int(cfg.shards):
        raise ConfigError(f"shard: must be in 0..{int(cfg.shards) - 1} (shards={cfg.shards}), got {cfg.shard}")
    out = Path(str(cfg.out))
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out: {out} is a file, not a directory")
    return Family.of(to_plain(cfg.mapfamily) if isinstance(cfg.mapfamily, DictConfig) else cfg.mapfamily)


def settings_of(cfg) -> dict:
    """What the study's results depend on, besides the family and the claims."""
    return {"maps": int(cfg.maps), "map_seed": int(cfg.map_seed), "seeds": int(cfg.seeds),
            "seed": int(cfg.seed), "episodes": int(cfg.episodes), "set": list(cfg.set)}


def _own_files(out: Path) -> bool:
    """Does DIR hold only what a study (and Hydra's run of it) writes?"""
    ours = {STUDY, MAPS, outputs.JSON, outputs.MARKDOWN, figures.GALLERY, figures.STATISTICS,
            ".hydra", "shards"}
    return all(p.name in ours or p.name.startswith(".") for p in out.iterdir())


def prepare_dir(out: Path, plan, resume: bool, multirun: bool) -> dict[int, dict]:
    """Make DIR ready; the maps it already holds for this study (resume), else none."""
    sig = plan.signature()
    if out.is_dir() and (out / STUDY).exists():
        try:
            stored = json.loads((out / STUDY).read_text()).get("signature", {})
        except (OSError, ValueError):
            stored = {}
        same = json.dumps(stored, sort_keys=True) == json.dumps(json.loads(json.dumps(sig)), sort_keys=True)
        if resume or multirun:
            if not same:
                diff = [k for k in sig if json.dumps(stored.get(k), sort_keys=True)
                        != json.dumps(json.loads(json.dumps(sig[k])), sort_keys=True)]
                key = "resume" if resume else "out"
                raise ConfigError(f"{key}: {out} holds a study of another "
                                  f"{'/'.join(diff) or 'kind'}; give another out="
                                  + (" or drop resume" if resume else ""))
            return done_maps(out)
        for p in (out / MAPS).glob("*.json"):
            p.unlink()
    elif out.is_dir() and not _own_files(out):
        raise ConfigError(f"out: {out} exists and is not a robustness study; refusing to write into it")
    return {}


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
    study = json.loads((out / STUDY).read_text())
    results = list(done_maps(out).values())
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
            s = aggregate(out, plots=bool(config.plots))
            err_console.print(f"{PROG}: {s['maps_done']}/{s['maps_planned']} maps; wrote "
                              f"{out / outputs.MARKDOWN}", highlight=False)


def _bar(enabled: bool):
    """One progress display for the study's pool: a live bar on a terminal, plain lines in
    a log (apfcli/ui/console.py)."""
    from ..ui.console import progress

    return progress(err_console, enabled=enabled)


def study(cfg: DictConfig) -> Optional[dict]:
    """One study (or one shard of it): plan, train map by map, write; the summary."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    t0 = time.perf_counter()
    multirun = HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    out = Path(str(cfg.out))
    try:
        fam = check(cfg)
        plan = make_plan(to_plain(cfg.mapfamily), settings_of(cfg), to_plain_any(cfg.claims),
                         extra=list(cfg.set))
        done = prepare_dir(out, plan, bool(cfg.resume), multirun)
    except ConfigError as e:
        _clean(out)
        fail(str(e))
    workers = workers_of(int(cfg.workers))
    meta = {"family": fam.name, "setup": fam.setup, **plan.settings,
            "claims_selected": [c["id"] for c in plan.claims], "configs": len(plan.configs),
            "agents": plan.agents, "workers": workers,
            "cpus": os.cpu_count(), "fixed_map": _fixed_map(fam)}
    atomic_write_json(out / STUDY, {"signature": plan.signature(), "meta": meta, "claims": plan.claims})
    mine = shard_of(len(plan.maps), None if cfg.shard is None else int(cfg.shard), int(cfg.shards))
    todo = [i for i in mine if i not in done]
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
            run_maps(plan, out, todo, workers, on_done=finished, progress=moved)
    except KeyboardInterrupt:  # what is done is kept, and summarised for a look
        if not multirun and done_maps(out):
            aggregate(out, plots=False, wall=time.perf_counter() - t0)
        raise
    if multirun:
        return None
    s = aggregate(out, plots=bool(cfg.plots), wall=time.perf_counter() - t0)
    print(outputs.table(s), end="")
    err_console.print(f"{PROG}: wrote {out / outputs.MARKDOWN} and {out / outputs.JSON} "
                      f"({time.perf_counter() - t0:.0f} s)", highlight=False)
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
    return study(cfg)


def _argv(argv: list[str]) -> list[str]:
    """`family=X` is `mapfamily=X`; -m without shard= sweeps shard=range(shards)."""
    out = ["mapfamily" + a[len("family"):] if a.startswith("family=") else a for a in argv]
    if any(a in ("-m", "--multirun") for a in out) and not any(a.startswith("shard=") for a in out):
        n = next((a.split("=", 1)[1] for a in out if a.startswith("shards=")), None)
        if n is None:
            n = str(OmegaConf.create(resources.files("apfcli.conf").joinpath("robustness.yaml")
                                     .read_text()).shards)
        if not n.isdigit() or int(n) < 1:
            fail(f"shards: must be an integer >= 1, got {n}")
        out.append(f"shard=range({int(n)})")
    return out


def preflight(argv: list[str]) -> None:
    """Compose the config as Hydra will (sweep values left out) and check it: bad input
    fails here with one line, before Hydra makes any directory."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from ..preflight import hydra_error_line

    flags = {"-m", "--multirun"}
    overrides = [a for a in argv if not a.startswith("-") and a not in flags]
    if len(overrides) != len([a for a in argv if a not in flags]):
        return  # --help, --cfg, -c ...: Hydra's own
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
        fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
        with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
            cfg = compose(config_name="robustness", overrides=fixed)
        check(cfg)
    except ConfigError as e:
        fail(str(e))
    except Exception as ex:  # noqa: BLE001 — Hydra's and OmegaConf's own errors
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        fail(hydra_error_line(ex))
    finally:
        GlobalHydra.instance().clear()


def main() -> None:
    """The `apf-robustness` command."""
    register()
    argv = _argv(sys.argv[1:])
    preflight(argv)
    sys.argv = [sys.argv[0], *argv]
    signal.signal(signal.SIGTERM, lambda s, f: (_ for _ in ()).throw(KeyboardInterrupt()))
    try:
        _hydra_main()
    except KeyboardInterrupt:
        err_console.print(f"[bold yellow]{PROG}: interrupted[/]: the maps done so far are in "
                          "DIR/maps/ (and summarised in DIR/robustness.json); rerun with "
                          "resume=true to continue", highlight=False)
        sys.exit(130)


if __name__ == "__main__":
    main()
