"""Running a study: per map one trainer batch of every config × seed, then every claim.

Throughput (docs/robustness.md): the lock-step trainer's cost per move is mostly a fixed
number of numpy calls over the batch, so all agents of a map (every config the claims need ×
every seed, 164 on the setup-1 family) share one World and train in a few large lock-step
batches, one per level, while a level with few agents (setup 2: 12) trains them in chunks on
the per-agent path; maps go to
worker processes (forked, one per CPU by default), each map's result is written as
DIR/maps/<i>.json the moment it is done, so `resume=true` continues an interrupted study.
Any batching gives the same bits (docs/model.md §10), so none of this changes a result.
"""
from __future__ import annotations

import concurrent.futures as cf
import copy
import json
import multiprocessing
import os
import signal
import time
from pathlib import Path
from typing import Any, Callable, Optional

from omegaconf import OmegaConf

from ..atomic import atomic_write_json, finite
from ..agent.levels import LEVELS
from ..learn import train as train_batch
from ..learn.fastpath import FAST_MAX
from ..measure import metrics as mt
from ..run import Run, world_from_config
from ..world.families import FamilyMap
from .adapter import MemoryContext, job_of, judge
from .plan import Plan
from .store import sealed

MAPS = "maps"  # DIR/maps/<index>.json
# A level's agents on a map up to this many train in chunks of FAST_MAX on the per-agent
# path, more as one lock-step batch. Measured (CPU s, loaded 2-CPU machine, same bits): the
# 12 agents of the setup-2 family (500 episodes) 3.03 lock-step vs 1.00 in chunks; the 164 of
# the setup-1 family (300 episodes) 9.98 lock-step vs 29.2 in chunks; (500 episodes) 18.9
# and 16.7 in one lock-step batch vs 12.6 and 13.9 cut by level (36, 4, 120, 4 agents).
CHUNK_MAX = 32
STUDY = "study.json"


def study_map(plan: Plan, index: int) -> dict[str, Any]:
    """Train every config of the plan on map `index` and judge every claim there."""
    m: FamilyMap = plan.maps[index]
    t0 = time.perf_counter()
    runs, train_s = train_map(plan, index)
    verdicts = judge_map(plan, index, runs)
    return finite({"index": index, "seed": m.seed, "map": list(m.rows), "values": m.values,
                   "marks": m.marks, "verdicts": verdicts, "agents": plan.agents,
                   "train_s": train_s, "wall_s": time.perf_counter() - t0, "complete": True})


def train_map(plan: Plan, index: int) -> tuple[dict[int, Run], float]:
    """Every config of the plan trained on map `index` (per world group, in `batches`), and
    the trainer's time."""
    rows = plan.maps[index].rows
    runs: dict[int, Run] = {}
    train_s = 0.0
    for idxs in plan.groups:
        world = world_from_config(OmegaConf.create(_with_map(plan.configs[idxs[0]].plain, rows)))
        specs = [s for i in idxs for s in plan.configs[i].specs]
        shared = plan.configs[idxs[0]].shared
        results: list = [None] * len(specs)
        for idx in batches(specs):
            got = train_batch(world, [specs[i] for i in idx], shared)
            train_s += got[0].train_time_s
            for i, r in zip(idx, got):
                results[i] = r
        at = 0
        for i in idxs:
            cfg = _with_map(plan.configs[i].plain, rows)
            res = results[at:at + len(plan.configs[i].specs)]
            at += len(res)
            seeds = [int(cfg["seed"]) + k for k in range(int(cfg["seeds"]))]
            runs[i] = Run(cfg, world, res, mt.run_metrics(world, res), seeds,
                          res[0].train_time_s, 0.0)
    return runs, train_s


def judge_map(plan: Plan, index: int, runs: dict[int, Run]) -> dict[str, dict]:
    """Every claim of the plan on map `index`, by its registered rule over the runs as Jobs."""
    jobs: dict[str, list] = {}
    for pj in plan.jobs:
        jobs.setdefault(pj.preset, []).append(
            job_of(runs[pj.config], f"map{index}/{pj.preset}/{pj.num}", str(pj.num), pj.overrides))
    ctx = MemoryContext(jobs, plan.thesis)
    return {c["id"]: judge(ctx, c, plan.maps[index].marks) for c in plan.claims}


def batches(specs: list) -> list[list[int]]:
    """How a map's agents are cut into trainer batches, as indices into `specs`: one batch
    per level (a lock-step move runs each level's choice over its agents, so mixing levels
    adds their calls to every move), and a level's agents up to CHUNK_MAX in chunks of
    FAST_MAX on the per-agent path. Any cut gives the same bits (docs/model.md §10)."""
    by: dict[str, list[int]] = {}
    for i, s in enumerate(specs):
        by.setdefault(s.level, []).append(i)
    out = []
    for name, idx in by.items():
        small = len(idx) <= CHUNK_MAX and LEVELS[name].twin is not None and not LEVELS[name].shaped
        out += [idx[i:i + FAST_MAX] for i in range(0, len(idx), FAST_MAX)] if small else [idx]
    return out


def _with_map(plain: dict, rows) -> dict:
    cfg = copy.deepcopy(plain)
    cfg["setup"]["map"] = list(rows)
    cfg["setup"]["path"] = None
    return cfg


def done_maps(out: Path) -> dict[int, dict]:
    """The complete map results under DIR/maps/."""
    found = {}
    for p in sorted((out / MAPS).glob("*.json")):
        try:
            r = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if r.get("complete") is True and isinstance(r.get("index"), int):
            found[r["index"]] = r
    return found


_FORK: dict[str, Any] = {}  # the plan, inherited by forked workers


def _work(index: int) -> dict[str, Any]:
    return study_map(_FORK["plan"], index)


def _quiet() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the pool


def run_maps(plan: Plan, out: Path, todo: list[int], workers: int,
             on_done: Callable[[dict], None] = lambda r: None) -> None:
    """Study the maps `todo`, `workers` at a time; each result goes to DIR/maps/<i>.json
    as soon as it is done, then to on_done."""
    def keep(r: dict) -> None:
        atomic_write_json(out / MAPS / f"{r['index']:04d}.json", sealed(r))  # store.read_map checks it
        on_done(r)

    workers = max(1, min(workers, len(todo)))
    if workers == 1 or "fork" not in multiprocessing.get_all_start_methods():
        for i in todo:
            keep(study_map(plan, i))
        return
    _FORK["plan"] = plan
    pool = cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                  initializer=_quiet)
    ok = False
    try:
        futures = [pool.submit(_work, i) for i in todo]
        for f in cf.as_completed(futures):
            keep(f.result())
        ok = True
    finally:
        if not ok:  # interrupted or failed: stop the workers now, keep what is written
            for p in list(getattr(pool, "_processes", {}).values()):
                p.terminate()
        pool.shutdown(wait=ok, cancel_futures=True)
        _FORK.clear()


def workers_of(n: int) -> int:
    """`workers=0`: one per CPU."""
    return n if n > 0 else (os.cpu_count() or 1)


def shard_of(n_maps: int, shard: Optional[int], shards: int) -> list[int]:
    """The map indices of one shard (every `shards`-th map), or all."""
    if shard is None:
        return list(range(n_maps))
    return [i for i in range(n_maps) if i % shards == shard]
