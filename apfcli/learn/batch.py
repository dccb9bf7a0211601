"""The state of one training batch (docs/model.md §5): Q, RNGs, beliefs, ε, records.

Both trainer paths (lockstep.py and fastpath.py) start from the same Batch, so they begin
from the same bits. Randomness: agent b draws everything from its own Generators, seeded
from SeedSequence(seed_b).spawn(3): Q's initial values, then two uniforms per move, and its
random start cells (docs/model.md §5).

A Batch is a row of *slots*, each holding one agent with everything of its own: its world
(its fused tables, its start state, its sensing), its batch settings (Shared: max_steps,
eval_every, random starts, the field settings of its belief), its spec, streams, ε
series, records, Q rows and yardstick Q*. `Batch(world, agents, shared)` fills one slot
per agent of one world; the training pool (pool.py) makes an empty one with `Batch.empty`
and `load`s agents of any map into free slots as others finish (`refill`). Maps in one
Batch share their size and vmax (so S, P and the kinematics) and, with escape, its spec.

Shapes: Q: (B, S, 9); records: (B, episodes, len(FIELDS)); eps_tab: (B, episodes).
"""
from __future__ import annotations

import math

import numpy as np

from ..agent.belief import Belief
from ..agent.epsilon import epsilon_series
from ..agent.escape import Water
from ..agent.levels import LEVELS
from ..errors import NumericalError
from ..world import optimal
from ..world.kinematics import N_ACTIONS
from ..world.tables import OBSTACLE, WALL, World
from .records import COLUMN, ESCAPE_FIELDS, FIELDS
from .spec import PARAMS, AgentSpec, Shared


def start_cells(world: World, region) -> np.ndarray:
    """Positions a random start may pick: free cells of the region that are not G (§2)."""
    g = world.grid
    x0, y0, x1, y1 = region if region is not None else (1, 1, g.width, g.height)
    cells = [g.pos(x, y) for y in range(max(1, y0), min(g.height, y1) + 1)
             for x in range(max(1, x0), min(g.width, x1) + 1)
             if not g.obstacle[y - 1, x - 1] and (x, y) != g.goal]
    return np.array(cells, np.int64)


