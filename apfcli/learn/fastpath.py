"""Small batches: each agent alone, one move at a time in plain Python (docs/model.md §10).

A numpy call costs about a microsecond however small its array, and a lock-step move of
the batched trainer makes dozens of them: for a handful of agents that is most of the
time. Here every agent runs on its own over Python lists (its Q rows, the world's tables,
its belief), so a move is a few dozen bytecodes. It gives the batched path's bits exactly:

- + - * / and comparisons on Python floats are the IEEE float64 operations numpy does
  element-wise; sums are taken in the same order (the episode sums, the cumulative
  softmax), max and argmax are exact (ties to the lowest index: list.index(max)).
- exp is apfcli/agent/portable_exp.py's: `exp_list` on the row's Python floats runs the
  operations its array `exp` runs, so the same bits (docs/model.md §10.1; math.exp and
  np.exp would depend on the CPU).
- d1 is summed by numpy over the same (rows, 9) array as the batched path builds.
- whatever is rare or unusual (a non-finite logit, a level without a scalar twin) goes
  through the batched code on a one-row batch.

Each level may register a scalar twin (apfcli/agent/levels.py): `(q, s, c) -> (kind,
values, override action or None)` on one agent's Q row (a list), its state and its `ScalarContext`
context, computing exactly what the level function computes for that row. A batch with a
level without a twin runs in lock-step (`eligible` says no).
tests/test_trainer_perf_identity.py checks every twin against its level function.
"""
from __future__ import annotations

import contextlib
import gc
import threading
import weakref

import numpy as np

from ..agent import shell
from ..agent.escape import WaterOne
from ..agent.levels import GREEDY, LEVELS, ScalarContext, StepContext
from ..world.kinematics import N_ACTIONS
from ..world.tables import OBSTACLE, WALL
from .batch import Batch

FAST_MAX = 8  # batches up to this many agents run here: faster than lock-step below ~16
PIECE = 1 << 16  # values per ndarray.tolist call (as_list)


# --------------------------------------------------------------------------- the loop

def eligible(batch: Batch) -> bool:
    """Small batches of levels with a twin; shaped learning (pbrs) always runs batched."""
    return (batch.B <= FAST_MAX and batch.shaping_q is None
            and all(LEVELS[name].twin is not None for name in set(batch.levels.tolist())))


