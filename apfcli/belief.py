"""The agents' knowledge (SPEC §4.2): discovered obstacles, the P-table, P_act.

The agent starts each run knowing nothing. At the start of each episode and after every
sub-step it senses the 3x3 cells around it (the world tabulates what each move reveals);
its P-table is the field of the obstacles it has discovered, so it converges to Φ as it
explores. It knows its own dynamics (`pred_pos`), never the map. Arrays: (B, ...) per agent.
"""
from __future__ import annotations

import numpy as np

from . import potential as pot


class Belief:
    def __init__(self, world, n_agents: int, *, table, merge, goal_attraction=None,
                 prior: str = "sensed", outside: str = "edge"):
        g = world.grid
        self.n_pos = world.n_pos
        self.width, self.height = g.width, g.height
        self.vmax = world.kin.vmax
        self.geom = pot.Geometry.of(g)
        self.table, self.merge = table, merge
        self.goal_attraction = goal_attraction or {}
        self.outside = outside
        self.pot_action_table = pot.potential_action_table(world.kin)  # (K*, K)
        # own dynamics: the cell pos + v' (clipped to the grid) predicted for each action
        kin = world.kin
        px = np.arange(self.n_pos) % g.width
        py = np.arange(self.n_pos) // g.width
        tx = np.clip(px[None, :, None] + kin.new_vel[:, None, :, 0], 0, g.width - 1)
        ty = np.clip(py[None, :, None] + kin.new_vel[:, None, :, 1], 0, g.height - 1)
        self.pred_pos = (ty * g.width + tx).reshape(-1, 9)  # (S, 9), s = k*P + p
        B, words = n_agents, self.geom.words
        self.known = np.zeros((B, words), np.uint64)
        self.ptable = np.zeros((B, self.n_pos))
        self.pnorm = np.zeros((B, self.n_pos))
        k0 = int(kin.vel_index(0, 0))
        self.pstar = np.full((B, self.n_pos), k0, np.int64)
        if prior == "full":
            self.known[:] = np.bitwise_or.reduce(world.sense_at, axis=0)
            self.recompute(np.arange(B))

    def sense(self, ids: np.ndarray, bits: np.ndarray) -> None:
        """Agents `ids` saw the obstacle cells in `bits` (n, words); update who learnt more."""
        new = (bits & ~self.known[ids]).any(1)
        if new.any():
            ids = ids[new]
            self.known[ids] |= bits[new]
            self.recompute(ids)

    def recompute(self, ids: np.ndarray) -> None:
        known = pot.unpack_known(self.known[ids], self.geom.n_obs)
        pt, _ = pot.field(self.geom, known, self.table, self.merge, self.goal_attraction)
        self.ptable[ids] = pt
        pa = pot.p_act(pt, self.width, self.height, self.outside)
        self.pnorm[ids] = np.sqrt(pa[..., 0] ** 2 + pa[..., 1] ** 2)
        vs = pot.desired_velocity(pa, self.vmax)
        self.pstar[ids] = (vs[..., 0] + self.vmax) * (2 * self.vmax + 1) + (vs[..., 1] + self.vmax)
