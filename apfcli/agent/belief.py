"""The agents' knowledge (docs/model.md §4.2): discovered obstacles, the P-table, P_act.

The agent starts each run knowing nothing. At the start of each episode and after every
sub-step it senses the 3x3 cells around it (the world tabulates what each move reveals);
its P-table is the field of the obstacles it has discovered, so it converges to Φ as it
explores. It knows its own dynamics (`pred_pos`), never the map. Arrays: (B, ...) per agent.

For speed the trainer may also ask for a per-position value spread over all states
(`per_state`): a flat (B*S,) array indexed by b*S + s, kept up to date by `recompute`, so
that one gather per step reads it. Beliefs change only when an agent discovers an
obstacle — a handful of times per run — while the trainer reads them every move.

One Belief may also hold agents of several maps of the same size and kinematics, each
with its own field settings (the training pool, apfcli/learn/pool.py): every row has a
*kind* — a map's obstacle geometry with a potential table, merge, goal attraction and
`outside` — and `recompute` computes each kind's rows with its own settings. The bitmasks
are then as wide as the widest map's; a narrower map's extra words stay zero.
"""
from __future__ import annotations

import numpy as np

from ..world import field as pot

P_ACT_SCALE = 30.0  # the largest |P_act| the thesis names (footnote a, docs/model.md §4.2)

PER_STATE = ("pot_action",)


def pnet(ptable: np.ndarray, width: int, height: int, outside: str) -> np.ndarray:
    """(B, P) -> (B, H+2, W+2): the P-table padded so every cell's 3x3 Pnet is a window.

    Outside the grid reads the nearest inside cell (edge) or 0 (zero); docs/model.md §4.2.
    """
    grid = ptable.reshape(-1, height, width)
    return np.pad(grid, ((0, 0), (1, 1), (1, 1)), mode="edge" if outside == "edge" else "constant")