def as_list(a: np.ndarray) -> list:
    """a.tolist(), a block of rows at a time: the same list, but a signal waits for one
    block, not for a whole table of millions of values (one C call; apfcli/run/signals.py)."""
    rows = max(1, PIECE // max(1, a[0].size)) if len(a) else 1
    if len(a) <= rows:
        return a.tolist()
    out: list = []
    for i in range(0, len(a), rows):
        out += a[i:i + rows].tolist()
    return out


def as_rows(a: np.ndarray) -> list:
    """as_list of a 2-D table that is only read, its rows as tuples. The garbage collector
    stops tracking a tuple of numbers when a collection of its generation first meets it
    (here, after each block), so millions of rows cost the collections nothing; as lists
    each full collection would walk them, a pause of up to a second on a large map."""
    out: list = []
    rows = max(1, PIECE // max(1, a.shape[1]))
    for i in range(0, len(a), rows):
        out += map(tuple, a[i:i + rows].tolist())
        gc.collect(0)
    return out


def _as_int(words: np.ndarray) -> list:
    """(n, words) uint64 bitmasks -> n Python ints."""
    out = [0] * len(words)
    for w in range(words.shape[1]):
        col = as_list(words[:, w])
        out = [o | (x << (64 * w)) for o, x in zip(out, col)]
    return out


class _Tables:
    """The world's tables over sa = s*9 + a as Python lists, built once per world."""

    def __init__(self, world, belief):
        obs, wall = world.collision == OBSTACLE, world.collision == WALL
        ev = np.stack([obs, wall, world.overshoot, np.where(obs, world.speed, 0.0),
                       np.where(wall, world.speed, 0.0)], 1)
        has = ev.any(1)
        self.events = [None] * len(ev)  # (obstacle hit, wall hit, overshoot, speeds) or None
        for i, row in zip(as_list(np.flatnonzero(has)), as_rows(ev[has])):
            self.events[i] = row
        self.next, self.goal = as_list(world.next_state), as_list(world.goal)
        self.sense, self.sense_at = _as_int(world.sense), _as_int(world.sense_at)
        self.pot_table, self.pred_pos = as_list(belief.pot_action_table), as_rows(belief.pred_pos)
        self._by_gamma: dict = {}
        self._world = weakref.ref(world)

    def of_gamma(self, gamma: float):
        """(reward, discount) lists for discount factor gamma."""
        v = self._by_gamma.get(gamma)
        if v is None:
            w = self._world()
            v = self._by_gamma[gamma] = (as_list(w.reward(gamma)), as_list(w.discount(gamma)))
        return v


_TABLES: dict = {}  # id(world) -> _Tables, dropped with the world


def _tables(world, belief) -> _Tables:
    tab = _TABLES.get(id(world))
    if tab is None or tab._world() is not world:
        tab = _TABLES[id(world)] = _Tables(world, belief)
        weakref.finalize(world, _TABLES.pop, id(world), None)
    return tab


def train_each(run: Batch, progress=None, should_stop=None) -> None:
    """Train every agent of the batch alone, filling its Q, records, d1 and d(Q, Q*)."""
    with _no_gc_pauses():
        tables = _tables(run.world, run.belief)
        done = [0]
        for b in range(run.B):
            _train_one(run, b, tables, done, progress, should_stop)


_GC = {"depth": 0, "was": True, "lock": threading.Lock()}  # _no_gc_pauses, nested or in threads


@contextlib.contextmanager
def _no_gc_pauses():
    """Python's cyclic garbage collector off while the tables are built and the agents
    train: on a large map they are millions of rows, and a collection that walks them
    all is one C call of up to a second, in which a signal waits (apfcli/run/signals.py);
    nothing here makes reference cycles. After it, what was made meanwhile joins the
    oldest generation without being walked (freeze/unfreeze): no young collection walks
    the world's tables, and the oldest one meets few tracked objects (as_rows). The
    collector is on again as before when the last such block (of any thread) ends."""
    with _GC["lock"]:
        if _GC["depth"] == 0:
            _GC["was"] = gc.isenabled()
            gc.disable()
        _GC["depth"] += 1
    try:
        yield
    finally:
        with _GC["lock"]:
            _GC["depth"] -= 1
            if _GC["depth"] == 0:
                gc.freeze()
                gc.unfreeze()
                if _GC["was"]:
                    gc.enable()


def _train_one(run, b, tables: _Tables, done_eps, progress, should_stop) -> None:
    spec, shared, belief = run.agents[b], run.shared, run.belief
    S, A, P = run.S, run.A, run.P
    twin, level = LEVELS[spec.level].twin, LEVELS[spec.level].choose
    c = ScalarContext(spec, P, tables.pot_table, tables.pred_pos)
    sense_at, NEXT, GOAL, EVENTS, SENSE = (tables.sense_at, tables.next, tables.goal,
                                           tables.events, tables.sense)
    REWARD, DISC = tables.of_gamma(spec.gamma)
    everything = (1 << (64 * belief.known.shape[1])) - 1
    bid = np.array([b])

    water, view = run.water, run.view  # view: the belief, or its filled view (escape)

    def relist():  # the lists the twins read
        c.ptable, c.pnorm, c.pstar = (view.ptable[b].tolist(), view.pnorm[b].tolist(),
                                      view.pstar[b].tolist())
        if wone is not None:
            wone.relist()

    def refresh():  # after the belief changed
        if water is not None:
            water.refresh(bid)
        relist()
        return everything & ~_as_int(belief.known[b:b + 1])[0]

    def discover(new_bits: int) -> int:
        w = belief.known.shape[1]
        arr = np.array([[(new_bits >> (64 * i)) & (2 ** 64 - 1) for i in range(w)]], np.uint64)
        belief.sense(bid, arr)
        return refresh()

    def batched_choice(q, s, u0, u1, eps):  # one-row batch: the level function itself
        par = {k: v[b:b + 1] for k, v in run.par.items()}
        ctx = StepContext(view, bid, np.array([s]), par)
        a, fired = shell.choose(level(np.array([q]), ctx), np.array([u0]), np.array([u1]),
                                np.array([eps]), ctx)
        return int(a[0]), fired is not None and bool(fired[0])

    Qb = as_list(run.Q[b])
    prev = run.Q[b].copy()  # Q after the last ε = 0 episode, for d1 (Eq. 6)
    dirty: set[int] = set()
    d1 = run.d1[b]
    n_evals = 0
    alpha = float(spec.alpha)
    eps_row = as_list(run.eps_tab[b])
    rng = run.rng_u[b]
    chunk = 1024  # uniforms per refill; the stream is the same whatever the chunk
    U, ptr = [], 0
    max_steps, eval_every, n_act = shared.max_steps, shared.eval_every, N_ACTIONS
    rows_out = []
    wone = None
    unk = refresh()
    wone = WaterOne(water, b, c) if water is not None else None
    esc_out, fill = [], water.spec.fill if water is not None else 0.0

    for episode in range(spec.episodes):
        s = run.start_state(b, episode)
        if wone is not None:  # escape (docs/model.md §6.12): drain or empty, then count
            if episode and water.new_episode(b):
                relist()
            n_det = added = 0.0
            came = -1  # the cell the last move started from
        if sense_at[s % P] & unk:
            unk = discover(sense_at[s % P])
        eps = eps_row[episode]
        R = ob = wa = ov = osp = wsp = iv = 0.0
        reached = 0.0
        t = 0
        while t < max_steps:
            if ptr == len(U):
                U, ptr = rng.random((chunk, 2)).tolist(), 0
            u0, u1 = U[ptr]
            ptr += 1
            qrow = Qb[s]
            if wone is not None:
                pos = s % P
                if wone.step(s, pos, came):
                    n_det += 1.0
                    added += fill
                came = pos
            kind, v, over = twin(qrow, s, c)
            if over is not None:
                a = over
                iv += 1.0
            elif u0 < eps:
                a = int(u1 * n_act)
            elif kind is GREEDY:
                a = v.index(max(v))
            else:
                a = shell.sample_softmax_one(v, u1, s, c)
                if a is None:
                    a, fired = batched_choice(qrow, s, u0, u1, eps)
                    iv += 1.0 if fired else 0.0
            sa = s * A + a
            s2, r, g = NEXT[sa], REWARD[sa], GOAL[sa]
            # SMDP Q-update (Eq. 2): no bootstrap at the goal; a time limit still bootstraps
            target = r if g else r + DISC[sa] * max(Qb[s2])
            q_sa = qrow[a]
            qrow[a] = q_sa + alpha * (target - q_sa)
            dirty.add(s)
            R += r
            e = EVENTS[sa]
            if e is not None:
                ob += e[0]
                wa += e[1]
                ov += e[2]
                osp += e[3]
                wsp += e[4]
            if SENSE[sa] & unk:
                unk = discover(SENSE[sa])
            s = s2
            t += 1
            if g:
                reached = 1.0
                break
        rows_out.append((R, reached, float(t), ob, wa, ov, iv,
                         osp / max(ob, 1.0), wsp / max(wa, 1.0), eps))
        if wone is not None:
            esc_out.append((n_det, added))
        if (episode + 1) % eval_every == 0:  # d1 (Eq. 6) over the rows changed since
            rows = np.array(sorted(dirty), np.int64)
            q = np.array([Qb[i] for i in as_list(rows)], float).reshape(-1, A)
            if n_evals > 0:
                d1.append(float(np.abs(q - prev.take(rows, 0)).sum() / (S * A)))
            prev[rows] = q
            dirty.clear()
            n_evals += 1
            run.track_qstar(b, rows, q)
        done_eps[0] += 1
        if progress is not None and done_eps[0] % 16 == 0:
            progress(done_eps[0], run.total_eps)
        if should_stop is not None and should_stop():
            raise KeyboardInterrupt
    rows = max(1, PIECE // A)
    for i in range(0, S, rows):  # a block at a time, as as_list
        run.Q[b, i:i + rows] = Qb[i:i + rows]
    if rows_out:
        run.records[b, :len(rows_out)] = np.array(rows_out)
    if esc_out:
        run.escape_rec[b, :len(esc_out)] = np.array(esc_out)
    run.n_evals[b] = n_evals
    run.dirty[b] = False
    run.dirty[b, list(dirty)] = True
