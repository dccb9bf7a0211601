"""All agents of a batch in lock-step: one move each per iteration, numpy over the batch
(docs/model.md §5, §10).

Episodes run asynchronously — an agent that reaches the goal starts its next episode at
once — and an agent leaves the batch when it has run all its episodes; in the training
pool (pool.py) the batch's `refill` then loads the next queued agent into its slot, which
starts at the next move. This is the one lock-step loop: a lone batch is a pool that never
refills. The per-agent state of the agents still running lives in `Slots` (one row per
active agent, compacted when one finishes for good); what happens when episodes end is
`end_episodes`. Every per-agent setting is read per slot (its world's tables at its
offset, its max_steps, eval_every and random starts), so agents of any map and settings
may step side by side.

Speed (benchmarks/bench.py, docs/performance.md): a move is a few dozen numpy calls, each
over the whole batch. The world's tables are fused so that two gathers read all a move
needs (Batch.tables), beliefs are read from tables kept current when they change (rarely),
episode sums accumulate in record order with one addition, and max_a Q(s', a) is one gather
from a table V of row maxima kept current as Q changes (max is exact: the same bits). The
levels get q as an (n, 9) view of an actions-major (9, n) copy when the batch is wide:
their per-agent broadcasts and the softmax then run along contiguous memory (same values).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, fields

import numpy as np

from ..agent import shell
from ..agent.belief import Belief
from ..agent.levels import GREEDY, LEVELS, StepContext
from ..world import optimal
from ..world.kinematics import N_ACTIONS
from . import snapshots
from .batch import Batch
from .records import COLUMN, FIELDS

CHUNK = 512  # moves of uniforms drawn per refill (any value gives the same streams; a
# Generator call per agent per CHUNK moves: 128 made them ~3% of a move at full width)
_EPS = COLUMN["epsilon"]
_SPEED = slice(COLUMN["obstacle_speed"], COLUMN["wall_speed"] + 1)
_HITS = slice(COLUMN["obstacle_hits"], COLUMN["wall_hits"] + 1)
_MOVES, _INTERVENTIONS = COLUMN["moves"], COLUMN["interventions"]


@functools.cache
def _arange(n: int) -> np.ndarray:
    return np.arange(n)


@dataclass
class Slots:
    """The agents still training, one slot each; every array's first axis follows `ids`."""

    ids: np.ndarray  # (n,) the agent's slot in the batch
    s: np.ndarray  # (n,) current state
    pos: np.ndarray  # (n,) its cell, s % P
    t0: np.ndarray  # (n,) step at which the current episode started
    ep: np.ndarray  # (n,) index of the current episode
    n_eps: np.ndarray  # (n,) episodes to run
    ms: np.ndarray  # (n,) its max_steps
    acc: np.ndarray  # (n, len(FIELDS)) the current episode's sums, and its ε
    alpha: np.ndarray  # (n,) learning rate
    base: np.ndarray  # (n,) row of (agent, state 0) in Q as (B*S, 9)
    base9: np.ndarray  # (n,) base * 9: the same in the flat Q
    gbase: np.ndarray  # (n,) offset of the agent's discount group in the fused tables
    unk: np.ndarray  # (n, words) obstacles not sensed yet, as int64 bits
    shq: np.ndarray | None  # (n,) pbrs shaping gains; None: no shaped agent
    par: dict  # level parameters, name -> (n,)
    groups: list  # [(level function, slots or None for all, its parameters)]
    # escape (docs/model.md §6.12), None without: the cell each slot's last move started
    # from (−1 at an episode's first decision), and its episode's detections and water
    came: np.ndarray | None = None
    esc: np.ndarray | None = None

    @classmethod
    def start(cls, batch: Batch, ids: np.ndarray) -> Slots:
        """The agents in slots `ids`, at the start of their first episode (step 0), in
        runs of one level (`by_level`)."""
        order = by_level(batch.levels[ids])
        ids = ids if order is None else ids[order]
        v = _fresh(batch, ids, 0)
        return cls(ids=ids, **v, base=ids * batch.S, base9=ids * batch.S * N_ACTIONS,
                   unk=np.full((len(ids), batch.words), -1, np.int64),  # (nothing known yet)
                   groups=level_groups(batch.levels[ids], v["par"]))

    def reload(self, j: np.ndarray, batch: Batch, step: int) -> None:
        """Positions j hold new agents (loaded into the same slots): their first episode
        starts at step + 1."""
        for name, val in _fresh(batch, self.ids[j], step + 1).items():
            cur = getattr(self, name)
            if isinstance(cur, dict):
                for k, x in val.items():
                    cur[k][j] = x
            elif cur is not None:
                cur[j] = val

    def keep(self, mask: np.ndarray, levels: np.ndarray) -> None:
        """Keep the positions `mask` (bool, or indices in their new order); `levels`: the
        batch's level names by slot, to regroup them."""
        for f in fields(self):  # every (n, ...) array, shq included when there is one
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                setattr(self, f.name, v[mask])
        self.par = {k: v[mask] for k, v in self.par.items()}
        self.groups = level_groups(levels[self.ids], self.par)

    def sort(self, levels: np.ndarray, uni: Uniforms) -> None:
        """Put the positions in runs of one level again (after new agents came in), so
        that each level's rows are a slice (views, not copies, every move); regroup."""
        order = by_level(levels[self.ids])
        if order is not None:
            self.keep(order, levels)
            uni.keep(order)
        else:
            self.groups = level_groups(levels[self.ids], self.par)