def p_act(ptable: np.ndarray, width: int, height: int, outside: str) -> np.ndarray:
    """P_act = sum_d Pnet[d] * d over the 3x3 offsets d (docs/model.md §4.2): (B, P) -> (B, P, 2).

    Points away from sensed potential: a negative cell at offset d pulls P_act towards -d.
    """
    g = pnet(ptable, width, height, outside)
    h, w = height, width
    px = np.zeros(g.shape[:1] + (h, w))
    py = np.zeros_like(px)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            win = g[:, 1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            if dx:
                px += dx * win
            if dy:
                py += dy * win
    return np.stack([px, py], -1).reshape(g.shape[0], h * w, 2)


def desired_velocity(pa: np.ndarray, vmax: int) -> np.ndarray:
    """v* = clip(round(P_act * vmax / 30), ±vmax), halves away from zero (docs/model.md §4.2)."""
    x = pa * vmax / P_ACT_SCALE
    return np.clip(np.sign(x) * np.floor(np.abs(x) + 0.5), -vmax, vmax).astype(np.int64)


def potential_action_table(kin) -> np.ndarray:
    """(K, K) action index for desired-velocity index k* and current velocity index k:
    dv = clip(v* - v, -1, 1), a = 3(dvx+1) + (dvy+1)."""
    dv = np.clip(kin.vel[:, None, :] - kin.vel[None, :, :], -1, 1)
    return 3 * (dv[..., 0] + 1) + (dv[..., 1] + 1)


def _kind_key(world, table, merge, goal_attraction, outside) -> tuple:
    return (id(world), tuple(sorted(table.items())), merge,
            tuple(sorted((goal_attraction or {}).items())), outside)


class Belief:
    """What B agents know of one world: discovered obstacles (bitmasks), P-table, |P_act|,
    the desired velocity of the potential action, and their own dynamics (`pred_pos`)."""

    def __init__(self, world, n_agents: int, *, table, merge, goal_attraction, prior: str,
                 outside: str, words: int = 0):
        g = world.grid
        self.n_pos = world.n_pos
        self.n_states = world.n_states
        self.width, self.height = g.width, g.height
        self.vmax = world.kin.vmax
        self.geom = pot.Geometry.of(g)
        self.table, self.merge = table, merge
        self.goal_attraction = goal_attraction or {}
        self.outside = outside
        self.pot_action_table = potential_action_table(world.kin)  # (K*, K)
        # own dynamics: the cell pos + v' (clipped to the grid) predicted for each action
        kin = world.kin
        px = np.arange(self.n_pos) % g.width
        py = np.arange(self.n_pos) // g.width
        tx = np.clip(px[None, :, None] + kin.new_vel[:, None, :, 0], 0, g.width - 1)
        ty = np.clip(py[None, :, None] + kin.new_vel[:, None, :, 1], 0, g.height - 1)
        self.pred_pos = (ty * g.width + tx).reshape(-1, 9)  # (S, 9), s = k*P + p
        B, words = n_agents, max(self.geom.words, words)
        self.n_agents = B
        self.known = np.zeros((B, words), np.uint64)
        self.ptable = np.zeros((B, self.n_pos))
        self.pnorm = np.zeros((B, self.n_pos))
        self.k0 = k0 = int(kin.vel_index(0, 0))
        self.pstar = np.full((B, self.n_pos), k0, np.int64)
        self._per_state: dict[str, np.ndarray] = {}
        # kinds: (geometry, table, merge, goal attraction, outside); every row is kind 0 here
        self.kinds = [(self.geom, table, merge, self.goal_attraction, outside)]
        self._kind_of = {_kind_key(world, table, merge, self.goal_attraction, outside): 0}
        self._geoms = {id(g): self.geom}
        self.kind = np.zeros(B, np.int64)
        if prior == "full":
            self.known[:, :self.geom.words] = np.bitwise_or.reduce(world.sense_at, axis=0)
            self.recompute(np.arange(B))

    def kind_for(self, world, *, table, merge, goal_attraction, outside: str) -> int:
        """The kind of rows that see `world` with these field settings (added if new).
        The world must have this belief's size and kinematics."""
        ga = goal_attraction or {}
        key = _kind_key(world, table, merge, ga, outside)
        k = self._kind_of.get(key)
        if k is None:
            g = world.grid
            if (g.width, g.height, world.kin.vmax) != (self.width, self.height, self.vmax):
                raise ValueError("a belief holds maps of one size and vmax only")
            geom = self._geoms.get(id(g))
            if geom is None:
                geom = self._geoms[id(g)] = pot.Geometry.of(g)
            if geom.words > self.known.shape[1]:
                raise ValueError("a map with more obstacle words than this belief holds")
            k = self._kind_of[key] = len(self.kinds)
            self.kinds.append((geom, table, merge, ga, outside))
        return k

    def reset(self, b: int, kind: int, full=None) -> None:
        """Row b starts afresh as kind `kind`: knowing nothing, or (full: the map's
        sense_at) every obstacle (potential.prior = full), as a new Belief's row would."""
        self.kind[b] = kind
        self.known[b] = 0
        if full is not None:
            self.known[b, :full.shape[1]] = np.bitwise_or.reduce(full, axis=0)
            self.recompute(np.array([b]))
            return
        self.ptable[b] = 0.0
        self.pnorm[b] = 0.0
        self.pstar[b] = self.k0
        for name, flat in self._per_state.items():
            flat.reshape(-1, self.n_states)[b] = self._spread(name, np.array([b]))[0]

    def sense(self, ids: np.ndarray, bits: np.ndarray) -> None:
        """Agents `ids` saw the obstacle cells in `bits` (n, words); update who learnt more."""
        new = (bits & ~self.known[ids]).any(1)
        if new.any():
            ids = ids[new]
            self.known[ids] |= bits[new]
            self.recompute(ids)

    def recompute(self, ids: np.ndarray) -> None:
        """Recompute the P-table, |P_act| and the potential action of agents `ids` from what they know."""
        if len(self.kinds) == 1:
            self._recompute(ids, *self.kinds[0])
            return
        kinds = self.kind[ids]
        for k in dict.fromkeys(kinds.tolist()):  # each kind with its own map and settings
            self._recompute(ids[kinds == k], *self.kinds[k])

    def _recompute(self, ids, geom, table, merge, goal_attraction, outside) -> None:
        known = pot.unpack_known(self.known[ids], geom.n_obs)
        pt, _ = pot.field(geom, known, table, merge, goal_attraction)
        self.ptable[ids] = pt
        pa = p_act(pt, self.width, self.height, outside)
        self.pnorm[ids] = np.sqrt(pa[..., 0] * pa[..., 0] + pa[..., 1] * pa[..., 1])
        vs = desired_velocity(pa, self.vmax)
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
