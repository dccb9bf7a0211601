"""The state of one training batch (docs/model.md §5): Q, RNGs, beliefs, ε, records.

Both trainer paths (lockstep.py and fastpath.py) start from the same Batch, so they begin
from the same bits. Randomness: agent b draws everything from its own Generators, seeded
from SeedSequence(seed_b).spawn(3): Q's initial values, then two uniforms per move, and its
random start cells (docs/model.md §5).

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
from .records import ESCAPE_FIELDS, FIELDS, F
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
    """Everything one call of train() sets up and fills: per-agent tables, Q, records."""

    def __init__(self, world: World, agents: list[AgentSpec], shared: Shared):
        self.world, self.agents, self.shared = world, agents, shared
        B, S, A = len(agents), world.n_states, N_ACTIONS
        self.B, self.S, self.A, self.P = B, S, A, world.n_pos
        self.n_eps = np.array([a.episodes for a in agents], np.int64)
        self.total_eps = int(self.n_eps.sum())
        seqs = [np.random.SeedSequence(a.seed).spawn(3) for a in agents]
        self.rng_u = [np.random.default_rng(x[1]) for x in seqs]
        self.rng_start = [np.random.default_rng(x[2]) for x in seqs]
        # Q initialised uniform in [1e-4, 1e-3] (Appendix A); in place, as 1e-4 + 9e-4·u:
        # fresh memory is dear (page faults), so no (B, S, 9) temporaries here
        self.Q = np.empty((B, S, A))
        for b, x in enumerate(seqs):
            qb = self.Q[b]
            np.random.default_rng(x[0]).random(out=qb)
            qb *= 9e-4
            qb += 1e-4
        self.dirty = np.zeros((B, S), bool)  # rows changed since the last ε = 0 episode
        self.d1: list[list[float]] = [[] for _ in range(B)]
        self.n_evals = np.zeros(B, np.int64)
        # per-agent tables
        self.gammas = sorted({a.gamma for a in agents})
        self.gi = np.array([self.gammas.index(a.gamma) for a in agents], np.int64)
        self.eps_tab = np.zeros((B, int(self.n_eps.max(initial=0))))
        for b, a in enumerate(agents):
            self.eps_tab[b, :a.episodes] = epsilon_series(a.epsilon, a.episodes,
                                                          shared.eval_every)
        # by episode index: the ε = 0 evaluation episodes (docs/model.md §5)
        self.is_eval = (np.arange(self.eps_tab.shape[1]) + 1) % shared.eval_every == 0
        self.par = {k: np.array([float(getattr(a, k)) for a in agents]) for k in PARAMS}
        self.levels = np.array([a.level for a in agents])
        for name in set(self.levels.tolist()):
            if name not in LEVELS:
                raise ValueError(f"unknown level {name!r}")
        self.belief = Belief(world, B, table=shared.table, merge=shared.merge,
                             goal_attraction=shared.goal_attraction, prior=shared.prior,
                             outside=shared.outside)
        # q_init = potential: Q0(s,a) += q·P(ŝ_a) with the initial belief (all zeros unless
        # potential.prior = full), after the same uniform draws; both trainer paths start here
        for b, a in enumerate(agents):
            if a.q_init == "potential":
                self.Q[b] = self.Q[b] + a.q * self.belief.ptable[b][self.belief.pred_pos]
            elif a.q_init != "uniform":
                raise ValueError(f"unknown q_init {a.q_init!r}")
        # pbrs (docs/model.md §6.9): the shaping gain q per agent, 0 for unshaped levels; None: none
        shaped = [LEVELS[a.level].shaped for a in agents]
        self.shaping_q = (np.array([a.q if sh else 0.0 for a, sh in zip(agents, shaped)])
                          if any(shaped) else None)
        # the exact yardstick Q* (value iteration, once per world and γ) and d(Q, Q*)
        self.q_star = [optimal.q_star_of(world, g) for g in self.gammas]
        self.free = optimal.free_states_of(world)
        self.free_idx = np.full(S, -1, np.int64)
        self.free_idx[self.free] = np.arange(np.count_nonzero(self.free))
        # per agent and free state, sum_a |Q − Q*| (optimal.row_distance), kept current at
        # each evaluation for the rows changed since: d(Q, Q*) without a pass over all of Q
        self.dq_rows = np.empty((B, np.count_nonzero(self.free)))
        for b in range(B):
            self.dq_rows[b] = optimal.row_distance(self.Q[b][self.free],
                                                   self.q_star[self.gi[b]][self.free])
        self.d_qstar: list[list[float]] = [[] for _ in range(B)]
        self.records = np.zeros((B, int(self.n_eps.max(initial=0)), len(FIELDS)))
        self.start_cells = start_cells(world, shared.region) if shared.random_episodes else None
        # escape (docs/model.md §6.12): the water beside each belief, what the levels then
        # see (`view`), and its per-episode records; without escape the view is the belief
        self.water = Water(self.belief, shared.escape) if shared.escape is not None else None
        self.view = self.water if self.water is not None else self.belief
        self.escape_rec = (np.zeros((B, self.records.shape[1], len(ESCAPE_FIELDS)))
                           if self.water is not None else None)
        self.s0 = world.start_state

    def start_state(self, b: int, episode: int) -> int:
        """Agent b's start state for `episode`: S, or a random free cell while random starts last."""
        if episode < self.shared.random_episodes:
            k0 = self.s0 // self.P
            cell = self.start_cells[self.rng_start[b].integers(len(self.start_cells))]
            return k0 * self.P + int(cell)
        return self.s0

    def evaluated(self, b: int, snaps) -> None:
        """Agent b ended an ε = 0 episode (lock-step path): d1 against the previous one
        (Eq. 6), summed over the rows changed since (the others add 0), always in the same
        order (ascending rows)."""
        rows = np.flatnonzero(self.dirty[b])
        q = self.Q[b].take(rows, 0)
        prev = snaps.pop(b, rows, q)
        if self.n_evals[b] > 0:
            self.d1[b].append(float(np.abs(q - prev).sum() / (self.S * self.A)))
        self.dirty[b, rows] = False
        self.n_evals[b] += 1
        self.track_qstar(b, rows, q)

    def track_qstar(self, b: int, rows: np.ndarray, q: np.ndarray) -> None:
        """After an evaluation: rows (sorted) of agent b changed since the last one and are
        q now; record mean |Q − Q*| over the free states."""
        f = self.free_idx.take(rows)
        m = f >= 0
        if np.count_nonzero(m):
            self.dq_rows[b, f[m]] = optimal.row_distance(q[m], self.q_star[self.gi[b]][rows[m]])
        d = optimal.distance_of_rows(self.dq_rows[b])
        if not math.isfinite(d):  # Q left float64: stop now, not after the last episode
            episode = (len(self.d_qstar[b]) + 1) * self.shared.eval_every
            raise NumericalError(f"Q of seed {self.agents[b].seed} became non-finite (NaN or "
                                 f"inf) by episode {episode}")
        self.d_qstar[b].append(d)

    def tables(self):
        """World tables over sa = s*9 + a, gathered once per move (two gathers in all).

        TF: (G*S*A, 10) float, per discount group g at row g*S*A + sa: what the move adds
        to its episode's record, in FIELDS order (reward, goal reached, 1 move, obstacle
        hit, wall hit, overshoot, 0 interventions, obstacle-hit speed, wall-hit speed),
        then 0 (the accumulator keeps the episode's ε there).
        NS: (G*S*A, 3 + words) int64: the next state, the SMDP discount γ^max(n,1) (the
        bits of a float64), the next state's cell, then the obstacle bits the move senses."""
        w = self.world
        obs, wall = w.collision == OBSTACLE, w.collision == WALL
        TF = np.zeros((len(self.gammas), len(w.next_state), len(FIELDS)))
        for g, gamma in enumerate(self.gammas):
            TF[g, :, F["reward"]] = w.reward(gamma)
            TF[g, :, F["goal"]] = w.goal
            TF[g, :, F["moves"]] = 1.0
            TF[g, :, F["obstacle_hits"]] = obs
            TF[g, :, F["wall_hits"]] = wall
            TF[g, :, F["overshoots"]] = w.overshoot
            TF[g, :, F["obstacle_speed"]] = np.where(obs, w.speed, 0.0)
            TF[g, :, F["wall_speed"]] = np.where(wall, w.speed, 0.0)
        NS = np.concatenate([np.concatenate([w.next_state[:, None],
                                             w.discount(gamma).view(np.int64)[:, None],
                                             w.next_state[:, None] % w.n_pos,
                                             w.sense.view(np.int64)], 1)
                             for gamma in self.gammas])
        return TF.reshape(-1, len(FIELDS)), NS