def _fresh(batch: Batch, ids: np.ndarray, t0: int) -> dict:
    """The Slots fields of the agents in slots `ids` at the start of their first episode."""
    n = len(ids)
    s = np.array([batch.start_state(b, 0) for b in ids.tolist()], np.int64)
    acc = np.zeros((n, len(FIELDS)))
    acc[:, _EPS] = batch.eps_tab[ids, 0]
    par = {k: v[ids] for k, v in batch.par.items()}
    water = batch.water is not None
    return dict(s=s, pos=s % batch.P, t0=np.full(n, t0, np.int64), ep=np.zeros(n, np.int64),
                n_eps=batch.n_eps[ids], ms=batch.max_steps[ids], acc=acc,
                alpha=par["alpha"].copy(), gbase=batch.gbase[ids],
                shq=None if batch.shaping_q is None else batch.shaping_q[ids], par=par,
                came=np.full(n, -1, np.int64) if water else None,
                esc=np.zeros((n, 2)) if water else None)


def _sense_start(batch: Batch, sl: Slots, j) -> None:
    """Positions j (all: None) sense around their cell, if it shows them anything `unk`
    says they do not know; with escape, their water follows."""
    ids, pos = (sl.ids, sl.pos) if j is None else (sl.ids[j], sl.pos[j])
    bits = batch.sense_at.take(batch.wbase.take(ids) + pos, 0)
    unk = slice(None) if j is None else j
    if np.count_nonzero(bits & sl.unk[unk]):
        batch.belief.sense(ids, bits.view(np.uint64))
        if batch.water is not None:
            batch.water.refresh(ids)
        sl.unk[unk] = ~batch.belief.known[ids].view(np.int64)


class Uniforms:
    """Each agent's two uniforms per move — u0 (explore?) and u1 (which action, or the
    softmax sample) — drawn CHUNK moves at a time from its own Generator, as (move, slot)
    arrays; the random action of an exploring move, int(u1 · 9), computed ahead."""

    def __init__(self, rngs):
        self.rngs = rngs
        self.ptr = CHUNK
        self.col: np.ndarray | None = None  # buffer columns still in use (None: all)

    def next(self, ids: np.ndarray):
        """This move's (u0, u1, random action) of the slots `ids`, drawing a new chunk when due."""
        if self.ptr == CHUNK:
            u = np.empty((len(ids), CHUNK, 2))
            for j, b in enumerate(ids):
                self.rngs[b].random(out=u[j])
            self.U0, self.U1 = u[:, :, 0].T.copy(), u[:, :, 1].T.copy()
            self.RA = (self.U1 * N_ACTIONS).astype(np.int64)
            self.col, self.ptr = None, 0
        p, col = self.ptr, self.col
        self.ptr += 1
        if col is None:
            return self.U0[p], self.U1[p], self.RA[p]
        return self.U0[p].take(col), self.U1[p].take(col), self.RA[p].take(col)

    def fresh(self, j: np.ndarray, ids: np.ndarray) -> None:
        """Positions j hold new agents (slots ids): the rest of this chunk from their own
        Generators (the same streams as drawing whole chunks from the start)."""
        p = self.ptr
        if p == CHUNK:
            return
        cols = j if self.col is None else self.col[j]
        for c, b in zip(cols.tolist(), ids.tolist()):
            u = self.rngs[b].random((CHUNK - p, 2))
            self.U0[p:, c], self.U1[p:, c] = u[:, 0], u[:, 1]
            self.RA[p:, c] = (u[:, 1] * N_ACTIONS).astype(np.int64)

    def keep(self, mask: np.ndarray) -> None:
        """Keep the buffer columns of the slots left (mask as Slots.keep)."""
        if mask.dtype == bool:
            mask = np.flatnonzero(mask)
        self.col = mask if self.col is None else self.col[mask]


