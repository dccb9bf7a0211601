"""Escaping local minima: the virtual water flow (Xie et al.; thesis §4.2; docs/model.md §6.12).

Each agent keeps, beside its belief, a table of water W(c) ≥ 0 per cell. Its *filled*
potential is `P̃ = P − W`, never below the obstacle value: apf's potentials are negative and
the agent moves away from them, so the height the agent descends is −P, and pouring water
raises it. At each decision the
agent tests its own cell against its neighbour set — the cells its own dynamics can reach
in one move (`reachable`, the thesis' reading), or the 8 cells around it (`adjacent`) — and,
if it is a local minimum of the height, adds `fill` to W there. Every level then reads P̃
instead of P (P_act and the potential action, P(ŝ_a), P(s), the shield's paths): `Water`
is a drop-in view of the belief for `StepContext`, so no level knows about water.

The water is the agent's own knowledge: per agent, from what it has sensed and where it has
been; it never reads the map or the true field. Arrays: (B, P) per agent, like the belief.
Nothing here is random, so the water changes no random stream (docs/model.md §5.6).
Anything that steps agents (the trainer, an environment wrapper) uses it the same way:

    water = Water(belief, escape_of(cfg))     # beside the Belief of B agents
    water.refresh(ids)                        # whenever belief.sense(...) changed them
    water.new_episode(b)                      # when agent b starts an episode
    added = water.step(ids, s, pos, came)     # at each decision, before the choice
    choice = LEVELS[name].choose(q, StepContext(water, ids, s, params))   # on the filled potential
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .belief import P_ACT_SCALE, Belief, desired_velocity, p_act

NEIGHBOURS = ("reachable", "adjacent")
TESTS = ("strict", "level", "stuck")


@dataclass(frozen=True)
class EscapeSpec:
    """The water's parameters (docs/model.md §6.12); the config group `escape=water`."""

    # no defaults: the escape group's (apfcli/run/config.py EscapeConf; apfcli/run/training.py: escape_of)
    fill: float  # water added at a detected local minimum: Xie's "speed of filling"
    neighbours: str  # reachable: the cells ŝ_a of the 9 actions | adjacent: 3x3
    test: str  # strict: P̃(c) > max P̃(N) (Xie) | level: ≥, a flat floor counts too
    #            | stuck: the agent's last move left it on its cell
    persist: bool  # the water stays from one episode to the next (else it is emptied)
    drain: float  # at each episode start W ← W·(1 − drain); 0 keeps it all
    calm: float  # the field felt in a wet cell: |P̃_act| − calm·W there (0: all of it)


