"""What the trainer is asked to do (docs/model.md §5, §6): one AgentSpec per agent, and the
settings a batch shares besides its world. Plain data: the trainer never reads a config
(apfcli/run/training.py builds these from one).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from ..agent.escape import EscapeSpec


@dataclass(frozen=True)
class AgentSpec:
    """One agent: a seed and the per-agent parameters that may differ inside a batch."""

    # no defaults: the values come from a config (apfcli/run/training.py: agent_specs), whose defaults
    # are the schema's (apfcli/run/config.py) and written nowhere else
    seed: int
    level: str
    kappa: float
    q: float
    tau: float
    alpha: float
    gamma: float
    episodes: int
    epsilon: dict
    pnet_boost: float
    cutoff: float
    q_init: str  # "potential": Q0 += q·P(ŝ_a) of the initial belief (Wiewiora 2003)


@dataclass(frozen=True)
class Shared:
    """Settings every agent of a batch shares (besides the world)."""

    # no defaults, as AgentSpec (apfcli/run/training.py: shared_of)
    max_steps: int
    eval_every: int
    prior: str
    outside: str
    table: dict
    merge: float
    goal_attraction: dict
    random_episodes: int
    region: tuple | None  # (x0, y0, x1, y1) inclusive
    escape: EscapeSpec | None  # the virtual water flow (docs/model.md §6.12); None: off


# The per-agent numbers the levels and the update read, one (B,) array each: every float
# field of AgentSpec, so a new level setting is one field here and one in the schema.
PARAMS = tuple(f.name for f in fields(AgentSpec) if f.type in (float, "float"))