def train_lockstep(batch: Batch, progress=None, should_stop=None) -> tuple[int, int]:
    """Train every agent of `batch`, all in lock-step, refilling slots as `batch.refill`
    says; fills its Q, records, d1, d(Q, Q*). Returns (lock-step iterations, agent-moves)."""
    belief = batch.belief
    water, view = batch.water, batch.view  # view: the belief, or its filled view (escape)
    B, S, A = batch.B, batch.S, batch.A
    Q2, Qf = batch.Q.reshape(B * S, A), batch.Q.reshape(-1)
    dirty = batch.dirty.reshape(-1)
    snaps = snapshots.for_batch(batch.Q)
    # V[b*S + s] = max_a Q[b, s, a], kept current as Q changes
    V = np.empty(B * S)
    loaded = np.array([b for b in range(B) if batch.agents[b] is not None], np.int64)
    for b in loaded.tolist():
        optimal.rowmax(batch.Q[b], out=V[b * S:(b + 1) * S])
    TF, NS = batch.tables()
    single = batch.tabs.blocks == 1  # every offset 0: the gather needs no addition

    sl = Slots.start(batch, loaded)
    _sense_start(batch, sl, None)
    if water is not None:
        water.refresh(sl.ids)
    sl.unk = ~belief.known[sl.ids].view(np.int64)
    uni = Uniforms(batch.rng_u)
    step = 0
    done_eps = moves = 0
    # first step at which some episode hits its max_steps
    deadline = int(sl.ms.min(initial=1)) - 1

    while len(sl.ids):
        n = len(sl.ids)
        u0, u1, ra = uni.next(sl.ids)
        ids, s, acc = sl.ids, sl.s, sl.acc
        rows = sl.base + s
        qrow = Q2.take(rows, 0)  # (n, 9)
        wide = n >= shell.WIDE
        q = qrow.T.copy().T if wide else qrow  # the same, actions-major in memory
        if water is not None:  # test and fill before the choice (docs/model.md §6.12)
            added = water.step(ids, s, sl.pos, sl.came)
            sl.esc[:, 0] += added > 0
            sl.esc[:, 1] += added
            sl.came = sl.pos
        a = _choose(sl, view, q, qrow, rows, u0, u1, ra)

        sa = s * A + a
        gsa = sa if single else sa + sl.gbase
        tf = TF.take(gsa, 0)  # (n, 10): what the move adds to the record
        ns = NS.take(gsa, 0)  # (n, 3 + words): next state, discount bits, its cell, senses
        s2 = ns[:, 0]
        disc = ns[:, 1].view(np.float64)
        done = tf[:, 1]  # goal reached: 1.0 / 0.0
        n_done = np.count_nonzero(done)
        # SMDP Q-update (Eq. 2): no bootstrap at the goal; a time limit still bootstraps
        r = tf[:, 0]
        if sl.shq is not None:  # pbrs: + F in the target only (acc gets tf, the true reward)
            r = r + shaping(view, ids, sl.pos, ns[:, 2], disc, done, sl.shq)
        target = r + disc * V.take(sl.base + s2)
        if n_done:
            target = np.where(done, r, target)
        fi = sl.base9 + sa
        q_sa = Qf.take(fi)
        q_new = q_sa + sl.alpha * (target - q_sa)
        Qf[fi] = q_new
        snaps.changing(dirty, rows, ids, qrow)  # (it may keep the rows as they were: first)
        if wide:  # q: a private actions-major copy of the rows, free to change
            qt = q.T
            qt[a, _arange(n)] = q_new
            V[rows] = qt.max(0)
        else:
            qrow[_arange(n), a] = q_new
            V[rows] = qrow.max(1)
        acc += tf
        seen = ns[:, 3:] & sl.unk
        if np.count_nonzero(seen):
            j = np.flatnonzero(seen.any(1))
            belief.sense(ids[j], ns[j, 3:].view(np.uint64))
            if water is not None:
                water.refresh(ids[j])
            sl.unk[j] = ~belief.known[ids[j]].view(np.int64)
        sl.s, sl.pos = s2, ns[:, 2]

        moves += n
        if n_done or step >= deadline:
            ended = (np.flatnonzero((done != 0) | (acc[:, _MOVES] >= sl.ms))
                     if step >= deadline else np.flatnonzero(done))
            done_eps += len(ended)
            new = end_episodes(batch, sl, uni, ended, step, snaps, V)
            if new:  # new agents: new tables, perhaps an earlier deadline
                TF, NS = batch.tables()
                single = batch.tabs.blocks == 1
            # (a goal only ever moves an agent's own deadline later)
            if len(sl.ids) and (step >= deadline or new):
                deadline = int((sl.t0 + sl.ms).min()) - 1
        step += 1
        if progress is not None and step % 256 == 0:
            progress(*batch.progress_of(done_eps, moves))
        if should_stop is not None and step % 64 == 0 and should_stop():
            raise KeyboardInterrupt
    return step, moves


