"""Worlds for the Gymnasium envs, built once per map and config (docs/model.md §2.6).

A World tabulates every transition of a map; building one takes a few hundred ms, and
composing apf's Hydra config for it as much again. Envs of the same map and config share
one `EnvWorld` (the World, the agent's belief settings, and the per-γ tables the envs
index), so every `gym.make` after the first costs only the env object. Hydra is composed
only when `overrides` are given; a shipped setup, a map file or map rows with the default
config are built from the shipped config read without Hydra (apfcli.run.config.shipped_config;
the test suite checks that it equals the composed one).

Cached arrays are shared by every env of that world: they are made read-only.
"""
from __future__ import annotations

import functools
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..run.config import shipped_config
from ..run.training import shared_of, world_settings
from ..world import World, build_world, load_map_file, parse_map

GOAL_CONDITIONS = ("no_overshoot", "stop")
MAX_WORLDS = 16  # worlds kept (a setup-3 world with its tables is a few MB)


@dataclass
class EnvWorld:
    """A World with what its envs need besides it: the agent's belief settings (the
    potential group, docs/model.md §4.2) and tables by γ, built on first use."""

    world: World
    belief: dict  # Belief(...) keyword arguments: table, merge, goal_attraction, prior, outside
    _by_gamma: dict = field(default_factory=dict)

    def tables(self, gamma: float) -> GammaTables:
        """The reward and discount tables of γ (docs/model.md §3, §5.2), cached."""
        t = self._by_gamma.get(gamma)
        if t is None:
            t = self._by_gamma[gamma] = GammaTables.of(self.world, gamma)
        return t


@dataclass(frozen=True)
class GammaTables:
    """Per (s, a) for one γ, as arrays (the vector env) and as Python lists (the single env:
    a list index is several times faster than a numpy scalar read)."""

    reward: np.ndarray  # (S*A,) World.reward(γ)
    discount: np.ndarray  # (S*A,) γ^max(n,1)
    lists: tuple  # (next, reward, discount, goal, collision, speed, overshoot, n) as lists

    @classmethod
    def of(cls, w: World, gamma: float) -> GammaTables:
        reward, discount = _frozen(w.reward(gamma)), _frozen(w.discount(gamma))
        lists = (w.next_state.tolist(), reward.tolist(), discount.tolist(), w.goal.tolist(),
                 w.collision.tolist(), w.speed.tolist(), w.overshoot.tolist(),
                 w.n_steps.tolist())
        return cls(reward, discount, lists)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _freeze_world(w: World) -> World:
    for v in vars(w).values():
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
    return w


@functools.cache
def named_setups() -> frozenset[str]:
    """The setup names shipped in conf/setup/ (but `file`, which needs a path)."""
    from importlib import resources

    d = resources.files("apfcli.conf") / "setup"
    return frozenset(p.name[:-5] for p in d.iterdir() if p.name.endswith(".yaml")) - {"file"}


@functools.cache
def _setup_rows(name: str) -> tuple[str, ...] | None:
    """The map rows of a shipped setup, or None if its YAML has no `map:` (then only a
    Hydra compose knows the map)."""
    from importlib import resources

    from omegaconf import OmegaConf

    node = OmegaConf.create((resources.files("apfcli.conf") / "setup" / f"{name}.yaml").read_text())
    rows = node.get("map")
    return tuple(str(r) for r in rows) if rows else None


_CACHE: OrderedDict[tuple, EnvWorld] = OrderedDict()


def env_world(setup: str | Sequence[str] = "1", *, goal_condition: str = "no_overshoot",
              overrides: dict[str, Any] | None = None) -> EnvWorld:
    """The (cached) EnvWorld of a setup name, a map file path or a list of map rows, with
    the shipped config and `overrides` of it (e.g. {"potential": "doubling"})."""
    if goal_condition not in GOAL_CONDITIONS:
        raise ValueError(f"goal_condition must be one of {list(GOAL_CONDITIONS)}, "
                         f"got {goal_condition!r}")
    if overrides is not None and not isinstance(overrides, dict):
        raise ValueError(f"overrides must be a dict of config keys, got {type(overrides).__name__}")
    ov = tuple(sorted((str(k), repr(v)) for k, v in (overrides or {}).items()))
    rows, source = _rows_of(setup)
    key = (rows if rows is not None else source, goal_condition, ov)
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    if ov or rows is None:
        ew = _composed(setup, goal_condition, overrides or {})
    else:
        ew = of_world(build_world(parse_map(list(rows), source), **{
            **world_settings(shipped_config()), "goal_condition": goal_condition}))
    _freeze_world(ew.world)
    _CACHE[key] = ew
    while len(_CACHE) > MAX_WORLDS:
        _CACHE.popitem(last=False)
    return ew


def of_world(world: World) -> EnvWorld:
    """An EnvWorld for a World built elsewhere, with the default belief settings."""
    d = shared_of(shipped_config())
    return EnvWorld(world, dict(table=d.table, merge=d.merge, goal_attraction=d.goal_attraction,
                                prior=d.prior, outside=d.outside))


def _rows_of(setup) -> tuple[tuple[str, ...] | None, str]:
    """(map rows or None, where they come from) of a setup argument."""
    if isinstance(setup, (list, tuple)):
        return tuple(str(r) for r in setup), "setup"
    name = str(setup)
    if name in named_setups():
        return _setup_rows(name), f"setup {name}"
    if not isinstance(setup, (str, Path)):
        raise ValueError(f"setup must be a setup name {sorted(named_setups())}, a map file "
                         f"path or a list of map rows, got {setup!r}")
    path = Path(setup).expanduser()
    if not path.exists():
        raise ConfigError(f"setup: {name!r} is neither a shipped setup "
                          f"({', '.join(sorted(named_setups()))}) nor a map file")
    return tuple(load_map_file(path)), str(path)


def _composed(setup, goal_condition: str, overrides: dict) -> EnvWorld:
    """The EnvWorld of apf's composed config (docs/model.md §9: the config's own checks)."""
    from omegaconf import OmegaConf

    from ..run.config import from_dict, own_hydra, validate
    from ..run.training import shared_of, world_from_config

    ov: dict[str, Any] = {"goal.condition": goal_condition, **overrides}
    rows = None
    if isinstance(setup, (list, tuple)):
        rows = [str(r) for r in setup]
        ov.setdefault("setup", "1")
    elif str(setup) in named_setups():
        ov.setdefault("setup", str(setup))
    else:
        ov.setdefault("setup", "file")
        ov.setdefault("setup.path", str(Path(setup).expanduser()))
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        with own_hydra():
            cfg = from_dict(ov)
    except (HydraException, OmegaConfBaseException) as e:  # one line, naming the override
        raise ConfigError(f"overrides: {str(e).strip().splitlines()[0]}") from None
    if rows is not None:
        OmegaConf.update(cfg, "setup.name", "custom")
        OmegaConf.update(cfg, "setup.map", rows)
        validate(cfg)  # again, now with the map
    sh = shared_of(cfg)
    return EnvWorld(world_from_config(cfg),
                    dict(table=sh.table, merge=sh.merge, goal_attraction=sh.goal_attraction,
                         prior=sh.prior, outside=sh.outside))


def clear() -> None:
    """Forget every cached world (tests; a map file edited under the same contents key is
    read again anyway, since the key is its rows)."""
    _CACHE.clear()


__all__ = ["EnvWorld", "GammaTables", "env_world", "of_world", "named_setups", "clear", "ConfigError",
           "GOAL_CONDITIONS"]
