"""Running a study: every agent of every map in one training pool, then each map's claims.

Throughput (docs/robustness.md): every config the claims need × every seed × every map of
the study (164 agents a map on the setup-1 family) is one agent of one training pool
(apfcli/run/feed.py, apfcli/learn/pool.py; each map its own World); with workers = N the
queue is dealt over N forked pool processes. The maps enter the pool in blocks of about
three pool widths of agents, in map order (longest first within a block, so the tail stays
short): the moment a map's last agent is done, its claims are judged and its result
written as DIR/maps/<i>.json, while the pool trains on, so maps are written block by block
from early on, an interrupted study keeps every finished map and `resume=true` continues
it. A result
does not depend on the pool it trained in (docs/model.md §10), so none of this changes a
verdict.
"""
from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from ..atomic import atomic_write_json, finite
from ..learn.pool import PoolAgent, pool_width
from ..measure import metrics as mt
from ..report.thesis.context import ThesisContext
from ..run.feed import Feed, RemoteFeed, auto_workers, memory_budget, remote_address
from ..run.training import Run, world_from_config, world_key
from ..world.families import FamilyMap
from .adapter import job_of, judge
from .plan import Plan
from .store import sealed

MAPS = "maps"  # DIR/maps/<index>.json
STUDY = "study.json"


def map_agents(plan: Plan, index: int) -> list[PoolAgent]:
    """Every agent of map `index`: per world group one World, keys (map, config, seed)."""
    rows = plan.maps[index].rows
    out = []
    for idxs in plan.groups:
        world = world_from_config(OmegaConf.create(_with_map(plan.configs[idxs[0]].plain, rows)))
        for i in idxs:
            c = plan.configs[i]
            out += [PoolAgent((index, i, k), world, spec, c.shared) for k, spec in enumerate(c.specs)]
    return out


def runs_of(plan: Plan, index: int, agents: dict, results: dict) -> dict[int, Run]:
    """Map `index`'s configs as Runs, from their agents' results."""
    rows = plan.maps[index].rows
    runs: dict[int, Run] = {}
    for i, c in enumerate(plan.configs):
        keys = [(index, i, k) for k in range(len(c.specs))]
        res = [results[k] for k in keys]
        world = agents[keys[0]].world
        cfg = _with_map(c.plain, rows)
        seeds = [int(cfg["seed"]) + k for k in range(int(cfg["seeds"]))]
        m = mt.run_metrics(world, res, c.shared.random_episodes)
        runs[i] = Run(cfg, world, res, m, seeds, res[0].train_time_s, 0.0)
    return runs


def map_result(plan: Plan, index: int, runs: dict[int, Run], train_s: float,
               wall_s: float) -> dict[str, Any]:
    """Map `index`'s record: its text, marks, and every claim judged on its runs."""
    m: FamilyMap = plan.maps[index]
    verdicts = judge_map(plan, index, runs)
    return finite({"index": index, "seed": m.seed, "map": list(m.rows), "values": m.values,
                   "marks": m.marks, "verdicts": verdicts, "agents": plan.agents,
                   "train_s": train_s, "wall_s": wall_s, "complete": True})


def train_map(plan: Plan, index: int) -> tuple[dict[int, Run], float]:
    """Every config of the plan trained on map `index` (one pool, here), and the trainer's
    time."""
    agents = {a.key: a for a in map_agents(plan, index)}
    got: dict = {}
    Feed(agents.values(), {index: list(agents)}).run(lambda u, r: got.update(r))
    return runs_of(plan, index, agents, got), max(r.train_time_s for r in got.values())


def judge_map(plan: Plan, index: int, runs: dict[int, Run]) -> dict[str, dict]:
    """Every claim of the plan on map `index`, by its registered rule over the runs as Jobs."""
    jobs: dict[str, list] = {}
    for pj in plan.jobs:
        jobs.setdefault(pj.preset, []).append(
            job_of(runs[pj.config], f"map{index}/{pj.preset}/{pj.num}", str(pj.num), pj.overrides))
    ctx = ThesisContext.from_jobs(jobs, plan.thesis)
    return {c["id"]: judge(ctx, c, plan.maps[index].marks) for c in plan.claims}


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


