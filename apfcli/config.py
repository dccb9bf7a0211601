"""Structured configs (Hydra ConfigStore schemas) and the one validation step.

The dataclasses give Hydra type checking of every key; `validate` checks ranges and
everything a type cannot express (SPEC §9). Both work without Hydra: `from_dict` builds
a validated config from a plain dict, so the library is usable from Python directly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

from omegaconf import MISSING, DictConfig, OmegaConf


class ConfigError(ValueError):
    """Bad input: a message naming the key or file and what is wrong (SPEC §9)."""


@dataclass
class SetupConf:
    name: str = MISSING
    map: list[str] = field(default_factory=list)
    path: Optional[str] = None  # a map file (setup=file); read instead of `map`


@dataclass
class LevelConf:
    name: str = MISSING
    pnet_boost: float = 0.0  # SPEC §6: softmax levels add pnet_boost*|P_act| to the potential action
    cutoff: float = -10.0  # shield: cells with P <= cutoff are unsafe


@dataclass
class PotentialConf:
    name: str = MISSING
    table: dict[int, float] = field(default_factory=lambda: {0: -10.0, 1: -5.0, 2: -3.0})
    merge: float = 0.75
    prior: str = "sensed"  # sensed | full
    outside: str = "edge"  # edge | zero
    goal_attraction: dict[int, float] = field(default_factory=dict)


@dataclass
class Band:
    lower: float = MISSING
    upper: float = MISSING
    reward: float = MISSING


@dataclass
class RewardConf:
    name: str = MISSING
    step: float = -10.0
    obstacle_hit: float = -50.0
    wall_hit: float = -50.0
    goal: float = 500.0
    near_obstacle: float = -50.0
    bands: list[Band] = field(default_factory=list)


@dataclass
class EpsilonConf:
    name: str = MISSING
    kind: str = "decay"  # decay | restart | constant
    a: float = 0.6
    b: float = 1.0015
    c: float = 0.0
    residual: float = 0.05  # restart: raise eps once it is within this of c
    value: float = 0.1  # constant


@dataclass
class GoalConf:
    condition: str = "no_overshoot"  # no_overshoot (G_sim, Eq. 7.1) | stop (G_ideal)


@dataclass
class StartConf:
    random_episodes: int = 0  # §5.2.2: the first N episodes start on a random free cell
    region: Optional[list[int]] = None  # [x0, y0, x1, y1] inclusive; None = whole grid


@dataclass
class ApfConfig:
    setup: SetupConf = MISSING
    level: LevelConf = MISSING
    potential: PotentialConf = MISSING
    reward: RewardConf = MISSING
    epsilon: EpsilonConf = MISSING
    goal: GoalConf = field(default_factory=GoalConf)
    start: StartConf = field(default_factory=StartConf)
    kappa: float = 15.0
    q: float = 40.0
    tau: float = 5.0
    alpha: float = 0.1
    gamma: float = 0.9
    episodes: int = 2500
    max_steps: int = 50
    eval_every: int = 100
    vmax: int = 3
    seed: int = 0
    seeds: int = 1
    plots: bool = True
    progress: bool = True


LEVELS = ("1", "2", "3a", "3b", "3c", "4")


def register_configs() -> None:
    """Register the schema so that `defaults: [apf_schema, ...]` type-checks every group."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="apf_schema", node=ApfConfig)


def _fail(key: str, what: str) -> None:
    raise ConfigError(f"{key}: {what}")


