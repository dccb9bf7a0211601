"""What training leaves per agent (docs/model.md §7): the per-episode records and the rest.

The one module the output side (metrics, figures, run directory) imports from the learning
side: record columns by name (`FIELDS`, `COLUMN`) and the AgentResult of each agent. An agent's
records read by name too: `result.records["reward"]` is the column of FIELDS' "reward"
(`Records`), `result.to_pandas()` one row per episode.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .spec import AgentSpec

# per-episode record columns (docs/model.md §7)
FIELDS = ("reward", "goal", "moves", "obstacle_hits", "wall_hits", "overshoots",
          "interventions", "obstacle_speed", "wall_speed", "epsilon")
COLUMN = {name: i for i, name in enumerate(FIELDS)}  # a field's column of the records
# per-episode escape columns (docs/model.md §6.12), kept apart from FIELDS so that a run
# without escape records exactly what it always did
ESCAPE_FIELDS = ("detections", "water_added")


class Records(np.ndarray):
    """An agent's (episodes, len(FIELDS)) records, whose columns also read by name:
    `records["reward"]` is `records[:, COLUMN["reward"]]`. Every other index is numpy's and
    gives a plain ndarray; the bytes are the trainer's (a view, never a copy)."""

    columns = FIELDS

    def __getitem__(self, key):
        plain = self.view(np.ndarray)
        if isinstance(key, str):
            if key not in COLUMN:
                raise KeyError(f"{key!r} is not a record column (columns: {', '.join(FIELDS)})")
            return plain[:, COLUMN[key]]
        return plain[key]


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
    escape: np.ndarray | None = None
    water: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.records, Records):
            self.records = np.asarray(self.records).view(Records)

    @property
    def moves(self) -> int:
        """The agent-moves it made in training (its episodes' moves, summed)."""
        return int(self.records[:, COLUMN["moves"]].sum())

    def series(self) -> dict[str, np.ndarray]:
        """Every per-episode series by name: FIELDS, and ESCAPE_FIELDS with escape on."""
        out = {name: self.records[name] for name in FIELDS}
        if self.escape is not None:
            out.update({name: self.escape[:, i] for i, name in enumerate(ESCAPE_FIELDS)})
        return out

    def to_pandas(self):
        """The series as a pandas DataFrame, one row per episode (index `episode`, from 1);
        needs pandas (`pip install 'apf[tidy]'`)."""
        import pandas as pd

        frame = pd.DataFrame(self.series())
        frame.index = pd.RangeIndex(1, len(frame) + 1, name="episode")
        return frame
