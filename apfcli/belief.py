"""The agents' knowledge (SPEC §4.2): discovered obstacles, the P-table, P_act.

The agent starts each run knowing nothing. At the start of each episode and after every
sub-step it senses the 3x3 cells around it (the world tabulates what each move reveals);
its P-table is the field of the obstacles it has discovered, so it converges to Φ as it
explores. It knows its own dynamics (`pred_pos`), never the map. Arrays: (B, ...) per agent.

For speed the trainer may also ask for a per-position value spread over all states
(`per_state`): a flat (B*S,) array indexed by b*S + s, kept up to date by `recompute`, so
that one gather per step reads it. Beliefs change only when an agent discovers an
obstacle — a handful of times per run — while the trainer reads them every move.
"""
from __future__ import annotations

import numpy as np

from . import potential as pot

PER_STATE = ("pot_action",)


class Belief:
    def __init__(self, world, n_agents: int, *, table, merge, goal_attraction=None,
                 prior: str = "sensed", outside: str = "edge"):
        g = world.grid
        self.n_pos = world.n_pos
        self.n_states = world.n_states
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
        self.n_agents = B
        self.known = np.zeros((B, words), np.uint64)
        self.ptable = np.zeros((B, self.n_pos))
        self.pnorm = np.zeros((B, self.n_pos))
        k0 = int(kin.vel_index(0, 0))
        self.pstar = np.full((B, self.n_pos), k0, np.int64)
        self._per_state: dict[str, np.ndarray] = {}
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
        for name, flat in self._per_state.items():
            flat.reshape(-1, self.n_states)[ids] = self._spread(name, ids)

    # ----------------------------------------------------------------- per-state views

    def per_state(self, name: str) -> np.ndarray:
        """(B*S,) flat: `name` ∈ PER_STATE at every (agent b, state s), index b*S + s.

        pot_action: the potential action (int8) for s's cell and velocity. Built on first
        use, then kept current by `recompute`."""
        flat = self._per_state.get(name)
        if flat is None:
            flat = self._spread(name, np.arange(self.n_agents)).reshape(-1)
            self._per_state[name] = flat
        return flat

    def _spread(self, name: str, ids: np.ndarray) -> np.ndarray:
        """(n, S) per-state values of agents ids; s = k*P + p, so (n, K, P) flattened."""
        if name != "pot_action":
            raise KeyError(f"no per-state belief {name!r} (have {PER_STATE})")
        v = self.pot_action_table.astype(np.int8)[self.pstar[ids]]  # (n, P, K)
        return v.transpose(0, 2, 1).reshape(len(ids), self.n_states)
