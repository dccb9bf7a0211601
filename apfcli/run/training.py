"""One run, config -> world -> trainer -> metrics, usable from Python without Hydra.

    from apfcli import train
    run = train(level="3b", tau=5, q=40, setup="2", seeds=4)
    run.metrics["r_avg"]["mean"]

This is where a config becomes plain data: the world's tables (`world_from_config`), one
AgentSpec per seed and the batch's Shared settings. Nothing below this module reads a
config; the run directory, the command line and the launchers build on it.
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from ..agent.escape import EscapeSpec
from ..learn import AgentResult, AgentSpec, Shared, train_agents
from ..learn.spec import PARAMS
from ..measure import metrics as mt
from ..world import World, build_world, optimal, parse_map
from .config import ConfigError, from_dict, map_rows, to_plain, validate


@dataclass
class Run:
    """A trained config: its world, one AgentResult and the metrics per seed."""

    config: dict[str, Any]  # the resolved config
    world: World
    results: list[AgentResult]  # one per seed
    metrics: dict[str, dict[str, Any]]
    seeds: list[int]
    train_time_s: float
    wall_time_s: float

    @property
    def moves_total(self) -> int:
        return sum(r.moves for r in self.results)

    def to_pandas(self):
        """Every seed's per-episode series as one pandas DataFrame: one row per seed and
        episode (columns `seed`, `episode`, then the series, as episodes.npz names them);
        needs pandas (`pip install 'apf[tidy]'`)."""
        import pandas as pd

        frames = [r.to_pandas().reset_index().assign(seed=sd)
                  for sd, r in zip(self.seeds, self.results)]
        frame = pd.concat(frames, ignore_index=True)
        return frame[["seed", "episode", *[c for c in frame.columns
                                            if c not in ("seed", "episode")]]]


def world_settings(cfg) -> dict[str, Any]:
    """build_world's settings from a config: field, reward table, goal condition (not the map)."""
    p = cfg.potential
    return dict(vmax=int(cfg.vmax),
                potential_table={int(k): float(v) for k, v in p.table.items()},
                merge=float(p.merge),
                goal_attraction={int(k): float(v) for k, v in p.goal_attraction.items()},
                reward={k: v for k, v in dict(cfg.reward).items() if k != "name"},
                goal_condition=str(cfg.goal.condition))


def world_from_config(cfg) -> World:
    """The world of a validated config: its map, field, reward table and goal condition."""
    return build_world(parse_map(*map_rows(cfg)), **world_settings(cfg))


# the config keys world_from_config reads: configs equal in these have the same world
WORLD_KEYS = ("setup", "potential", "reward", "goal", "vmax")


def world_key(plain: dict) -> str:
    """A plain config's world as text: equal keys, equal worlds (a shared pool builds each
    world once, from the first config sent with its key)."""
    return json.dumps({k: plain.get(k) for k in WORLD_KEYS}, sort_keys=True, default=repr)


def seeds_of(cfg) -> list[int]:
    """The seeds of a config: seed, seed+1, ..., seed+seeds-1."""
    return [int(cfg.seed) + i for i in range(int(cfg.seeds))]


def agent_specs(cfg) -> list[AgentSpec]:
    """One AgentSpec per seed of a validated config; level settings (level.pnet_boost,
    level.cutoff, ...) are the AgentSpec fields the `level` group sets."""
    eps = {k: v for k, v in to_plain(cfg.epsilon).items() if k != "name"}
    level = cfg.level
    params = {k: float(level[k] if k in level else cfg[k]) for k in PARAMS}
    return [AgentSpec(seed=sd, level=str(level.name), episodes=int(cfg.episodes), epsilon=eps,
                      q_init=str(cfg.get("q_init", "uniform")), **params)
            for sd in seeds_of(cfg)]


