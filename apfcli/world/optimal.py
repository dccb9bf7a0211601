"""Exact yardsticks from the world's tables: Q*, the best episode, the safest episode.

The world is a small deterministic MDP (docs/model.md §2), so dynamic programming gives what
learning is measured against:
- `q_star`: the fixed point of the SMDP Bellman equation that Q-learning (docs/model.md §5)
  converges to, Q*(s,a) = r(s,a) + γ^max(n,1) · max_a' Q*(s',a') (no bootstrap at G);
- `best_episode`: the largest undiscounted episode reward r_i from S within `max_steps`
  moves (finite-horizon DP), directly comparable with r_avg and the greedy return;
- `best_episode(..., safest=True)`: fewest collisions (obstacle and wall), then the
  largest reward — the safest way through the episode.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .tables import NO_COLLISION, World

A = 9
TOL = 1e-9  # value iteration stops when no Q*(s, a) changes by this much in a sweep
MAX_SWEEPS = 100_000  # apfcli/run/limits.py refuses configs that would need more


def free_states(world: World) -> np.ndarray:
    """(S,) states on free cells: the only ones an agent can be in."""
    free = ~world.grid.obstacle.ravel()
    return np.tile(free, world.kin.n_vel)


def q_star(world: World, gamma: float, tol: float = TOL, max_iter: int = MAX_SWEEPS) -> np.ndarray:
    """(S, 9) Q* by value iteration on the SMDP Bellman optimality equation. ConfigError
    (the config's rewards and gamma decide it) if it leaves float64 or does not converge."""
    S = world.n_states
    r = world.reward(gamma).reshape(S, A)
    disc = np.where(world.goal, 0.0, world.discount(gamma)).reshape(S, A)
    nxt = world.next_state.reshape(S, A)
    q = np.zeros((S, A))
    v = np.empty(S)
    for _ in range(max_iter):
        with np.errstate(over="ignore", invalid="ignore"):
            q_new = r + disc * rowmax(q, out=v)[nxt]
            delta = np.abs(q_new - q).max()
        if delta < tol:
            return q_new
        if not np.isfinite(delta):
            raise ConfigError(f"gamma: value iteration for Q* leaves float64 at gamma={gamma:g} "
                              "(rewards too large for it); use smaller rewards")
        q = q_new
    raise ConfigError(f"gamma: value iteration for Q* did not converge in {max_iter} sweeps at "
                      f"gamma={gamma:g}; use a smaller gamma or make every move away from G cost")


def rowmax(q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """q.max(1) for (k, 9) rows, column by column: exact (the same values), and several
    times faster than numpy's reduction over a short last axis."""
    out = np.maximum(q[:, 0], q[:, 1], out=out)
    for j in range(2, q.shape[1]):
        np.maximum(out, q[:, j], out=out)
    return out


def row_distance(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """(k,) sum over the 9 actions of |Q - Q*| for (k, 9) rows, added in action order: a
    row's value never depends on which other rows come with it (so the trainer can keep
    the per-row sums of changed rows only, and get the same bits as a full recount)."""
    d = np.abs(q - q_ref)
    out = d[:, 0].copy()
    for j in range(1, A):  # explicit: numpy's own sum may pair terms differently by shape
        out += d[:, j]
    return out


def distance_of_rows(row_sums: np.ndarray) -> float:
    """mean |Q - Q*| over the free states from their `row_distance` sums."""
    return float(row_sums.sum() / (len(row_sums) * A))


def distance(q: np.ndarray, q_ref: np.ndarray, mask: np.ndarray) -> float:
    """mean |Q - Q*| over the free states (the d1 norm of Eq. 6 against Q*)."""
    return distance_of_rows(row_distance(q[mask], q_ref[mask]))


@dataclass
class Episode:
    """One episode of a DP policy: its return, moves, collisions and trace."""

    ret: float  # undiscounted episode reward
    moves: int
    collisions: int
    obstacle_hits: int
    reaches_goal: bool
    trace: list  # [(s, a)]


def best_episode(world: World, gamma: float, max_steps: int, safest: bool = False,
                 start: int | None = None) -> Episode:
    """The best episode from S by finite-horizon DP over `max_steps` moves.

    safest=False maximises the undiscounted reward; safest=True first minimises the
    number of collisions, then maximises the reward. Ties go to the lowest action.
    """
    S = world.n_states
    r = world.reward(gamma).reshape(S, A)
    goal = world.goal.reshape(S, A)
    nxt = world.next_state.reshape(S, A)
    coll = (world.collision != NO_COLLISION).reshape(S, A).astype(np.int64)
    v_r = np.zeros(S)  # value with t moves left: reward ...
    v_c = np.zeros(S, np.int64)  # ... and collisions
    rows_left: list[np.ndarray] = []  # policy[t] for t = max_steps-1, max_steps-2, ...
    fixed = None  # once the values stop changing, every earlier step's policy is this
    for _step in range(max_steps - 1, -1, -1):  # t = max_steps - 1, ..., 0
        cand_r = r + np.where(goal, 0.0, v_r[nxt])
        cand_c = coll + np.where(goal, 0, v_c[nxt])
        if safest:
            best_c = cand_c.min(1, keepdims=True)
            a = np.where(cand_c == best_c, cand_r, -np.inf).argmax(1)
        else:
            a = cand_r.argmax(1)
        rows = np.arange(S)
        new_r, new_c = cand_r[rows, a], cand_c[rows, a]
        if np.array_equal(new_r, v_r) and np.array_equal(new_c, v_c):
            # a fixed point of a deterministic backup: every step before this one repeats it
            # exactly (within S + 1 steps when no cycle earns reward), so stop here
            fixed = a
            break
        rows_left.append(a)
        v_r, v_c = new_r, new_c

    def policy(t: int) -> np.ndarray:
        k = max_steps - 1 - t
        return rows_left[k] if k < len(rows_left) else fixed

    s = world.start_state if start is None else start
    trace, ret, hits, obs = [], 0.0, 0, 0
    for t in range(max_steps):
        a = int(policy(t)[s])
        trace.append((int(s), a))
        sa = s * A + a
        ret += float(r[s, a])
        hits += int(coll[s, a])
        obs += int(world.collision[sa] == 1)
        if goal[s, a]:
            return Episode(ret, t + 1, hits, obs, True, trace)
        s = int(nxt[s, a])
    return Episode(ret, max_steps, hits, obs, False, trace)


# --------------------------------------------------------------------------- cached per world

_CACHE: dict = {}  # (id(world), what, args) -> value, dropped with the world


def _cached(world: World, key: tuple, fn):
    """fn() once per (world, key): worlds are immutable tables, and a sweep's runs on one
    map (one batch, or one launcher process) share the world object."""
    import weakref

    k = (id(world),) + key
    hit = _CACHE.get(k)
    if hit is not None and hit[0]() is world:
        return hit[1]
    if not any(kk[0] == id(world) for kk in _CACHE):
        weakref.finalize(world, _drop, id(world))
    v = fn()
    _CACHE[k] = (weakref.ref(world), v)
    return v


def _drop(wid: int) -> None:
    for k in [k for k in _CACHE if k[0] == wid]:
        _CACHE.pop(k, None)


def q_star_of(world: World, gamma: float) -> np.ndarray:
    """q_star(world, gamma), computed once per (world, gamma); treat it as read-only."""
    q = _cached(world, ("q_star", float(gamma)), lambda: q_star(world, gamma))
    q.flags.writeable = False
    return q


def free_states_of(world: World) -> np.ndarray:
    """free_states(world), computed once per world; read-only."""
    m = _cached(world, ("free",), lambda: free_states(world))
    m.flags.writeable = False
    return m


def yardsticks(world: World, gamma: float, max_steps: int) -> dict:
    """The exact yardsticks of a run from S (docs/model.md §11), once per (world, γ,
    max_steps): the optimal episode (largest undiscounted return) and the safest one
    (fewest collisions, then the largest return), and V*(S) = max_a Q*(S, a)."""
    def compute():
        best = best_episode(world, gamma, max_steps)
        safe = best_episode(world, gamma, max_steps, safest=True)
        q = q_star_of(world, gamma)
        return {"optimal_return": best.ret, "optimal_moves": best.moves,
                "optimal_collisions": best.collisions,
                "safest_return": safe.ret, "safest_collisions": safe.collisions,
                "safest_moves": safe.moves, "v_star_start": float(q[world.start_state].max())}
    return dict(_cached(world, ("yardsticks", float(gamma), int(max_steps)), compute))
