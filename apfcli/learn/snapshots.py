"""d1's previous values (thesis Eq. 6, docs/model.md §7) for the lock-step path.

d1 compares Q after each ε = 0 evaluation episode with Q after the previous one; only the
rows changed in between differ. Up to COPY_MAX_BYTES of Q the previous values are a plain
copy (`Copy`: the fewest numpy calls per move); beyond, the first saved value of each row
changed since the last evaluation (`Snapshots`), not a second copy of Q: fresh memory
costs a page fault per page.
"""
from __future__ import annotations

import numpy as np


class Snapshots:
    """Each agent's Q rows as they were at its last evaluation, for d1 (Eq. 6): a row is
    saved the first time it changes after an evaluation, into the agent's next free slot.

    Slot k of agent b is row k*B + b of an np.empty pool, and an agent's slots are free
    again after each evaluation: the memory touched is one contiguous block for the most
    rows one agent changes between two evaluations (~1/5 of S on setup 1), not a second
    copy of Q. Fresh pages are dear (a fault each; huge pages fault whole 2 MiB at once)."""

    def __init__(self, B: int, S: int, A: int):
        self.B, self.S = B, S
        self.values = np.empty((S * B, A))
        self.slot_of = np.empty(B * S, np.int32 if S * B < 2**31 else np.int64)  # by b*S + s
        self.count = np.zeros(B, np.int64)

    def changing(self, dirty: np.ndarray, rows: np.ndarray, agents: np.ndarray,
                 q: np.ndarray) -> None:
        """Before a move's update: agents (distinct) change their rows (flat b*S + s), now
        q (n, 9). Marks them in `dirty` (flat (B*S,)); saves those not marked yet."""
        was = dirty.take(rows)
        if not was.all():
            j = np.flatnonzero(~was)
            rj, bj = rows.take(j), agents.take(j)
            slot = self.count.take(bj) * self.B + bj
            self.values[slot] = q.take(j, 0)
            self.slot_of[rj] = slot
            self.count[bj] += 1
            dirty[rj] = True

    def reset(self, b: int, Q: np.ndarray) -> None:
        """Slot b holds a new agent (its dirty rows cleared): nothing saved for it."""
        self.count[b] = 0

    def pop(self, b: int, states: np.ndarray, q: np.ndarray) -> np.ndarray:
        """At agent b's evaluation: the saved rows for `states` (all it changed since the
        last one, ascending; q: those rows now); its slots are free again."""
        self.count[b] = 0
        return self.values.take(self.slot_of.take(b * self.S + states), 0)


class Copy:
    """`Snapshots` as a whole copy of Q, updated at each evaluation: fewer numpy calls per
    move, for batches whose second Q is cheap (see COPY_MAX_BYTES)."""

    def __init__(self, Q: np.ndarray):
        self.prev = Q.copy()

    def changing(self, dirty, rows, agents, q) -> None:
        """Mark the rows as changed (the copy holds their values already)."""
        dirty[rows] = True

    def reset(self, b: int, Q: np.ndarray) -> None:
        """Slot b holds a new agent: its previous values are its initial Q."""
        self.prev[b] = Q[b]

    def pop(self, b: int, states: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Agent b's rows as they were at its last evaluation; the copy takes their values now."""
        prev = self.prev[b].take(states, 0)
        self.prev[b][states] = q
        return prev


# Up to this size a second Q (d1's previous values) is a plain copy; beyond, the cost of its
# fresh pages outweighs the few numpy calls per move that `Snapshots` adds. 1 GiB is ~B = 2500
# on setup 1, so a full-width pool (1024) takes the copy: about 10% less CPU a move than the
# snapshots, measured on an 8-map setup-1 pool
COPY_MAX_BYTES = 1 << 30


def for_batch(Q: np.ndarray):
    """The keeper of d1's previous values for Q (B, S, A): a copy while it is cheap."""
    B, S, A = Q.shape
    return Copy(Q) if Q.nbytes <= COPY_MAX_BYTES else Snapshots(B, S, A)