def validate(cfg: DictConfig | ApfConfig) -> None:
    """Check every range and choice that a type cannot (SPEC §9). Raises ConfigError."""
    c = cfg
    if str(c.level.name) not in LEVELS:
        _fail("level", f"unknown level {c.level.name!r} (choose from {', '.join(LEVELS)})")
    if not (c.tau > 0 and math.isfinite(c.tau)):
        _fail("tau", f"must be > 0, got {c.tau}")
    if not (0 < c.alpha <= 1):
        _fail("alpha", f"must be in (0, 1], got {c.alpha}")
    if not (0 <= c.gamma <= 1):
        _fail("gamma", f"must be in [0, 1], got {c.gamma}")
    if c.kappa < 0 or math.isnan(c.kappa):
        _fail("kappa", f"must be >= 0, got {c.kappa}")
    if not math.isfinite(c.q):
        _fail("q", f"must be finite, got {c.q}")
    for key in ("episodes", "max_steps", "eval_every", "vmax", "seeds"):
        if getattr(c, key) < 1:
            _fail(key, f"must be >= 1, got {getattr(c, key)}")
    if c.seed < 0:
        _fail("seed", f"must be >= 0, got {c.seed}")
    if c.start.random_episodes < 0:
        _fail("start.random_episodes", f"must be >= 0, got {c.start.random_episodes}")
    if c.start.region is not None and len(c.start.region) != 4:
        _fail("start.region", "must be [x0, y0, x1, y1]")
    if c.goal.condition not in ("no_overshoot", "stop"):
        _fail("goal.condition", f"must be no_overshoot or stop, got {c.goal.condition!r}")
    p = c.potential
    if p.prior not in ("sensed", "full"):
        _fail("potential.prior", f"must be sensed or full, got {p.prior!r}")
    if p.outside not in ("edge", "zero"):
        _fail("potential.outside", f"must be edge or zero, got {p.outside!r}")
    if not (0 < p.merge <= 10):
        _fail("potential.merge", f"must be in (0, 10], got {p.merge}")
    ds = sorted(int(d) for d in p.table)
    if not ds or ds[0] != 0:
        _fail("potential.table", "must give the obstacle value at distance 0")
    if ds != list(range(len(ds))):
        _fail("potential.table", f"distances must be 0, 1, 2, ... without gaps, got {ds}")
    vals = [float(p.table[d]) for d in ds]
    if vals[0] >= 0:
        _fail("potential.table", f"the obstacle value (distance 0) must be negative, got {vals[0]}")
    for d in range(1, len(vals)):
        if abs(vals[d]) > abs(vals[d - 1]) or vals[d] > 0:
            _fail("potential.table", f"potential increases with distance at d={d} "
                  f"({vals[d - 1]} -> {vals[d]}); its magnitude must not grow")
    for b in c.reward.bands:
        if not b.lower < b.upper:
            _fail("reward.bands", f"lower must be < upper, got [{b.lower}, {b.upper})")
    e = c.epsilon
    if e.kind not in ("decay", "restart", "constant"):
        _fail("epsilon.kind", f"must be decay, restart or constant, got {e.kind!r}")
    if e.kind != "constant" and e.b < 1:
        _fail("epsilon.b", f"must be >= 1 so eps decays, got {e.b}")
    if e.kind == "constant" and not 0 <= e.value <= 1:
        _fail("epsilon.value", f"must be in [0, 1], got {e.value}")
    if c.level.pnet_boost < 0:
        _fail("level.pnet_boost", f"must be >= 0, got {c.level.pnet_boost}")


def from_dict(overrides: dict[str, Any] | None = None, **kw: Any) -> DictConfig:
    """A validated config without Hydra: the shipped defaults with `overrides` merged in.

    Group choices are named like on the command line: ``from_dict(level="3b", setup="2",
    tau=5)``; dotted keys (``"potential.prior": "full"``) set values inside a group.
    """
    from hydra import compose, initialize_config_module

    items = {**(overrides or {}), **kw}
    from .overrides import quote_group_choices

    args = quote_group_choices([f"{k}={_fmt(v)}" for k, v in items.items()])
    from hydra.core.global_hydra import GlobalHydra

    register_configs()
    gh = GlobalHydra.instance()
    if gh.is_initialized():
        cfg = compose(config_name="config", overrides=args)
    else:
        with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
            cfg = compose(config_name="config", overrides=args)
    validate(cfg)
    return cfg


def _fmt(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ",".join(f"{k}:{_fmt(x)}" for k, x in v.items()) + "}"
    return str(v)


def to_plain(cfg: DictConfig) -> dict[str, Any]:
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
