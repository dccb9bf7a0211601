"""One run, config -> world -> trainer -> metrics, usable from Python without Hydra.

    from apfcli import train
    run = train(level="3b", tau=5, q=40, setup="2", seeds=4)
    run.metrics["r_avg"]["mean"]
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional

from omegaconf import DictConfig, OmegaConf

from . import metrics as mt
from .config import ConfigError, from_dict, to_plain, validate
from .trainer import AgentResult, AgentSpec, Shared, train as train_batch
from .world import World, world_from_config


@dataclass
class Run:
    config: dict[str, Any]  # the resolved config
    world: World
    results: list[AgentResult]  # one per seed
    metrics: dict[str, dict[str, Any]]
    seeds: list[int]
    train_time_s: float
    wall_time_s: float

    @property
    def moves_total(self) -> int:
        from .trainer import F

        return int(sum(r.records[:, F["moves"]].sum() for r in self.results))


def seeds_of(cfg) -> list[int]:
    return [int(cfg.seed) + i for i in range(int(cfg.seeds))]


def agent_specs(cfg) -> list[AgentSpec]:
    """One AgentSpec per seed of a validated config."""
    eps = {k: v for k, v in to_plain(cfg.epsilon).items() if k != "name"}
    return [AgentSpec(seed=sd, level=str(cfg.level.name), kappa=float(cfg.kappa), q=float(cfg.q),
                      tau=float(cfg.tau), alpha=float(cfg.alpha), gamma=float(cfg.gamma),
                      episodes=int(cfg.episodes), epsilon=eps,
                      pnet_boost=float(cfg.level.pnet_boost), cutoff=float(cfg.level.cutoff),
                      q_init=str(cfg.get("q_init", "uniform")))
            for sd in seeds_of(cfg)]


def shared_of(cfg) -> Shared:
    p = cfg.potential
    region = tuple(cfg.start.region) if cfg.start.region is not None else None
    return Shared(max_steps=int(cfg.max_steps), eval_every=int(cfg.eval_every),
                  prior=str(p.prior), outside=str(p.outside),
                  table={int(k): float(v) for k, v in p.table.items()}, merge=float(p.merge),
                  goal_attraction={int(k): float(v) for k, v in p.goal_attraction.items()},
                  random_episodes=int(cfg.start.random_episodes), region=region)


# --- Runs computed ahead of time (hydra_plugins/apf_batched_launcher, issue #3) ------------
# A launcher that trains many jobs in one batch registers each job's Run with precompute();
# the job's own prepare(cfg) then returns that Run's world and train(cfg) pops the Run
# instead of training again, so the task function only writes outputs. Empty otherwise.
# The launcher trains with the calls train() makes (world_from_config, agent_specs,
# shared_of, trainer.train, run_of): keep the two in step.
_PRECOMPUTED: dict[str, list[Run]] = {}


def config_key(cfg: DictConfig | dict) -> str:
    """Canonical hash of a resolved config without `hydra` and `progress` (display only)."""
    d = dict(to_plain(cfg) if isinstance(cfg, DictConfig) else cfg)
    d.pop("hydra", None)
    d.pop("progress", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=repr).encode()).hexdigest()


def precompute(cfg: DictConfig | dict, run: Run) -> None:
    """Register `run` as the result of the next train(cfg) (one use per call)."""
    _PRECOMPUTED.setdefault(config_key(cfg), []).append(run)


def _precomputed(cfg, pop: bool) -> Optional[Run]:
    if not _PRECOMPUTED:
        return None
    key = config_key(cfg)
    runs = _PRECOMPUTED.get(key)
    if not runs:
        return None
    run = runs.pop(0) if pop else runs[0]
    if not runs:
        del _PRECOMPUTED[key]
    return run


def prepare(cfg: DictConfig) -> World:
    """Validate the whole config and build its world; raises ConfigError on bad input."""
    validate(cfg)
    pre = _precomputed(cfg, pop=False)
    return pre.world if pre is not None else world_from_config(cfg)


def train(cfg: Optional[DictConfig | dict] = None, *,
          progress: Optional[Callable[[int, int], None]] = None,
          should_stop: Optional[Callable[[], bool]] = None, world: Optional[World] = None,
          **overrides: Any) -> Run:
    """Train every seed of a config (a DictConfig, or overrides of the shipped defaults).

    `progress` is a callback (episodes_done, episodes_total); `progress=True/False` is
    read as the config key of that name (the bar of the command line) instead.
    """
    t0 = time.perf_counter()
    if isinstance(progress, bool):
        overrides["progress"], progress = progress, None
    if cfg is None or isinstance(cfg, dict):
        cfg = from_dict({**(cfg or {}), **overrides})
    elif overrides:
        raise ConfigError("pass either a config or keyword overrides, not both")
    pre = _precomputed(cfg, pop=True)
    if pre is not None:
        return pre
    world = world if world is not None else prepare(cfg)
    results = train_batch(world, agent_specs(cfg), shared_of(cfg), progress=progress,
                          should_stop=should_stop)
    return run_of(cfg, world, results, t0)


def run_of(cfg, world: World, results: list[AgentResult], t0: float) -> Run:
    """The Run of a config from its seeds' results, started at perf_counter() t0."""
    train_time = results[0].train_time_s if results else 0.0
    m = mt.run_metrics(world, results)
    return Run(to_plain(cfg), world, results, m, seeds_of(cfg), train_time,
               time.perf_counter() - t0)


__all__ = ["Run", "train", "prepare", "agent_specs", "shared_of", "run_of", "precompute",
           "config_key", "OmegaConf"]