def _choose(sl: Slots, belief: Belief, q, qrow, rows, u0, u1, ra) -> np.ndarray:
    """Every slot's action by its level in the ε-greedy shell; counts the interventions."""
    if len(sl.groups) == 1:
        fn, _, par_g = sl.groups[0]
        ctx = StepContext(belief, sl.ids, sl.s, par_g, rows=rows, pos=sl.pos)
        a, fired = shell.choose(fn(q, ctx), u0, u1, sl.acc[:, _EPS], ctx, random_action=ra,
                                q_rows=(q, qrow))
        if fired is not None:
            sl.acc[:, _INTERVENTIONS] += fired
        return a
    n = len(sl.ids)
    a = np.empty(n, np.int64)
    eps = sl.acc[:, _EPS]
    soft, overrides = [], []
    own = []  # groups the whole shell acted for on their own (a safety layer, a boost)
    for fn, g, par_g in sl.groups:  # g: a slice (a run of one level) or indices
        ctx = StepContext(belief, sl.ids[g], sl.s[g], par_g, rows=rows[g], pos=sl.pos[g])
        qg = q[g]
        choice = fn(qg, ctx)
        if not shell.plain_rows(choice, ctx):
            own.append(g)
            a[g], fired = shell.choose(choice, u0[g], u1[g], eps[g], ctx, random_action=ra[g])
            if fired is not None:
                sl.acc[g, _INTERVENTIONS] += fired
            continue
        v = choice.values
        if choice.kind == GREEDY:
            a[g] = (qrow[g] if v is qg and isinstance(g, slice) else v).argmax(1)
        else:
            soft.append((g, v))
        if choice.override is not None:
            overrides.append((g, choice.override, choice.override_action))
    if soft:  # every softmax level's rows in one sampling: row-wise, the same bits
        if len(soft) == 1:
            g, v = soft[0]
            a[g] = shell.sample_plain(v, u1[g])
        else:
            k = sum(len(v) for _, v in soft)
            vt = np.empty((N_ACTIONS, k))  # actions-major, as the wide sampling reads it
            at = 0
            for _, v in soft:
                vt[:, at:at + len(v)] = v.T
                at += len(v)
            gs = np.concatenate([_arange(n)[g] for g, _ in soft])
            a[gs] = shell.sample_plain(vt.T, u1.take(gs))
    if own:  # ε's random action for the other groups' rows
        mine = np.ones(n, bool)
        for g in own:
            mine[g] = False
        explore = mine & (u0 < eps)
        a[explore] = ra[explore]
    else:
        a = np.where(u0 < eps, ra, a)
    for g, fired, act in overrides:  # the override wins over both (shell.choose's order)
        a[g] = np.where(fired, act, a[g])
        sl.acc[g, _INTERVENTIONS] += fired
    return a


