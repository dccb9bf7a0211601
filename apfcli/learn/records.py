"""What training leaves per agent (docs/model.md §7): the per-episode records and the rest.

The one module the output side (metrics, figures, run directory) imports from the learning
side: record columns by name (`FIELDS`, `F`) and the AgentResult of each agent.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .spec import AgentSpec

# per-episode record columns (docs/model.md §7)
FIELDS = ("reward", "goal", "moves", "obstacle_hits", "wall_hits", "overshoots",
          "interventions", "obstacle_speed", "wall_speed", "epsilon")
F = {name: i for i, name in enumerate(FIELDS)}
# per-episode escape columns (docs/model.md §6.12), kept apart from FIELDS so that a run
# without escape records exactly what it always did
ESCAPE_FIELDS = ("detections", "water_added")


@dataclass
class AgentResult:
    """One agent's training: its records (episodes, len(FIELDS)), d1, final Q and belief."""

    spec: AgentSpec
    records: np.ndarray  # (episodes, len(FIELDS))
    d1: np.ndarray  # (n_eval - 1,) mean |Q_k - Q_k+1| between ε = 0 evaluation episodes
    q: np.ndarray  # (S, 9) final Q
    ptable: np.ndarray  # (P,) final P-table belief
    trace: list  # [(s, a)] greedy moves of the final policy from S
    train_time_s: float
    max_steps: int  # the episode length limit it trained with (Shared.max_steps)
    # (n_eval,) mean |Q - Q*| over the free states after each ε = 0 evaluation episode
    d_qstar: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # escape (docs/model.md §6.12): (episodes, len(ESCAPE_FIELDS)) and the final water (P,);
    # None when the run had no escape
    escape: Optional[np.ndarray] = None
    water: Optional[np.ndarray] = None
