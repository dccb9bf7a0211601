"""The final policy's greedy trace from S (docs/model.md §7): what each agent does at the end."""
from __future__ import annotations

import numpy as np

from ..agent import shell
from ..agent.belief import Belief
from ..agent.levels import LEVELS, StepContext
from ..world.kinematics import N_ACTIONS
from ..world.tables import World


def greedy_traces(world: World, Q: np.ndarray, belief: Belief, agents, par_all, max_steps):
    """The final policy from S (docs/model.md §7): ε = 0, softmax levels take their mode, the belief
    frozen (with escape, the filled view: its water frozen too, docs/model.md §6.12), no
    learning. Returns per agent the list of (state, action) moves."""
    B = len(agents)
    ids = np.arange(B)
    s = np.full(B, world.start_state, np.int64)
    alive = np.ones(B, bool)
    out: list[list] = [[] for _ in range(B)]
    level_all = np.array([a.level for a in agents])
    u = np.zeros((B, 2))
    for _ in range(max_steps):
        a = np.empty(B, np.int64)
        for name in dict.fromkeys(level_all.tolist()):
            g = np.flatnonzero(level_all == name)
            ctx = StepContext(belief, ids[g], s[g], {k: v[g] for k, v in par_all.items()})
            a[g], _ = shell.act(LEVELS[name].choose(Q[g, s[g]], ctx), u[g], np.zeros(len(g)), ctx,
                             greedy=True)
        sa = s * N_ACTIONS + a
        for b in np.flatnonzero(alive):
            out[b].append((int(s[b]), int(a[b])))
        alive &= ~world.goal[sa]
        s = world.next_state[sa]
        if not alive.any():
            break
    return out