def end_episodes(batch: Batch, sl: Slots, uni: Uniforms, e: np.ndarray, step: int,
                 snaps, V: np.ndarray) -> bool:
    """Slots `e` ended an episode at `step`: write their records, take d1 after an ε = 0
    episode, start their next episode (a random start if due); an agent that is done
    leaves its slot to the next one `batch.refill` loads (True if any), or the slot is
    dropped."""
    belief, P = batch.belief, batch.P
    ids, ep = sl.ids, sl.ep
    be, ee = ids[e], ep[e]
    rec = sl.acc[e]
    # mean collision speeds, 0 without a hit (then the speed sum is exactly 0.0)
    rec[:, _SPEED] /= np.maximum(rec[:, _HITS], 1)
    batch.records[be, ee] = rec
    water = batch.water
    if water is not None:  # escape: its records; the next episode drains or empties
        batch.escape_rec[be, ee] = sl.esc[e]
        sl.esc[e] = 0.0
        sl.came[e] = -1
    ev = (ee + 1) % batch.eval_every.take(be) == 0  # the ε = 0 evaluation episodes (§5.4)
    if np.count_nonzero(ev):
        for j in e[ev]:
            batch.evaluated(ids[j], snaps)
    ep[e] += 1
    keep = ep < sl.n_eps
    if water is not None:
        for j in e[keep[e]]:
            water.new_episode(int(ids[j]))
    s0 = batch.s0.take(be)
    sl.s[e] = s0
    sl.pos[e] = s0 % P
    sl.t0[e] = step + 1
    sl.acc[e] = 0.0
    sl.acc[e, _EPS] = batch.eps_tab[be, np.minimum(ep[e], batch.eps_tab.shape[1] - 1)]
    rand = batch.random_episodes.take(be)
    random_episodes = bool(np.count_nonzero(rand))
    if random_episodes:
        for j in e[keep[e] & (ep[e] < rand)]:
            sl.s[j] = batch.start_state(ids[j], int(ep[j]))
            sl.pos[j] = sl.s[j] % P
    new = None
    if not keep.all():
        gone = np.flatnonzero(~keep)
        got = batch.refill(ids[gone], step)
        if got.any():  # the next agents, in the same slots: a fresh start in every array
            new = gone[got]
            nb = ids[new]
            for b in nb.tolist():
                snaps.reset(b, batch.Q)
                optimal.rowmax(batch.Q[b], out=V[b * batch.S:(b + 1) * batch.S])
            sl.reload(new, batch, step)
            uni.fresh(new, nb)
            keep[new] = True
            sl.unk[new] = -1  # (nothing known yet: sense all around the start)
            _sense_start(batch, sl, new)
            if water is not None:
                water.refresh(nb)
            sl.unk[new] = ~belief.known[nb].view(np.int64)
            nb_set = nb
        if not keep.all():
            sl.keep(keep, batch.levels)
            uni.keep(keep)
        if new is not None:
            sl.sort(batch.levels, uni)
        e = np.flatnonzero(np.isin(sl.ids, be))
        if new is not None:  # (they sensed at their start above)
            e = e[~np.isin(sl.ids[e], nb_set)]
    if len(e) and random_episodes:  # sense at the new start (S itself was seen at episode 0)
        _sense_start(batch, sl, e)
    return new is not None


def shaping(belief: Belief, ids, pos, pos2, disc, done, gain) -> np.ndarray:
    """Potential-based shaping (Ng, Harada & Russell 1999; docs/model.md §6.9) of one move per
    slot: F = γ^max(n,1)·q·Φ̂(s') − q·Φ̂(s), Φ̂ the agent's P-table as it was when it chose
    the action (before the move's sensing), Φ̂ = 0 at the goal (terminal). (n,) floats."""
    pt = belief.ptable.reshape(-1)
    row = ids * belief.n_pos
    h = gain * pt.take(row + pos)
    h2 = gain * pt.take(row + pos2)
    return np.where(done != 0, -h, disc * h2 - h)


def level_groups(level_names: np.ndarray, par: dict) -> list:
    """[(level function, its positions: a slice where they are one run, else indices, or
    None for all; its parameters)] per level present."""
    names = list(dict.fromkeys(level_names.tolist()))
    if len(names) == 1:
        return [(LEVELS[names[0]].choose, None, par)]
    out = []
    for nm in names:
        g = np.flatnonzero(level_names == nm)
        if g[-1] - g[0] + 1 == len(g):
            g = slice(int(g[0]), int(g[-1]) + 1)
        out.append((LEVELS[nm].choose, g, {k: v[g] for k, v in par.items()}))
    return out


def by_level(level_names: np.ndarray) -> np.ndarray | None:
    """The positions in runs of one level (stable, levels in order of first appearance);
    None if they are so already."""
    names = level_names.tolist()
    rank = {nm: i for i, nm in enumerate(dict.fromkeys(names))}
    code = np.array([rank[nm] for nm in names], np.int64)
    if len(code) < 2 or not (np.diff(code) < 0).any():
        return None
    return np.argsort(code, kind="stable")
