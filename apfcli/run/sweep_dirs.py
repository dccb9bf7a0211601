"""A sweep directory checked before a report reads it (docs/model.md §8): its
multirun.yaml's jobs must map to distinct directories (`hydra.sweep.subdir=same` overwrote
all but the last), and each job directory must hold the job its sweep put there; a run in
it is checked by apfcli/verify.py. preflight uses the same pieces before a sweep starts
(`subdirs`, `collisions`)."""
from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .verify import UnverifiedRun


def _yaml(path: Path) -> Any:
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    with open(path, encoding="utf-8") as f:
        return yaml.load(f, Loader=loader)  # noqa: S506 — a safe loader


def sweep_jobs(multirun: dict[str, Any]) -> list[list[str]] | None:
    """The override lists of a basic sweep's jobs (as BasicSweeper expands its
    multirun.yaml), or None for another sweeper (it chose its jobs while it ran) or a
    multirun.yaml that does not say."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from .overrides import sweep_jobs as expand

    h = multirun.get("hydra") if isinstance(multirun, dict) else None
    try:
        task = list(h["overrides"]["task"])
    except (TypeError, KeyError):  # not what Hydra writes: no jobs to check against
        return None
    sweeper = h.get("sweeper") or {}
    if not str(sweeper.get("_target_", "")).endswith("basic_sweeper.BasicSweeper"):
        return None
    params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
    parsed = OverridesParser.create().parse_overrides(params + task)
    try:
        return [list(j) for j in expand(parsed)]
    except ValueError:  # interval(): no basic sweep could have run it
        return None


def override_dirname(job: Sequence[str], conf: dict[str, Any], parsed: Sequence | None = None) -> str:
    """hydra.job.override_dirname of a job, as Hydra builds it from its overrides (`parsed`:
    the job's overrides parsed already)."""
    if parsed is None:
        from hydra.core.override_parser.overrides_parser import OverridesParser

        parsed = OverridesParser.create().parse_overrides(list(job))
    exclude = set(conf.get("exclude_keys") or [])
    lines = sorted(o.input_line for o in parsed if o.key_or_group not in exclude)
    return re.sub("=", str(conf.get("kv_sep", "=")), str(conf.get("item_sep", ",")).join(lines))


def subdirs(cfg, jobs: Sequence[Sequence[str]]) -> list[str]:
    """The directory (hydra.sweep.subdir, normalised) each job of a sweep writes into,
    given the sweep's master config `cfg` (a DictConfig with its `hydra` node); ConfigError
    if the pattern cannot be resolved for a job."""
    from omegaconf import OmegaConf, open_dict

    h = OmegaConf.to_container(cfg.hydra, resolve=False)
    conf = ((h.get("job") or {}).get("config") or {}).get("override_dirname") or {}
    out = []
    for num, job in enumerate(jobs):
        probe = OmegaConf.create({"hydra": {k: h[k] for k in ("sweep", "job") if k in h}})
        with open_dict(probe):
            probe.hydra.job.num = num
            probe.hydra.job.id = str(num)
            probe.hydra.job.override_dirname = override_dirname(job, conf)
        try:
            sub = str(OmegaConf.select(probe, "hydra.sweep.subdir", throw_on_resolution_failure=True))
        except Exception as e:  # noqa: BLE001 — the pattern names a key this probe lacks
            raise ConfigError(f"hydra.sweep.subdir: cannot be resolved for sweep job {num} "
                              f"({str(e).splitlines()[0][:80]})") from None
        out.append(os.path.normpath(sub))
    return out


def collisions(dirs: Sequence[str]) -> tuple[str, list[int]] | None:
    """The first directory that several jobs map to, and their numbers; None if distinct."""
    seen: dict[str, list[int]] = {}
    for num, d in enumerate(dirs):
        seen.setdefault(d, []).append(num)
    for d, nums in seen.items():
        if len(nums) > 1:
            return d, nums
    return None


def nums_text(nums: Sequence[int]) -> str:
    """`0, 1, 2` (or `0, 1, … 9` for many)."""
    shown = ", ".join(map(str, nums[:3]))
    return shown + (f", … {nums[-1]}" if len(nums) > 3 else "")


def check_sweep_dirs(sweep: Path, dirs: Sequence[Path]) -> None:
    """UnverifiedRun unless the sweep's jobs map to distinct directories and each job
    directory holds the job its multirun.yaml put there (by .hydra/hydra.yaml)."""
    from omegaconf import OmegaConf

    sweep = Path(sweep)
    try:
        multirun = _yaml(sweep / "multirun.yaml")
        jobs = sweep_jobs(multirun)
    except Exception as e:  # noqa: BLE001 — a multirun.yaml apf cannot read is one line
        raise UnverifiedRun(sweep, f"multirun.yaml cannot be read ({type(e).__name__})") from None
    if not jobs:
        return
    cfg = OmegaConf.create(multirun)
    pattern = str(OmegaConf.to_container(cfg.hydra.sweep, resolve=False).get("subdir"))
    try:
        where = subdirs(cfg, jobs)
    except ConfigError:
        return  # a pattern of keys only the jobs' configs have: the job check below
    clash = collisions(where)
    if clash:
        d, nums = clash
        raise UnverifiedRun(sweep, f"its jobs {nums_text(nums)} all wrote into {d}/ "
                            f"(hydra.sweep.subdir={pattern}): each overwrote the one before; "
                            "rerun the sweep with distinct subdirs (the default ${hydra.job.num})")
    by_dir = {d: num for num, d in enumerate(where)}
    for p in dirs:
        rel = os.path.normpath(os.path.relpath(p, sweep))
        try:
            h = _yaml(p / ".hydra" / "hydra.yaml")["hydra"]
            num, task = int(h["job"]["num"]), [str(x) for x in h["overrides"]["task"]]
        except Exception:  # noqa: BLE001 — no record of its job: the summary alone decides
            continue
        if rel not in by_dir:
            raise UnverifiedRun(p, f"is no job directory of the sweep {sweep} (its multirun.yaml "
                                f"puts {len(jobs)} job(s) elsewhere)")
        if num != by_dir[rel] or num >= len(jobs) or sorted(task) != sorted(jobs[num]):
            raise UnverifiedRun(p, f"holds sweep job {num} ({' '.join(task)[:60]}), but its "
                                f"multirun.yaml puts job {by_dir[rel]} "
                                f"({' '.join(jobs[by_dir[rel]])[:60]}) there")