class Batch:
    """Everything one call of train() (or one pool) sets up and fills: per-slot tables, Q, records."""

    def __init__(self, world: World, agents: list[AgentSpec], shared: Shared):
        self._alloc(world, shared, len(agents), int(max((a.episodes for a in agents), default=0)),
                    world_words(world), any(LEVELS[a.level].shaped for a in agents
                                            if a.level in LEVELS))
        for b, a in enumerate(agents):
            self.load(b, world, a, shared)
        self.total_eps = int(self.n_eps.sum())

    @classmethod
    def empty(cls, world: World, shared: Shared, width: int, episodes: int, words: int,
              shaped: bool) -> Batch:
        """`width` free slots for agents of up to `episodes` episodes on maps like `world`
        (its size and vmax; up to `words` obstacle words) with `shared`'s escape."""
        self = cls.__new__(cls)
        self._alloc(world, shared, width, episodes, words, shaped)
        self.total_eps = 0
        return self

    def _alloc(self, world, shared, B, episodes, words, shaped) -> None:
        self.world, self.shared = world, shared  # the first slot's (the one-world case's)
        S, A = world.n_states, N_ACTIONS
        self.B, self.S, self.A, self.P = B, S, A, world.n_pos
        self.words = words
        self.agents: list = [None] * B
        self.worlds: list = [None] * B
        self.shareds: list = [None] * B
        self.n_eps = np.zeros(B, np.int64)
        self.max_steps = np.zeros(B, np.int64)
        self.eval_every = np.ones(B, np.int64)
        self.random_episodes = np.zeros(B, np.int64)
        self.s0 = np.zeros(B, np.int64)
        self.wbase = np.zeros(B, np.int64)  # row of (slot's world, cell 0) in sense_at
        self.gbase = np.zeros(B, np.int64)  # offset of the slot's (world, γ) in the fused tables
        self.rng_u: list = [None] * B
        self.rng_start: list = [None] * B
        self.Q = np.empty((B, S, A))
        self.dirty = np.zeros((B, S), bool)  # rows changed since the last ε = 0 episode
        self.d1: list[list[float]] = [[] for _ in range(B)]
        self.d_qstar: list[list[float]] = [[] for _ in range(B)]
        self.n_evals = np.zeros(B, np.int64)
        self.eps_tab = np.zeros((B, episodes))
        self.par = {k: np.zeros(B) for k in PARAMS}
        self.levels = np.array([""] * B, dtype=object)
        self.shaping_q = np.zeros(B) if shaped else None  # pbrs gains, 0 unshaped; None: none
        # built knowing nothing: each agent's prior is applied as it enters (belief.reset)
        self.belief = Belief(world, B, table=shared.table, merge=shared.merge,
                             goal_attraction=shared.goal_attraction, prior="sensed",
                             outside=shared.outside, words=words)
        # the exact yardstick Q* (value iteration, once per world and γ) and d(Q, Q*): per
        # slot and free state, sum_a |Q − Q*| (optimal.row_distance), kept current at each
        # evaluation for the rows changed since: d(Q, Q*) without a pass over all of Q
        self.q_star: list = [None] * B
        self.free_idx: list = [None] * B
        self.dq_rows: list = [None] * B
        self.records = np.zeros((B, episodes, len(FIELDS)))
        self.start_cells: list = [None] * B
        # escape (docs/model.md §6.12): the water beside each belief, what the levels then
        # see (`view`), and its per-episode records; without escape the view is the belief
        self.water = Water(self.belief, shared.escape) if shared.escape is not None else None
        self.view = self.water if self.water is not None else self.belief
        self.escape_rec = (np.zeros((B, episodes, len(ESCAPE_FIELDS)))
                           if self.water is not None else None)
        self.tabs = Tables(words)
        self._senses: dict = {}  # id(world) -> its row in sense_at
        self._cells: dict = {}  # (id(world), region) -> (start cells, world)
        self._free: dict = {}  # id(world) -> (free_idx, world): its free states' row numbers
        self.sense_at = np.zeros((0, words), np.int64)  # every world's, stacked, as int64

    def load(self, b: int, world: World, a: AgentSpec, shared: Shared) -> None:
        """Put agent `a` (on `world`, with `shared`) into slot b at the start of its training."""
        if a.level not in LEVELS:
            raise ValueError(f"unknown level {a.level!r}")
        if a.episodes > self.eps_tab.shape[1]:
            raise ValueError("an agent with more episodes than its batch was made for")
        if self.agents[b] is not None:
            self.unload(b)
        self.agents[b], self.worlds[b], self.shareds[b] = a, world, shared
        S = self.S
        self.n_eps[b] = a.episodes
        self.max_steps[b] = shared.max_steps
        self.eval_every[b] = shared.eval_every
        self.random_episodes[b] = shared.random_episodes
        self.s0[b] = world.start_state
        self.wbase[b] = self._sense_row(world)
        self.gbase[b] = self.tabs.take(world, a.gamma)
        x = np.random.SeedSequence(a.seed).spawn(3)
        self.rng_u[b] = np.random.default_rng(x[1])
        self.rng_start[b] = np.random.default_rng(x[2])
        # Q initialised uniform in [1e-4, 1e-3] (Appendix A); in place, as 1e-4 + 9e-4·u:
        # fresh memory is dear (page faults), so no (B, S, 9) temporaries here
        qb = self.Q[b]
        np.random.default_rng(x[0]).random(out=qb)
        qb *= 9e-4
        qb += 1e-4
        self.dirty[b] = False
        self.d1[b], self.d_qstar[b] = [], []
        self.n_evals[b] = 0
        self.eps_tab[b, :a.episodes] = epsilon_series(a.epsilon, a.episodes, shared.eval_every)
        for k, v in self.par.items():
            v[b] = float(getattr(a, k))
        self.levels[b] = a.level
        belief = self.belief
        kind = belief.kind_for(world, table=shared.table, merge=shared.merge,
                               goal_attraction=shared.goal_attraction, outside=shared.outside)
        belief.reset(b, kind, world.sense_at if shared.prior == "full" else None)
        # q_init = potential: Q0(s,a) += q·P(ŝ_a) with the initial belief (all zeros unless
        # potential.prior = full), after the same uniform draws; both trainer paths start here
        if a.q_init == "potential":
            self.Q[b] = self.Q[b] + a.q * belief.ptable[b][belief.pred_pos]
        elif a.q_init != "uniform":
            raise ValueError(f"unknown q_init {a.q_init!r}")
        shaped = LEVELS[a.level].shaped
        if shaped and self.shaping_q is None:
            raise ValueError("a shaped level in a batch made without shaping")
        if self.shaping_q is not None:
            self.shaping_q[b] = a.q if shaped else 0.0
        q_star = self.q_star[b] = optimal.q_star_of(world, a.gamma)
        free = optimal.free_states_of(world)
        fi = self._free.get(id(world))
        if fi is None or fi[1] is not world:
            fi = np.full(S, -1, np.int64)
            fi[free] = np.arange(np.count_nonzero(free))
            fi = self._free[id(world)] = (fi, world)
        self.free_idx[b] = fi[0]
        self.dq_rows[b] = optimal.row_distance(self.Q[b][free], q_star[free])
        key = (id(world), shared.region)
        hit = self._cells.get(key)
        if shared.random_episodes and (hit is None or hit[1] is not world):
            hit = self._cells[key] = (start_cells(world, shared.region), world)
        self.start_cells[b] = hit[0] if shared.random_episodes else None
        if self.water is not None:
            self.water.level[b] = 0.0

    def unload(self, b: int) -> None:
        """Slot b is free again (its agent's results taken): its world's tables one user fewer."""
        self.tabs.release(self.gbase[b])
        self.agents[b] = self.worlds[b] = self.shareds[b] = None

    def _sense_row(self, world: World) -> int:
        """The row of world's cell 0 in the stacked sense_at (added on first use)."""
        hit = self._senses.get(id(world))
        if hit is not None and hit[1] is world:
            return hit[0]
        add = np.zeros((self.P, self.words), np.int64)
        add[:, :world.sense_at.shape[1]] = world.sense_at.view(np.int64)
        row = len(self.sense_at)
        self._senses[id(world)] = (row, world)
        self.sense_at = np.concatenate([self.sense_at, add])
        return row

    def refill(self, slots: np.ndarray, step: int) -> np.ndarray:
        """The agents in `slots` have run all their episodes at lock-step `step`:
        (len(slots),) bool, True where a next agent was loaded into the slot. A lone batch
        loads none (the pool does)."""
        return np.zeros(len(slots), bool)

    def progress_of(self, done_eps: int, moves: int) -> tuple:
        """What the progress callback is told: (episodes done, episodes in all)."""
        return done_eps, self.total_eps

    def start_state(self, b: int, episode: int) -> int:
        """Agent b's start state for `episode`: S, or a random free cell while random starts last."""
        if episode < self.random_episodes[b]:
            s0 = int(self.s0[b])
            cells = self.start_cells[b]
            cell = cells[self.rng_start[b].integers(len(cells))]
            return (s0 // self.P) * self.P + int(cell)
        return int(self.s0[b])

    def evaluated(self, b: int, snaps) -> None:
        """Agent b ended an ε = 0 episode (lock-step path): d1 against the previous one
        (Eq. 6), summed over the rows changed since (the others add 0), always in the same
        order (ascending rows)."""
        rows = np.flatnonzero(self.dirty[b])
        q = self.Q[b].take(rows, 0)
        prev = snaps.pop(b, rows, q)
        if self.n_evals[b] > 0:
            self.d1[b].append(float(np.abs(q - prev).sum() / (self.S * self.A)))
        self.dirty[b] = False  # (rows: every row marked; one fill, not a scatter)
        self.n_evals[b] += 1
        self.track_qstar(b, rows, q)

    def track_qstar(self, b: int, rows: np.ndarray, q: np.ndarray) -> None:
        """After an evaluation: rows (sorted) of agent b changed since the last one and are
        q now; record mean |Q − Q*| over the free states."""
        f = self.free_idx[b].take(rows)
        m = f >= 0
        if np.count_nonzero(m):
            self.dq_rows[b][f[m]] = optimal.row_distance(q[m], self.q_star[b][rows[m]])
        d = optimal.distance_of_rows(self.dq_rows[b])
        if not math.isfinite(d):  # Q left float64: stop now, not after the last episode
            episode = (len(self.d_qstar[b]) + 1) * int(self.eval_every[b])
            raise NumericalError(f"Q of seed {self.agents[b].seed} became non-finite (NaN or "
                                 f"inf) by episode {episode}")
        self.d_qstar[b].append(d)

    def tables(self):
        """The fused world tables (Tables: TF, NS), gathered once per move at gbase + sa."""
        return self.tabs.TF, self.tabs.NS


def world_words(world: World) -> int:
    """The obstacle words of a world's bitmasks."""
    return int(world.sense_at.shape[1])


class Tables:
    """Every (world, γ) pair's tables over sa = s*9 + a, stacked, gathered once per move
    (two gathers in all) at the slot's offset + sa; a pair no slot uses any more frees its
    block for the next.

    TF: (blocks*S*A, 10) float, at row offset + sa: what the move adds to its episode's
    record, in FIELDS order (reward, goal reached, 1 move, obstacle hit, wall hit,
    overshoot, 0 interventions, obstacle-hit speed, wall-hit speed), then 0 (the
    accumulator keeps the episode's ε there).
    NS: (blocks*S*A, 3 + words) int64: the next state, the SMDP discount γ^max(n,1) (the
    bits of a float64), the next state's cell, then the obstacle bits the move senses
    (zero beyond the map's own words)."""

    def __init__(self, words: int):
        self.words = words
        self.TF = np.zeros((0, len(FIELDS)))
        self.NS = np.zeros((0, 3 + words), np.int64)
        self.SA = 0
        self.of: dict = {}  # (id(world), γ) -> [block, users, world]
        self.key_of: dict = {}  # block -> its (id(world), γ)
        self.free: list[int] = []  # blocks free, the next one last

    @property
    def blocks(self) -> int:
        return len(self.TF) // self.SA if self.SA else 0

    def take(self, world: World, gamma: float) -> int:
        """The offset of (world, γ)'s block, built on first use; one more user of it."""
        key = (id(world), float(gamma))
        hit = self.of.get(key)
        if hit is not None and hit[2] is world:
            hit[1] += 1
            return hit[0] * self.SA
        SA = len(world.next_state)
        self.SA = self.SA or SA
        if not self.free:  # grow: twice the blocks (a new array; the loop re-reads it)
            k = self.blocks
            more = max(1, k)
            self.TF = np.concatenate([self.TF, np.zeros((more * SA, len(FIELDS)))])
            self.NS = np.concatenate([self.NS, np.zeros((more * SA, 3 + self.words), np.int64)])
            self.free.extend(range(k + more - 1, k - 1, -1))
        k = self.free.pop()
        self._fill(k, world, gamma)
        self.of[key] = [k, 1, world]
        self.key_of[k] = key
        return k * SA

    def release(self, offset: int) -> None:
        """One user fewer of the block at `offset`; the last one frees it."""
        k = int(offset) // self.SA
        key = self.key_of[k]
        hit = self.of[key]
        hit[1] -= 1
        if hit[1] == 0:
            del self.of[key], self.key_of[k]
            self.free.append(k)

    def _fill(self, k: int, w: World, gamma: float) -> None:
        rows = slice(k * self.SA, (k + 1) * self.SA)
        obs, wall = w.collision == OBSTACLE, w.collision == WALL
        TF = self.TF[rows]
        TF[:] = 0.0
        TF[:, COLUMN["reward"]] = w.reward(gamma)
        TF[:, COLUMN["goal"]] = w.goal
        TF[:, COLUMN["moves"]] = 1.0
        TF[:, COLUMN["obstacle_hits"]] = obs
        TF[:, COLUMN["wall_hits"]] = wall
        TF[:, COLUMN["overshoots"]] = w.overshoot
        TF[:, COLUMN["obstacle_speed"]] = np.where(obs, w.speed, 0.0)
        TF[:, COLUMN["wall_speed"]] = np.where(wall, w.speed, 0.0)
        NS = self.NS[rows]
        NS[:] = 0
        NS[:, 0] = w.next_state
        NS[:, 1] = w.discount(gamma).view(np.int64)
        NS[:, 2] = w.next_state % w.n_pos
        NS[:, 3:3 + w.sense.shape[1]] = w.sense.view(np.int64)
