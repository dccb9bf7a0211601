"""Tabular Q-learning of B agents in lock-step (SPEC §5, §10).

Every agent is one seed of one configuration. All of them share one world (its tables are
indexed, never recomputed) and step together: each iteration every active agent makes one
move. Episodes run asynchronously — an agent that reaches the goal starts its next episode
at once — and an agent leaves the batch when it has run all its episodes.

Randomness: agent b draws everything from its own Generators, seeded from
SeedSequence(seed_b): Q's initial values, then two uniforms per move (explore?, which
action / softmax sample), and its random start cells. Every per-agent computation is
row-wise, so a seed gives the same bits alone or inside any batch.

Shapes: Q: (B, S, 9); per active slot: s, t, ep: (n,); acc: (n, ACC).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from . import levels as lv
from .belief import Belief
from .world import OBSTACLE, WALL, World

# per-episode record columns (SPEC §7)
FIELDS = ("reward", "goal", "moves", "obstacle_hits", "wall_hits", "overshoots",
          "interventions", "obstacle_speed", "wall_speed", "epsilon")
F = {name: i for i, name in enumerate(FIELDS)}
_CHUNK = 1024  # moves of uniforms drawn per refill (any value gives the same streams)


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


def train(world: World, agents: list[AgentSpec], shared: Shared = Shared(),
          progress: Optional[Callable[[int, int], None]] = None,
          should_stop: Optional[Callable[[], bool]] = None) -> list[AgentResult]:
    """Train every agent of the batch on `world`; one AgentResult per agent, in order.

    progress(episodes_done, episodes_total) is called now and then; should_stop() -> True
    ends training early with KeyboardInterrupt (used by interrupt handling).
    """
    t_start = time.perf_counter()
    B, S, A, P = len(agents), world.n_states, lv.N_ACTIONS, world.n_pos
    n_eps = np.array([a.episodes for a in agents])
    total_eps = int(n_eps.sum())
    seqs = [np.random.SeedSequence(a.seed).spawn(3) for a in agents]
    rng_u = [np.random.default_rng(x[1]) for x in seqs]
    rng_start = [np.random.default_rng(x[2]) for x in seqs]

    # Q initialised uniform in [1e-4, 1e-3] (Appendix A)
    Q = np.empty((B, S, A))
    for b, x in enumerate(seqs):
        Q[b] = 1e-4 + 9e-4 * np.random.default_rng(x[0]).random((S, A))
    Q_prev = Q.copy()  # Q after the last ε = 0 episode, for d1 (Eq. 6)
    dirty = np.zeros((B, S), bool)  # rows changed since then

    # per-agent tables
    gammas = sorted({a.gamma for a in agents})
    gi_all = np.array([gammas.index(a.gamma) for a in agents])
    R = np.stack([world.reward(g) for g in gammas])  # (G, S*A)
    DISC = np.stack([world.discount(g) for g in gammas])
    EV = np.stack([world.collision == OBSTACLE, world.collision == WALL, world.overshoot,
                   np.where(world.collision == OBSTACLE, world.speed, 0.0),
                   np.where(world.collision == WALL, world.speed, 0.0)], 1).astype(float)
    NEXT, GOAL, SENSE = world.next_state, world.goal, world.sense
    eps_tab = np.zeros((B, int(n_eps.max())))
    for b, a in enumerate(agents):
        eps_tab[b, :a.episodes] = epsilon_series(a.epsilon, a.episodes, shared.eval_every)
    par_all = {k: np.array([float(getattr(a, k)) for a in agents])
               for k in ("kappa", "q", "tau", "alpha", "pnet_boost", "cutoff")}
    level_all = np.array([a.level for a in agents])
    for name in set(level_all):
        if name not in lv.LEVELS:
            raise ValueError(f"unknown level {name!r}")

    belief = Belief(world, B, table=shared.table, merge=shared.merge,
                    goal_attraction=shared.goal_attraction, prior=shared.prior,
                    outside=shared.outside)
    records = np.zeros((B, int(n_eps.max()), len(FIELDS)))
    d1: list[list[float]] = [[] for _ in range(B)]
    n_evals = np.zeros(B, np.int64)
    start_cells = _start_cells(world, shared.region) if shared.random_episodes else None
    s0 = world.start_state
    k0 = s0 // P

    def start_state(b: int, episode: int) -> int:
        if episode < shared.random_episodes:
            return k0 * P + int(start_cells[rng_start[b].integers(len(start_cells))])
        return s0

    # active slots (compacted as agents finish)
    ids = np.arange(B)
    s = np.array([start_state(b, 0) for b in range(B)], np.int64)
    belief.sense(ids, world.sense_at[s % P])
    t = np.zeros(B, np.int64)
    ep = np.zeros(B, np.int64)
    eps_cur = eps_tab[:, 0].copy()
    acc = np.zeros((B, 7))  # reward, obs, wall, overshoot, obs speed, wall speed, interventions
    gi, alpha = gi_all.copy(), par_all["alpha"].copy()
    par = {k: v.copy() for k, v in par_all.items()}
    groups = _groups(level_all[ids])
    ubuf = np.empty((B, _CHUNK, 2))
    ptr = _CHUNK
    step = 0
    done_eps = 0
    max_steps = shared.max_steps

    while len(ids):
        if ptr == _CHUNK:
            for j, b in enumerate(ids):
                ubuf[j] = rng_u[b].random((_CHUNK, 2))
            ptr = 0
        u = ubuf[:len(ids), ptr]
        ptr += 1
        n = len(ids)
        qrow = Q[ids, s]  # (n, 9)
        if len(groups) == 1:
            name, _ = groups[0]
            ctx = lv.Ctx(belief, ids, s, par)
            a, fired = lv.act(lv.LEVELS[name](qrow, ctx), u, eps_cur, ctx)
        else:
            a = np.empty(n, np.int64)
            fired = np.empty(n, bool)
            for name, g in groups:
                ctx = lv.Ctx(belief, ids[g], s[g], {k: v[g] for k, v in par.items()})
                a[g], fired[g] = lv.act(lv.LEVELS[name](qrow[g], ctx), u[g], eps_cur[g], ctx)

        sa = s * A + a
        s2 = NEXT[sa]
        r = R[gi, sa]
        done = GOAL[sa]
        # SMDP Q-update (Eq. 2): no bootstrap at the goal; a time limit still bootstraps
        target = np.where(done, r, r + DISC[gi, sa] * Q[ids, s2].max(1))
        q_sa = qrow[np.arange(n), a]
        Q[ids, s, a] = q_sa + alpha * (target - q_sa)
        dirty[ids, s] = True
        acc[:, 0] += r
        acc[:, 1:6] += EV[sa]
        acc[:, 6] += fired
        belief.sense(ids, SENSE[sa])
        s = s2
        t += 1
        step += 1
        ended = done | (t >= max_steps)
        if ended.any():
            e = np.flatnonzero(ended)
            be, ee = ids[e], ep[e]
            hits_o, hits_w = acc[e, 1], acc[e, 2]
            records[be, ee] = np.stack([
                acc[e, 0], done[e].astype(float), t[e].astype(float), hits_o, hits_w,
                acc[e, 3], acc[e, 6],
                np.where(hits_o > 0, acc[e, 4] / np.maximum(hits_o, 1), 0.0),
                np.where(hits_w > 0, acc[e, 5] / np.maximum(hits_w, 1), 0.0),
                eps_cur[e]], 1)
            done_eps += len(e)
            for j in e[((ee + 1) % shared.eval_every) == 0]:
                b = ids[j]
                rows = np.flatnonzero(dirty[b])
                if n_evals[b] > 0:
                    d1[b].append(float(np.abs(Q[b, rows] - Q_prev[b, rows]).sum() / (S * A)))
                Q_prev[b, rows] = Q[b, rows]
                dirty[b, rows] = False
                n_evals[b] += 1
            ep[e] += 1
            keep = ep < n_eps[ids]
            for j in e:
                if keep[j]:
                    s[j] = start_state(ids[j], int(ep[j]))
            t[e] = 0
            acc[e] = 0.0
            if not keep.all():
                ids, s, t, ep, gi, alpha, acc = (x[keep] for x in (ids, s, t, ep, gi, alpha, acc))
                eps_cur = eps_cur[keep]
                ubuf = ubuf[keep]
                par = {k: v[keep] for k, v in par.items()}
                groups = _groups(level_all[ids])
                e = np.flatnonzero(np.isin(ids, be))
            eps_cur[e] = eps_tab[ids[e], ep[e]]
            if len(e):
                belief.sense(ids[e], world.sense_at[s[e] % P])
        if progress is not None and step % 256 == 0:
            progress(done_eps, total_eps)
        if should_stop is not None and step % 64 == 0 and should_stop():
            raise KeyboardInterrupt
    if progress is not None:
        progress(done_eps, total_eps)
    train_time = time.perf_counter() - t_start

    traces = greedy_traces(world, Q, belief, agents, par_all, max_steps)
    return [AgentResult(agents[b], records[b, :agents[b].episodes], np.array(d1[b]), Q[b],
                        belief.ptable[b].copy(), traces[b], train_time) for b in range(B)]


def _groups(level_names: np.ndarray) -> list[tuple[str, np.ndarray]]:
    names = list(dict.fromkeys(level_names.tolist()))
    if len(names) == 1:
        return [(names[0], np.arange(len(level_names)))]
    return [(nm, np.flatnonzero(level_names == nm)) for nm in names]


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
        for name, g in _groups(level_all):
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