def shared_of(cfg) -> Shared:
    """The settings every agent of a config's batch shares (besides the world)."""
    p = cfg.potential
    region = tuple(cfg.start.region) if cfg.start.region is not None else None
    return Shared(max_steps=int(cfg.max_steps), eval_every=int(cfg.eval_every),
                  prior=str(p.prior), outside=str(p.outside),
                  table={int(k): float(v) for k, v in p.table.items()}, merge=float(p.merge),
                  goal_attraction={int(k): float(v) for k, v in p.goal_attraction.items()},
                  random_episodes=int(cfg.start.random_episodes), region=region,
                  escape=escape_of(cfg))


def escape_of(cfg) -> EscapeSpec | None:
    """The escape group as the trainer's EscapeSpec; None for escape=none (docs/model.md §6.12)."""
    x = cfg.get("escape")
    if x is None or str(x.name) == "none":
        return None
    return EscapeSpec(fill=float(x.fill), neighbours=str(x.neighbours), test=str(x.test),
                      persist=bool(x.persist), drain=float(x.drain), calm=float(x.calm))


def prepare(cfg: DictConfig) -> World:
    """Validate the whole config and build its world; raises ConfigError on bad input."""
    validate(cfg)
    return world_from_config(cfg)


def train_config(cfg: DictConfig | dict | None = None, *,
                 progress: Callable[[int, int], None] | None = None,
                 should_stop: Callable[[], bool] | None = None, world: World | None = None,
                 on_stage: Callable[[str], None] | None = None, **overrides: Any) -> Run:
    """Train every seed of a config (a DictConfig, or overrides of the shipped defaults).

    `progress` is a callback (episodes_done, episodes_total); `progress=True/False` is
    read as the config key of that name (the bar of the command line) instead. `world`:
    the config's world when the caller has built it already (prepare). on_stage(name)
    is told each phase: value iteration, training, metrics.
    """
    t0 = time.perf_counter()
    if isinstance(progress, bool):
        overrides["progress"], progress = progress, None
    _check_arguments(cfg, progress=progress, should_stop=should_stop, world=world,
                     on_stage=on_stage)
    if cfg is None or isinstance(cfg, dict):
        cfg = from_dict({**(cfg or {}), **overrides})
    elif overrides:
        raise ConfigError("pass either a config or keyword overrides, not both")
    stage = on_stage or (lambda name: None)
    world = world if world is not None else prepare(cfg)
    specs = agent_specs(cfg)
    stage("value iteration")  # Q* (cached per world and gamma), the trainer's yardstick
    for gamma in sorted({a.gamma for a in specs}):
        optimal.q_star_of(world, gamma)
    stage("training")
    results = train_agents(world, specs, shared_of(cfg), progress=progress,
                          should_stop=should_stop)
    stage("metrics")
    return run_of(cfg, world, results, t0)


def _check_arguments(cfg: Any, **given: Any) -> None:
    """train's own arguments: a config or overrides, callbacks, a World (docs/model.md §9:
    bad input is ConfigError, before anything runs)."""
    if cfg is not None and not isinstance(cfg, (dict, DictConfig)):
        raise ConfigError(f"cfg: must be a dict of overrides or a config from "
                          f"apfcli.from_dict, got {type(cfg).__name__}")
    for name, value in given.items():
        if name == "world":
            if value is not None and not isinstance(value, World):
                raise ConfigError(f"world: must be the config's World (apfcli.run.training.prepare), "
                                  f"got {type(value).__name__}")
        elif value is not None and not callable(value):
            raise ConfigError(f"{name}: must be a function"
                              f"{' or true/false' if name == 'progress' else ''}, got "
                              f"{type(value).__name__}")


def run_of(cfg, world: World, results: list[AgentResult], t0: float) -> Run:
    """The Run of a config from its seeds' results, started at perf_counter() t0."""
    train_time = results[0].train_time_s if results else 0.0
    m = mt.run_metrics(world, results, int(cfg.start.random_episodes))
    return Run(to_plain(cfg), world, results, m, seeds_of(cfg), train_time,
               time.perf_counter() - t0)


__all__ = ["Run", "train_config", "prepare", "world_from_config", "agent_specs", "shared_of",
           "run_of"]