def neighbour_table(belief: Belief, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """The neighbour set of every state: (cells (S, 9) int64, valid (S, 9) bool), s = k*P + p.

    reachable: the cell ŝ_a = clip(pos + v'_a) each action's own-dynamics move ends on
    (docs/model.md §6.3), so it depends on the velocity; adjacent: the 8 cells around pos
    (clipped to the grid). The agent's own cell is never its own neighbour (valid False)."""
    P, W, H = belief.n_pos, belief.width, belief.height
    own = np.arange(belief.n_states) % P
    if kind == "reachable":
        cells = belief.pred_pos
    elif kind == "adjacent":
        x, y = np.arange(P) % W, np.arange(P) // W
        d = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)])  # action order
        nx = np.clip(x[:, None] + d[None, :, 0], 0, W - 1)
        ny = np.clip(y[:, None] + d[None, :, 1], 0, H - 1)
        cells = np.tile(ny * W + nx, (belief.n_states // P, 1))
    else:
        raise ValueError(f"unknown neighbour set {kind!r} (choose from {', '.join(NEIGHBOURS)})")
    return cells, cells != own[:, None]


def is_local_minimum(p_here: np.ndarray, p_neigh: np.ndarray, valid: np.ndarray,
                     test: str) -> np.ndarray:
    """Xie's test in apf's sign (docs/model.md §6.12): the height −P̃ at the agent's cell is
    below every neighbour's, i.e. P̃(c) > max P̃(N) (strict) or P̃(c) ≥ max P̃(N) (level).
    p_here: (n,), p_neigh: (n, 9), valid: (n, 9); a cell without neighbours is no minimum."""
    top = np.where(valid, p_neigh, -np.inf).max(1)
    if test == "strict":
        return (p_here > top) & valid.any(1)
    if test == "level":
        return (p_here >= top) & valid.any(1)
    raise ValueError(f"unknown field test {test!r} (choose from strict, level)")


def filled(raw, water, floor):
    """The filled potential P̃ = P − W, never below the obstacle value `floor` (as Φ, docs/model.md
    §4.1) unless P itself is: max(P − W, min(P, floor)). Arrays or Python floats alike."""
    if isinstance(raw, np.ndarray):
        return np.maximum(raw - water, np.minimum(raw, floor))
    return max(raw - water, min(raw, floor))


class Water:
    """B agents' water and the filled potential P̃ = P − W, seen through the belief's interface.

    `ptable`, `pnorm`, `pstar` and `per_state("pot_action")` are those of P̃; everything
    else (`pred_pos`, the grid's size, `pot_action_table`, ...) is the belief's. The
    trainer calls `refresh` when a belief changed, `new_episode` when an episode starts and
    `step` (or `fill` after its own test) at every decision."""

    def __init__(self, belief: Belief, spec: EscapeSpec):
        self.belief, self.spec = belief, spec
        self.floor = float(belief.table[0])
        self.n_pos, self.n_states = belief.n_pos, belief.n_states
        self.width, self.height, self.vmax = belief.width, belief.height, belief.vmax
        self.pred_pos, self.pot_action_table = belief.pred_pos, belief.pot_action_table
        self.outside = belief.outside
        self.neigh, self.valid = neighbour_table(belief, spec.neighbours)
        self.level = np.zeros_like(belief.ptable)  # W: (B, P), ≥ 0
        self.ptable = belief.ptable.copy()
        self.pnorm = belief.pnorm.copy()
        self.pstar = belief.pstar.copy()
        self._per_state: dict[str, np.ndarray] = {}
        self._lists = None  # per state, the valid neighbour cells (WaterOne builds it)
        self._stencil = _stencils(self.width, self.height, self.outside == "edge")

    def __getattr__(self, name):  # anything else a level may read: the belief's
        if name == "belief":
            raise AttributeError(name)
        return getattr(self.belief, name)

    # ------------------------------------------------------------------ whole rows

    def refresh(self, ids: np.ndarray) -> None:
        """Agents `ids`: P̃ and its P_act tables from their belief and water (after the belief
        changed, or the water as a whole): the belief's own computation on P̃."""
        lev = self.level[ids]
        pt = filled(self.belief.ptable[ids], lev, self.floor)
        self.ptable[ids] = pt
        pa = p_act(pt, self.width, self.height, self.outside)
        norm = np.sqrt(pa[..., 0] * pa[..., 0] + pa[..., 1] * pa[..., 1])
        calm = self.spec.calm
        self.pnorm[ids] = np.maximum(norm - calm * lev, 0.0) if calm > 0 else norm
        vs = desired_velocity(pa, self.vmax)
        self.pstar[ids] = (vs[..., 0] + self.vmax) * (2 * self.vmax + 1) + (vs[..., 1] + self.vmax)
        for flat in self._per_state.values():
            flat.reshape(-1, self.n_states)[ids] = self._spread(ids)

    def new_episode(self, b: int) -> bool:
        """Agent b starts an episode: empty its water (persist false) or drain it; True if
        that changed anything."""
        row = self.level[b]
        if not row.any():
            return False
        if not self.spec.persist:
            row[:] = 0.0
        elif self.spec.drain > 0:
            row *= 1.0 - self.spec.drain
        else:
            return False
        self.refresh(np.array([b]))
        return True

    # ------------------------------------------------------------------ one decision

    def detect(self, ids: np.ndarray, s: np.ndarray, pos: np.ndarray,
               came: np.ndarray) -> np.ndarray:
        """(n,) bool: agents `ids` at states `s` (cells `pos`; `came`: the cell their last
        move started from, −1 at an episode's first decision) are in a local minimum."""
        if self.spec.test == "stuck":
            return came == pos
        cells = self.neigh[s]
        p_neigh = self.ptable[ids[:, None], cells]
        return is_local_minimum(self.ptable[ids, pos], p_neigh, self.valid[s], self.spec.test)

    def step(self, ids: np.ndarray, s: np.ndarray, pos: np.ndarray,
             came: np.ndarray) -> np.ndarray:
        """Test and fill for one decision of agents `ids`; (n,) water added (0 or fill)."""
        hit = self.detect(ids, s, pos, came)
        added = np.zeros(len(ids))
        for j in np.flatnonzero(hit):
            self.fill(int(ids[j]), int(pos[j]))
            added[j] = self.spec.fill
        return added

    def fill(self, b: int, cell: int, pt: list | None = None, lev: list | None = None):
        """Pour `fill` into agent b's cell: W += fill there, P̃ there, then |P_act| and the
        potential action of the cells around it (the only ones whose Pnet reads it).

        pt, lev: agent b's P̃ and W as lists, updated in place (the plain-Python path keeps
        them); by default read from the arrays. Returns (cells, |P_act| felt, pstar) of the
        cells recomputed. The same float operations, in the same order, as `refresh` on
        the whole row, so an agent's bits do not depend on which of the two ran."""
        if pt is None:
            pt, lev = self.ptable[b].tolist(), self.level[b].tolist()
        w = lev[cell] = lev[cell] + self.spec.fill
        pt[cell] = filled(float(self.belief.ptable[b, cell]), w, self.floor)
        vmax, calm = self.vmax, self.spec.calm
        V = 2 * vmax + 1
        cells, norms, stars = [], [], []
        for u, xs, ys in self._stencil[cell]:
            px = py = 0.0
            for i, sign in xs:  # belief.p_act's order of terms
                px += sign * pt[i]
            for i, sign in ys:
                py += sign * pt[i]
            norm = math.sqrt(px * px + py * py)
            if calm > 0:
                norm = max(norm - calm * lev[u], 0.0)
            cells.append(u)
            norms.append(norm)
            stars.append((_desired(px, vmax) + vmax) * V + (_desired(py, vmax) + vmax))
        self.level[b, cell], self.ptable[b, cell] = w, pt[cell]
        self.pnorm[b, cells], self.pstar[b, cells] = norms, stars
        if self._per_state:
            flat = self._per_state["pot_action"].reshape(-1, self.n_states // self.n_pos,
                                                         self.n_pos)
            flat[b][:, cells] = self.pot_action_table.astype(np.int8)[stars].T
        return cells, norms, stars

    # ------------------------------------------------------------------ per-state views

    def per_state(self, name: str) -> np.ndarray:
        """Belief.per_state for P̃: (B*S,) the potential action at (agent b, state s)."""
        if name != "pot_action":
            raise KeyError(f"no per-state view {name!r}")
        flat = self._per_state.get(name)
        if flat is None:
            flat = self._per_state[name] = self._spread(np.arange(len(self.level))).reshape(-1)
        return flat

    def _spread(self, ids: np.ndarray) -> np.ndarray:
        v = self.pot_action_table.astype(np.int8)[self.pstar[ids]]  # (n, P, K)
        return v.transpose(0, 2, 1).reshape(len(ids), self.n_states)


def _stencils(W: int, H: int, edge: bool) -> list:
    """Per cell c: for each cell u of the 3x3 around c (clipped to the grid, ascending), the
    P_act terms of u as (cell, sign) lists for x and for y, in belief.p_act's order (rows
    dy = −1, 0, 1, then columns dx = −1, 0, 1). Outside the grid a term reads the nearest
    cell (edge) or is left out (zero padding adds ±0.0, which never changes a sum that
    starts at +0.0)."""
    def terms(u):
        ux, uy = u % W, u // W
        xs, ys = [], []
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                x, y = ux + dx, uy + dy
                inside = 0 <= x < W and 0 <= y < H
                if not (inside or edge):
                    continue
                i = min(max(y, 0), H - 1) * W + min(max(x, 0), W - 1)
                if dx:
                    xs.append((i, dx))
                if dy:
                    ys.append((i, dy))
        return xs, ys

    t = [terms(u) for u in range(W * H)]
    out = []
    for c in range(W * H):
        cx, cy = c % W, c // W
        around = sorted({min(max(cy + dy, 0), H - 1) * W + min(max(cx + dx, 0), W - 1)
                         for dy in (-1, 0, 1) for dx in (-1, 0, 1)})
        out.append([(u, *t[u]) for u in around])
    return out


def _desired(p: float, vmax: int) -> int:
    """One axis of belief.desired_velocity for a Python float: the same operations."""
    x = p * vmax / P_ACT_SCALE
    r = math.floor(abs(x) + 0.5)
    r = r if x > 0 else (-r if x < 0 else 0)
    return int(min(max(r, -vmax), vmax))


class WaterOne:
    """One agent's test and filling on the plain-Python trainer path (apfcli/learn/fastpath.py).

    It tests on the twins' lists (`ScalarContext.ptable`), fills through `Water.fill` on those lists
    and its own list of the water, and copies the cells that changed into the twins'
    lists: the same decisions and bits as `Water.step`. `relist` after the arrays changed."""

    def __init__(self, water: Water, b: int, one):
        self.water, self.b, self.one = water, b, one
        self.strict = water.spec.test == "strict"
        self.stuck = water.spec.test == "stuck"
        if water._lists is None:  # per state: its valid neighbour cells, as lists
            water._lists = [[int(x) for x, ok in zip(row, v) if ok] for row, v in
                            zip(water.neigh.tolist(), water.valid.tolist())]
        self.nb = water._lists
        self.relist()

    def relist(self) -> None:
        """Take agent b's water from the arrays (after refresh or new_episode)."""
        self.lev = self.water.level[self.b].tolist()

    def step(self, s: int, pos: int, came: int) -> bool:
        """Test agent b's cell at state s (`came`: where its last move started, −1 at an
        episode's first decision); fill it if it is a local minimum (True)."""
        one = self.one
        if self.stuck:
            if came != pos:
                return False
        else:
            pt = one.ptable
            nb = self.nb[s]
            if not nb:
                return False
            h, top = pt[pos], max([pt[x] for x in nb])
            if not (h > top if self.strict else h >= top):
                return False
        cells, norms, stars = self.water.fill(self.b, pos, one.ptable, self.lev)
        pn, ps = one.pnorm, one.pstar
        for u, n, k in zip(cells, norms, stars):
            pn[u] = n
            ps[u] = k
        return True