def run_maps(plan: Plan, out: Path, todo: list[int], workers: int,
             on_done: Callable[[dict], None] = lambda r: None,
             progress: Callable[[float, float], None] | None = None,
             width: int | None = None) -> str | None:
    """Study the maps `todo` in one pool (`workers` pool processes, `width` slots at most);
    each map's result goes to DIR/maps/<i>.json the moment its last agent is done, then to
    on_done. The maps train in blocks in their order (feed.in_blocks), so that they are
    written progressively and an interrupt keeps all but the last block's few. progress:
    (agent-moves done, expected) of the whole pool, now and then. Returns the pool's end
    line (agent-moves, seconds, ns per agent-move: feed.rate_line); None if a reproduction's
    pool trained the maps (it prints its own)."""
    def keep(r: dict) -> None:
        atomic_write_json(out / MAPS / f"{r['index']:04d}.json", sealed(r))  # store.read_map checks it
        on_done(r)

    agents = {a.key: a for i in todo for a in map_agents(plan, i)}
    units = {i: [k for k in agents if k[0] == i] for i in todo}
    last = [time.perf_counter()]

    def trained(index: int, results: dict) -> None:
        runs = runs_of(plan, index, agents, results)
        for k in units[index]:  # the pool let go of them; so does this map
            agents.pop(k, None)
        now = time.perf_counter()
        keep(map_result(plan, index, runs, max(r.train_time_s for r in results.values()),
                        now - last[0]))
        last[0] = now

    remote = remote_address()
    if remote is not None:  # a reproduction's pool: every study and sweep of it in one
        _run_remote(remote, plan, out, agents, units, trained, progress)
        return None
    n = max(1, min(workers, len(agents)))
    if agents:
        fits = pool_width(list(agents.values()), memory_budget([c.plain for c in plan.configs], n))
        width = min(width or fits, fits)
    feed = Feed(agents.values(), units, blocks=True)
    feed.run(trained, workers=n, width=width, progress=progress)
    return feed.rate() if feed.moves_trained else None


def _run_remote(remote, plan: Plan, out: Path, agents: dict, units: dict,
                trained: Callable[[int, dict], None], progress) -> None:
    """run_maps' agents trained by the pool of another process (apfcli/run/feed.py: serve, as
    a reproduction's): each agent's key there names what it is — its world's config, its
    Shared settings and spec — so equal agents of several clients train once and agents of
    other studies (whose map indices are the same numbers) never pass for these."""
    keys: dict = {}
    descs: dict = {}
    configs: dict = {}
    for index in units:
        rows = plan.maps[index].rows
        for idxs in plan.groups:
            plain = _with_map(plan.configs[idxs[0]].plain, rows)
            wk = world_key(plain)
            configs[wk] = plain
            for i in idxs:
                for k in range(len(plan.configs[i].specs)):
                    a = agents[(index, i, k)]
                    rk = (wk, repr(a.shared), repr(a.spec))
                    keys[a.key] = rk
                    descs[rk] = (rk, wk, a.spec, a.shared)
    feed = RemoteFeed(remote, list(descs.values()), {
        i: list(dict.fromkeys(keys[k] for k in ks)) for i, ks in units.items()}, configs,
        name=str(out))
    try:
        feed.start()
        feed.wait(lambda i, got: trained(i, {k: got[keys[k]] for k in units[i]}), progress)
    finally:
        feed.stop()


def workers_of(n: int, agents: int) -> int:
    """`workers=0`: one per CPU, at most one per feed.PROCESS_MIN_AGENTS of the `agents` to
    train (feed.auto_workers); a number as given."""
    return n if n > 0 else auto_workers(agents)


def shard_of(n_maps: int, shard: int | None, shards: int) -> list[int]:
    """The map indices of one shard (every `shards`-th map), or all."""
    if shard is None:
        return list(range(n_maps))
    return [i for i in range(n_maps) if i % shards == shard]
