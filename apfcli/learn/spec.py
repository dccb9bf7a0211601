"""What the trainer is asked to do (docs/model.md §5, §6): one AgentSpec per agent, and the
settings a batch shares besides its world. Plain data: the trainer never reads a config
(apfcli/run.py builds these from one).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Optional

from ..agent.escape import EscapeSpec

@dataclass(frozen=True)
class AgentSpec:
    """One agent: a seed and the per-agent parameters that may differ inside a batch."""

    seed: int
    level: str = "1"
    kappa: float = 15.0
    q: float = 40.0
    tau: float = 5.0
    alpha: float = 0.1
    gamma: float = 0.9
    episodes: int = 2500
    epsilon: dict = field(default_factory=lambda: {"kind": "decay", "a": 0.6, "b": 1.0015, "c": 0.0})
    pnet_boost: float = 0.0
    cutoff: float = -10.0
    q_init: str = "uniform"  # "potential": Q0 += q·P(ŝ_a) of the initial belief (Wiewiora 2003)


@dataclass(frozen=True)
class Shared:
    """Settings every agent of a batch shares (besides the world)."""

    max_steps: int = 50
    eval_every: int = 100
    prior: str = "sensed"
    outside: str = "edge"
    table: dict = field(default_factory=lambda: {0: -10.0, 1: -5.0, 2: -3.0})
    merge: float = 0.75
    goal_attraction: dict = field(default_factory=dict)
    random_episodes: int = 0
    region: Optional[tuple] = None  # (x0, y0, x1, y1) inclusive
    escape: Optional[EscapeSpec] = None  # the virtual water flow (docs/model.md §6.12); None: off


# The per-agent numbers the levels and the update read, one (B,) array each: every float
# field of AgentSpec, so a new level setting is one field here and one in the schema.
PARAMS = tuple(f.name for f in fields(AgentSpec) if f.type in (float, "float"))
