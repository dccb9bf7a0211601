"""Tabular Q-learning of B agents in lock-step (SPEC §5, §10).

Every agent is one seed of one configuration. All of them share one world (its tables are
indexed, never recomputed) and step together: each iteration every active agent makes one
move. Episodes run asynchronously — an agent that reaches the goal starts its next episode
at once — and an agent leaves the batch when it has run all its episodes.

Randomness: agent b draws everything from its own Generators, seeded from
SeedSequence(seed_b): Q's initial values, then two uniforms per move (explore?, which
action / softmax sample), and its random start cells. Every per-agent computation is
row-wise, so a seed gives the same bits alone or inside any batch.

Speed (issue #3; numbers in the README and benchmarks/bench.py): a batch of up to
fastpath.FAST_MAX agents trains each agent alone in plain Python (apfcli/fastpath.py, the
same bits); larger batches step in lock-step with a few dozen numpy calls per move, each
over the whole batch: the world's tables are fused so that two gathers read all a move
needs, beliefs are read from tables kept current when they change (rarely), episode sums
accumulate in record order with one addition, max_a Q(s', a) is one gather from a table V
kept current. Fresh memory costs a page fault per page, so set-up writes no temporaries
of Q's size, d(Q, Q*) is recounted only for the rows changed since the last evaluation
(`dq_rows`), and beyond 256 MiB of Q d1's previous values (Eq. 6) are those rows only
(`_Snapshots`), not a second copy of Q (`_Copy`).

Shapes: Q: (B, S, 9); per active slot: s, pos, ep, t0: (n,); acc: (n, len(FIELDS)).
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from . import fastpath, levels as lv, optimal
from .belief import Belief
from .world import OBSTACLE, WALL, World

# per-episode record columns (SPEC §7)
FIELDS = ("reward", "goal", "moves", "obstacle_hits", "wall_hits", "overshoots",
          "interventions", "obstacle_speed", "wall_speed", "epsilon")
F = {name: i for i, name in enumerate(FIELDS)}
_CHUNK = 128  # moves of uniforms drawn per refill (any value gives the same streams)


@dataclass(frozen=True)
class AgentSpec:
    """One agent: a seed and the per-agent parameters that may differ inside a batch."""

    seed: int
    level: str = "1"
    kappa: float = 15.0
    q: float = 40.0
    tau: float = 5.0
    alpha: float = 0.1
    gamma: float = 0.9
    episodes: int = 2500
    epsilon: dict = field(default_factory=lambda: {"kind": "decay", "a": 0.6, "b": 1.0015, "c": 0.0})
    pnet_boost: float = 0.0
    cutoff: float = -10.0
    q_init: str = "uniform"  # "potential": Q0 += q·P(ŝ_a) of the initial belief (Wiewiora 2003)


@dataclass(frozen=True)
class Shared:
    """Settings every agent of a batch shares (besides the world)."""

    max_steps: int = 50
    eval_every: int = 100
    prior: str = "sensed"
    outside: str = "edge"
    table: dict = field(default_factory=lambda: {0: -10.0, 1: -5.0, 2: -3.0})
    merge: float = 0.75
    goal_attraction: dict = field(default_factory=dict)
    random_episodes: int = 0
    region: Optional[tuple] = None  # (x0, y0, x1, y1) inclusive


@dataclass
class AgentResult:
    spec: AgentSpec
    records: np.ndarray  # (episodes, len(FIELDS))
    d1: np.ndarray  # (n_eval - 1,) mean |Q_k - Q_k+1| between ε = 0 evaluation episodes
    q: np.ndarray  # (S, 9) final Q
    ptable: np.ndarray  # (P,) final P-table belief
    trace: list  # [(s, a)] greedy moves of the final policy from S
    train_time_s: float = 0.0
    max_steps: int = 50  # the episode length limit it trained with (Shared.max_steps)
    # (n_eval,) mean |Q - Q*| over the free states after each ε = 0 evaluation episode
    d_qstar: np.ndarray = field(default_factory=lambda: np.zeros(0))


def epsilon_series(eps: dict, episodes: int, eval_every: int) -> np.ndarray:
    """ε per episode (Eq. 5.4: a·b^(-n) + c, n from 1), 0 on every eval_every-th episode."""
    n = np.arange(1, episodes + 1, dtype=float)
    kind = eps.get("kind", "decay")
    if kind == "constant":
        e = np.full(episodes, float(eps["value"]))
    else:
        a, b, c = float(eps["a"]), float(eps["b"]), float(eps.get("c", 0.0))
        e = a * b ** (-n) + c
        if kind == "restart":  # Fig. 5.11: raise once on first reaching the residual
            low = np.flatnonzero(e - c <= float(eps.get("residual", 0.05)))
            if len(low):
                n0 = low[0] + 1
                e[n0:] = a * b ** (-(n[n0:] - n0)) + c
    e[(np.arange(1, episodes + 1) % eval_every) == 0] = 0.0
    return e


def _start_cells(world: World, region) -> np.ndarray:
    g = world.grid
    x0, y0, x1, y1 = region if region is not None else (1, 1, g.width, g.height)
    cells = [g.pos(x, y) for y in range(max(1, y0), min(g.height, y1) + 1)
             for x in range(max(1, x0), min(g.width, x1) + 1)
             if not g.obstacle[y - 1, x - 1] and (x, y) != g.goal]
    return np.array(cells, np.int64)


class _Run:
    """Everything one call of train() sets up and fills: per-agent tables, Q, records."""

    def __init__(self, world: World, agents: list[AgentSpec], shared: Shared):
        self.world, self.agents, self.shared = world, agents, shared
        B, S, A = len(agents), world.n_states, lv.N_ACTIONS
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
        self.par = {k: np.array([float(getattr(a, k)) for a in agents])
                    for k in ("kappa", "q", "tau", "alpha", "pnet_boost", "cutoff")}
        self.levels = np.array([a.level for a in agents])
        for name in set(self.levels.tolist()):
            if name not in lv.LEVELS:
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
        # pbrs (SPEC §6): the shaping gain q per agent, 0 for unshaped levels; None: none
        shaped = [a.level in lv.SHAPED for a in agents]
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
        self.start_cells = _start_cells(world, shared.region) if shared.random_episodes else None
        self.s0 = world.start_state

    def start_state(self, b: int, episode: int) -> int:
        if episode < self.shared.random_episodes:
            k0 = self.s0 // self.P
            cell = self.start_cells[self.rng_start[b].integers(len(self.start_cells))]
            return k0 * self.P + int(cell)
        return self.s0

    def evaluated(self, b: int, snaps: "_Snapshots | _Copy") -> None:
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
        self.d_qstar[b].append(optimal.distance_of_rows(self.dq_rows[b]))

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


class _Snapshots:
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

    def pop(self, b: int, states: np.ndarray, q: np.ndarray) -> np.ndarray:
        """At agent b's evaluation: the saved rows for `states` (all it changed since the
        last one, ascending; q: those rows now); its slots are free again."""
        self.count[b] = 0
        return self.values.take(self.slot_of.take(b * self.S + states), 0)


class _Copy:
    """`_Snapshots` as a whole copy of Q, updated at each evaluation: fewer numpy calls per
    move, for batches whose second Q is cheap (see _COPY_MAX_BYTES)."""

    def __init__(self, Q: np.ndarray):
        self.prev = Q.copy()

    def changing(self, dirty, rows, agents, q) -> None:
        dirty[rows] = True

    def pop(self, b: int, states: np.ndarray, q: np.ndarray) -> np.ndarray:
        prev = self.prev[b].take(states, 0)
        self.prev[b][states] = q
        return prev


# Up to this size a second Q (d1's previous values) is a plain copy; beyond, the cost of its
# fresh pages outweighs the few numpy calls per move that `_Snapshots` adds (~B = 600 on setup 1)
_COPY_MAX_BYTES = 256 * 2**20


def train(world: World, agents: list[AgentSpec], shared: Shared = Shared(),
          progress: Optional[Callable[[int, int], None]] = None,
          should_stop: Optional[Callable[[], bool]] = None) -> list[AgentResult]:
    """Train every agent of the batch on `world`; one AgentResult per agent, in order.

    progress(episodes_done, episodes_total) is called now and then; should_stop() -> True
    ends training early with KeyboardInterrupt (used by interrupt handling).
    """
    t_start = time.perf_counter()
    run = _Run(world, agents, shared)
    if fastpath.eligible(run):  # a few agents: each alone, in plain Python (same bits)
        fastpath.train_each(run, progress, should_stop)
    else:
        _lockstep(run, progress, should_stop)
    if progress is not None:
        progress(run.total_eps, run.total_eps)
    train_time = time.perf_counter() - t_start

    B, Q, belief = run.B, run.Q, run.belief
    traces = greedy_traces(world, Q, belief, agents, run.par, shared.max_steps)
    return [AgentResult(agents[b], run.records[b, :agents[b].episodes], np.array(run.d1[b]),
                        Q[b], belief.ptable[b].copy(), traces[b], train_time,
                        shared.max_steps, np.array(run.d_qstar[b])) for b in range(B)]


@functools.lru_cache(maxsize=None)
def _arange(n: int) -> np.ndarray:
    return np.arange(n)


_EPS = F["epsilon"]
_SPEED = slice(F["obstacle_speed"], F["wall_speed"] + 1)
_HITS = slice(F["obstacle_hits"], F["wall_hits"] + 1)


def _lockstep(run: _Run, progress, should_stop) -> None:
    """All agents in lock-step, one move each per iteration (numpy over the batch).

    Slot arrays (n,) follow the active agents and are compacted when one finishes. The
    levels get q as an (n, 9) view of an actions-major (9, n) copy: their per-agent
    broadcasts and the softmax then run along contiguous memory (same values)."""
    world, belief, shared = run.world, run.belief, run.shared
    B, S, A, P = run.B, run.S, run.A, run.P
    Q2, Qf = run.Q.reshape(B * S, A), run.Q.reshape(-1)
    dirty = run.dirty.reshape(-1)
    snaps = _Copy(run.Q) if run.Q.nbytes <= _COPY_MAX_BYTES else _Snapshots(B, S, A)
    # V[b*S + s] = max_a Q[b, s, a], kept current as Q changes: the target's max over
    # Q(s', ·) is one gather of a float, not of a row (max is exact: the same bits)
    V = np.empty(B * S)
    for b in range(B):
        optimal.rowmax(run.Q[b], out=V[b * S:(b + 1) * S])
    TF, NS = run.tables()
    SENSE_AT = world.sense_at.view(np.int64)
    one_gamma = len(run.gammas) == 1
    max_steps, eval_every = shared.max_steps, shared.eval_every
    random_episodes = shared.random_episodes
    records, eps_tab, s0 = run.records, run.eps_tab, run.s0
    MOVES, INTERVENTIONS = F["moves"], F["interventions"]

    # active slots
    ids = np.arange(B)
    s = np.array([run.start_state(b, 0) for b in range(B)], np.int64)
    pos = s % P  # the agents' cells
    belief.sense(ids, world.sense_at[pos])
    unk = ~belief.known[ids].view(np.int64)  # obstacles each agent has not seen yet
    base = ids * S  # row of (agent, state 0) in Q2
    base9 = base * A
    gbase = run.gi * (S * A)
    t0 = np.zeros(B, np.int64)  # step at which the current episode started
    ep = np.zeros(B, np.int64)
    n_eps = run.n_eps.copy()
    acc = np.zeros((B, len(FIELDS)))  # the current episode's sums, in FIELDS order, and ε
    acc[:, _EPS] = eps_tab[:, 0]
    is_eval = (np.arange(eps_tab.shape[1]) + 1) % eval_every == 0  # by episode index
    alpha = run.par["alpha"].copy()
    shq = None if run.shaping_q is None else run.shaping_q.copy()  # pbrs gains per slot
    par = {k: v.copy() for k, v in run.par.items()}
    groups = _groups(run.levels[ids], par)
    col = None  # columns of the uniform buffers still in use (None: all, in order)
    ptr = _CHUNK
    step = 0
    done_eps = 0
    deadline = max_steps - 1  # first step at which some episode hits max_steps

    while len(ids):
        n = len(ids)
        if ptr == _CHUNK:  # the next _CHUNK moves' uniforms, (move, slot)
            u = np.empty((n, _CHUNK, 2))
            for j, b in enumerate(ids):
                run.rng_u[b].random(out=u[j])
            U0, U1 = u[:, :, 0].T.copy(), u[:, :, 1].T.copy()
            RA = (U1 * lv.N_ACTIONS).astype(np.int64)  # the random action of an exploring move
            col = None
            ptr = 0
        if col is None:
            u0, u1, ra = U0[ptr], U1[ptr], RA[ptr]
        else:
            u0, u1, ra = U0[ptr].take(col), U1[ptr].take(col), RA[ptr].take(col)
        ptr += 1

        eps_cur = acc[:, _EPS]
        rows = base + s
        qrow = Q2.take(rows, 0)  # (n, 9)
        q = qrow.T.copy().T if n >= lv._WIDE else qrow  # the same, actions-major in memory
        if len(groups) == 1:
            fn, _, par_g = groups[0]
            ctx = lv.Ctx(belief, ids, s, par_g, rows=rows, pos=pos)
            a, fired = lv.choose(fn(q, ctx), u0, u1, eps_cur, ctx, random_action=ra,
                                 q_rows=(q, qrow))
            if fired is not None:
                acc[:, INTERVENTIONS] += fired
        else:
            a = np.empty(n, np.int64)
            for fn, g, par_g in groups:
                ctx = lv.Ctx(belief, ids[g], s[g], par_g, rows=rows[g], pos=pos[g])
                a[g], fired = lv.choose(fn(q[g], ctx), u0[g], u1[g], eps_cur[g], ctx,
                                        random_action=ra[g])
                if fired is not None:
                    acc[g, INTERVENTIONS] += fired

        sa = s * A + a
        gsa = sa if one_gamma else sa + gbase
        tf = TF.take(gsa, 0)  # (n, 10)
        ns = NS.take(gsa, 0)  # (n, 3 + words)
        s2 = ns[:, 0]
        done = tf[:, 1]  # goal reached: 1.0 / 0.0
        n_done = np.count_nonzero(done)
        # SMDP Q-update (Eq. 2): no bootstrap at the goal; a time limit still bootstraps
        r = tf[:, 0]
        if shq is not None:  # pbrs: + F in the target only (acc gets tf, the true reward)
            r = r + shaping(belief, ids, pos, ns[:, 2], ns[:, 1].view(np.float64), done, shq)
        target = r + ns[:, 1].view(np.float64) * V.take(base + s2)
        if n_done:
            target = np.where(done, r, target)
        fi = base9 + sa
        q_sa = Qf.take(fi)
        q_new = q_sa + alpha * (target - q_sa)
        Qf[fi] = q_new
        snaps.changing(dirty, rows, ids, qrow)  # (it may keep the rows as they were: first)
        if n >= lv._WIDE:  # q: a private actions-major copy of the rows, free to change
            qt = q.T
            qt[a, _arange(n)] = q_new
            V[rows] = qt.max(0)
        else:
            qrow[_arange(n), a] = q_new
            V[rows] = qrow.max(1)
        acc += tf
        seen = ns[:, 3:] & unk
        if np.count_nonzero(seen):
            j = np.flatnonzero(seen.any(1))
            belief.sense(ids[j], ns[j, 3:].view(np.uint64))
            unk[j] = ~belief.known[ids[j]].view(np.int64)
        s, pos = s2, ns[:, 2]

        if n_done or step >= deadline:
            moves = acc[:, MOVES]
            e = np.flatnonzero((done != 0) | (moves >= max_steps)) if step >= deadline \
                else np.flatnonzero(done)
            be, ee = ids[e], ep[e]
            rec = acc[e]
            # mean collision speeds, 0 without a hit (then the speed sum is exactly 0.0)
            rec[:, _SPEED] /= np.maximum(rec[:, _HITS], 1)
            records[be, ee] = rec
            done_eps += len(e)
            ev = is_eval.take(ee)
            if np.count_nonzero(ev):
                for j in e[ev]:
                    run.evaluated(ids[j], snaps)
            ep[e] += 1
            keep = ep < n_eps
            s[e] = s0
            pos[e] = s0 % P
            t0[e] = step + 1
            acc[e] = 0.0
            acc[e, _EPS] = eps_tab[ids[e], np.minimum(ep[e], eps_tab.shape[1] - 1)]
            if random_episodes:
                for j in e[keep[e] & (ep[e] < random_episodes)]:
                    s[j] = run.start_state(ids[j], int(ep[j]))
                    pos[j] = s[j] % P
            if not keep.all():
                ids, s, pos, t0, ep, n_eps, acc, alpha, base, base9, gbase, unk = (
                    x[keep] for x in (ids, s, pos, t0, ep, n_eps, acc, alpha, base, base9,
                                      gbase, unk))
                par = {k: v[keep] for k, v in par.items()}
                if shq is not None:
                    shq = shq[keep]
                groups = _groups(run.levels[ids], par)
                col = np.flatnonzero(keep) if col is None else col[keep]
                e = np.flatnonzero(np.isin(ids, be))
            if len(e):
                if random_episodes:  # sense at the new start (S itself was seen at episode 0)
                    bits = SENSE_AT[pos[e]]
                    if np.count_nonzero(bits & unk[e]):
                        belief.sense(ids[e], bits.view(np.uint64))
                        unk[e] = ~belief.known[ids[e]].view(np.int64)
            if len(ids) and step >= deadline:  # (a goal only ever moves it later)
                deadline = int(t0.min()) + max_steps - 1
        step += 1
        if progress is not None and step % 256 == 0:
            progress(done_eps, run.total_eps)
        if should_stop is not None and step % 64 == 0 and should_stop():
            raise KeyboardInterrupt


def shaping(belief: Belief, ids, pos, pos2, disc, done, gain) -> np.ndarray:
    """Potential-based shaping (Ng, Harada & Russell 1999; SPEC §6 pbrs) of one move per
    slot: F = γ^max(n,1)·q·Φ̂(s') − q·Φ̂(s), Φ̂ the agent's P-table as it was when it chose
    the action (before the move's sensing), Φ̂ = 0 at the goal (terminal). (n,) floats."""
    pt = belief.ptable.reshape(-1)
    row = ids * belief.n_pos
    h = gain * pt.take(row + pos)
    h2 = gain * pt.take(row + pos2)
    return np.where(done != 0, -h, disc * h2 - h)


def _groups(level_names: np.ndarray, par: dict) -> list:
    """[(level function, slot indices or None for all, its parameters)] per level present."""
    names = list(dict.fromkeys(level_names.tolist()))
    if len(names) == 1:
        return [(lv.LEVELS[names[0]], None, par)]
    out = []
    for nm in names:
        g = np.flatnonzero(level_names == nm)
        out.append((lv.LEVELS[nm], g, {k: v[g] for k, v in par.items()}))
    return out


def greedy_traces(world: World, Q: np.ndarray, belief: Belief, agents, par_all, max_steps):
    """The final policy from S (SPEC §7): ε = 0, softmax levels take their mode, the belief
    frozen, no learning. Returns per agent the list of (state, action) moves."""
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
            ctx = lv.Ctx(belief, ids[g], s[g], {k: v[g] for k, v in par_all.items()})
            a[g], _ = lv.act(lv.LEVELS[name](Q[g, s[g]], ctx), u[g], np.zeros(len(g)), ctx,
                             greedy=True)
        sa = s * lv.N_ACTIONS + a
        for b in np.flatnonzero(alive):
            out[b].append((int(s[b]), int(a[b])))
        alive &= ~world.goal[sa]
        s = world.next_state[sa]
        if not alive.any():
            break
    return out
