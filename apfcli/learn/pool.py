"""The training pool: agents of any jobs, maps and settings in one full-width lock-step
batch (docs/model.md §10; docs/performance.md, "The training pool").

A lock-step batch costs a fixed number of numpy calls per move however many agents it
moves, so it is cheap per agent-move only while it is wide. A batch of one job starts at
its seeds and shrinks as they finish, and its last steps move a few slow agents at a
high cost each. The pool keeps the batch wide: it has `width` slots, every slot holds one
agent of any map, level and Shared settings (each with its own fused world tables,
spec, streams, ε series, records, Q rows, belief and yardstick Q*: apfcli/learn/batch.py),
and when an agent has run all its episodes its slot takes the next agent of the queue at
the next move (`_Pool.refill`), until the queue runs dry. The queue holds the agents
longest first (`expected_moves`), so that the last agents, which run in a batch that
shrinks, are the short ones; a caller may cut it into blocks (PoolAgent.block), each
longest first, so that its units finish block by block. The loop is lockstep.py's own (a lone batch is a pool that
never refills).

Same bits. An agent's results do not depend on the pool: every per-agent computation is
row-wise and draws only from its own streams (docs/model.md §5.6), an agent that enters
a slot starts as a lone batch's agent does (its Q drawn, its belief and water reset, its
start sensed, the rest of the uniforms chunk drawn from its own Generator), and its
AgentResult (records, Q, d1, d(Q, Q*), P-table, greedy trace, escape records and water)
is built the moment it finishes, from its own rows, so it equals
`train_agents(agent.world, [agent.spec], agent.shared)[0]` but for train_time_s (here the time
from its entering a slot to its finishing). Its greedy trace comes from its level's
greedy choice at every state in one batched call (`greedy_trace`), row-wise like the
trace of a batch. Positions in the batch are kept in runs of one level, so that each
level's rows are slices; the order of positions never changes a result.

The caller keeps what on_result hands on: a result holds its Q (S × 9 floats), so a
caller of many agents writes and drops them. Agents of one map should share one World
object: the fused tables, Q* and start cells are built once per World object (and γ).

What cannot mix is partitioned (`class_key`): maps of different sizes or vmax (so S and
the kinematics differ), and escape (one Water spec per pool, with the potential's
`outside` and obstacle value it reads). Each class is one pool, run one after another; a
thesis reproduction or a robustness study (every map 11x11, vmax 3, no escape) is one.
Everything else mixes: levels, specs, γ, max_steps, eval_every, random starts and
regions, the potential's table, merge, prior, outside and goal attraction. Obstacle
bitmasks are padded to the widest map's words. A class of at most FAST_MAX agents trains
each alone on the plain-Python path (train_agents(), the same bits).

Memory: `pool_width` is the widest pool whose slots (Q, d1's previous values, records,
ε series, beliefs), fused tables and Q* for every (map, γ) fit the budget (half the RAM
unless given), at most WIDTH_MAX; a pool never grows beyond its width.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..agent import shell
from ..agent.levels import LEVELS, StepContext
from ..machine import physical_memory
from ..world.kinematics import N_ACTIONS
from ..world.tables import World
from . import fastpath
from .batch import Batch, world_words
from .lockstep import CHUNK, train_lockstep
from .records import FIELDS, AgentResult
from .snapshots import COPY_MAX_BYTES
from .spec import AgentSpec, Shared
from .trainer import train_agents

WIDTH_MAX = 1024  # wider gains little: a move's cost is then mostly the gathers themselves
BASE_BYTES = 160 * 2**20  # Python, numpy and the caller's own (as apfcli/run/limits.py counts)


@dataclass(frozen=True)
class PoolAgent:
    """One agent of a pool: the caller's `key` (handed back with its result), its world
    (many agents may share one World object), its spec and its batch settings. `block`:
    agents of a lower block enter the pool first (apfcli/run/feed.py, Feed's blocks), longest
    first within a block; it changes when an agent trains, never its results."""

    key: Hashable
    world: World
    spec: AgentSpec
    shared: Shared
    block: int = 0


def queue_order(agent: PoolAgent) -> tuple:
    """The pool's queue order: by block, longest first within a block."""
    return (agent.block, -expected_moves(agent))


@dataclass
class PoolStats:
    """What a pool did (for tests and the benchmark): per class of agents that mix."""

    width: list = field(default_factory=list)  # each pool's width
    steps: int = 0  # lock-step iterations, all pools
    moves: int = 0  # agent-moves, all pools
    loaded: int = 0  # agents that entered a slot (the fast path's not counted)
    refills: list = field(default_factory=list)  # active slots after each refill, queue not dry
    dry_step: list = field(default_factory=list)  # each pool's step at which its queue ran dry

    @property
    def occupancy(self) -> float:
        """Mean agents per lock-step iteration."""
        return self.moves / self.steps if self.steps else 0.0


def expected_moves(agent: PoolAgent) -> float:
    """Cost estimate (agent-moves) used to queue longest first and for progress totals:
    episodes × max_steps × the share of max_steps an episode takes on average, by level
    (setup 1, 2500 episodes: about 0.45 for levels 1 and 3b at τ = 5; softmax levels grow
    with τ, 3c's episodes mostly run out of time)."""
    a = agent.spec
    level = a.level
    if level == "3c":
        share = 1.0
    elif level in LEVELS and "tau" in LEVELS[level].params:
        share = min(1.0, 0.35 + a.tau / 30.0)
    else:
        share = 0.5
    return float(a.episodes) * agent.shared.max_steps * share


def class_key(agent: PoolAgent) -> tuple:
    """Agents with the same key can share one pool: the map's size and vmax, and escape
    with the settings its Water reads."""
    g, sh = agent.world.grid, agent.shared
    esc = None if sh.escape is None else (sh.escape, sh.outside, float(sh.table[0]))
    return (g.width, g.height, agent.world.kin.vmax, esc)


def _pairs(agents: Sequence[PoolAgent]) -> dict:
    """The distinct (world, γ) pairs: (id(world), γ) -> world."""
    return {(id(a.world), float(a.spec.gamma)): a.world for a in agents}


def slot_bytes(agents: Sequence[PoolAgent], width: int) -> float:
    """Bytes one slot of a pool of these agents takes: Q and d1's previous values, V,
    dirty rows, the beliefs (and water), records, ε series, d(Q, Q*) rows, the uniforms."""
    w = agents[0].world
    S, P = w.n_states, w.n_pos
    SA = S * N_ACTIONS
    episodes = max(a.spec.episodes for a in agents)
    snap = SA * 8 if width * SA * 8 <= COPY_MAX_BYTES else SA * 8 + S * 4
    belief = 3 * P * 8 + S + 16 * max(world_words(a.world) for a in agents)
    water = (3 * P * 8 + S + episodes * 16) if agents[0].shared.escape is not None else 0
    records = episodes * (len(FIELDS) + 1) * 8
    return (SA * 8 + snap + S * (8 + 1 + 8) + belief + water + records
            + CHUNK * 2 * 8 * 4 + 4096)


def fixed_bytes(agents: Sequence[PoolAgent]) -> float:
    """Bytes a pool takes whatever its width: the process, the fused tables and Q* of
    every (map, γ), the start cells and free states of every map."""
    words = max(world_words(a.world) for a in agents)
    SA = agents[0].world.n_states * N_ACTIONS
    pairs = len(_pairs(agents))
    blocks = 1 << max(pairs - 1, 0).bit_length()  # the tables grow by doubling
    maps = len({id(a.world) for a in agents})
    return (BASE_BYTES + blocks * SA * 8 * (len(FIELDS) + 3 + words)
            + pairs * SA * 8 + maps * SA * 2)


def pool_width(agents: Sequence[PoolAgent], budget_bytes: float | None = None) -> int:
    """The target width: as wide as the memory budget allows (None: half of this
    machine's RAM, as limits.memory_gb's default), at most WIDTH_MAX and the agents'
    number; at least 1. Agents that do not mix (class_key) are sized by their class."""
    if not agents:
        return 1
    if budget_bytes is None:
        ram = physical_memory()
        budget_bytes = ram / 2 if ram else 8 * 2**30
    widths = []
    for group in _classes(agents).values():
        top = min(WIDTH_MAX, len(group))
        free = budget_bytes - fixed_bytes(group)
        width = int(max(free, 0) // slot_bytes(group, top))
        if width < top:  # d1's previous values may be cheaper narrower: recount
            width = int(max(free, 0) // slot_bytes(group, max(width, 1)))
        widths.append(max(1, min(top, width)))
    return min(widths)


def _classes(agents: Sequence[PoolAgent]) -> dict:
    out: dict = {}
    for _i, a in enumerate(agents):
        out.setdefault(class_key(a), []).append(a)
    return out


def greedy_trace(world: World, batch: Batch, b: int, max_steps: int) -> list:
    """traces.greedy_traces for the agent in slot b alone: its final policy's greedy action
    at every state at once (one batched call of its level over all S rows: row-wise, so the
    same actions as a row at a time), then the moves from S by those actions."""
    S = world.n_states
    ids, s = np.full(S, b, np.int64), np.arange(S)
    ctx = StepContext(batch.view, ids, s, {k: np.full(S, v[b]) for k, v in batch.par.items()})
    choice = LEVELS[batch.levels[b]].choose(batch.Q[b], ctx)
    policy, _ = shell.act(choice, np.zeros((S, 2)), np.zeros(S), ctx, greedy=True)
    policy = policy.tolist()
    nxt, goal = world.next_state, world.goal
    out, st = [], world.start_state
    for _ in range(max_steps):
        a = policy[st]
        out.append((st, a))
        sa = st * N_ACTIONS + a
        if goal[sa]:
            break
        st = int(nxt[sa])
    return out


class _Pool(Batch):
    """A Batch whose free slots take the next agents of a queue (longest first)."""

    def start(self, queue: list, on_result, stats: PoolStats, moves_before: int,
              totals: list) -> None:
        self.queue, self.on_result, self.stats = queue, on_result, stats
        self.moves_before, self.totals = moves_before, totals  # totals: [expected total]
        self.entered = [0.0] * self.B
        self.keys: list = [None] * self.B
        self.expected = [0.0] * self.B
        self.dry = False
        for b in range(min(self.B, len(queue))):
            self._enter(b)

    def _enter(self, b: int) -> None:
        agent = self.queue.pop()
        self.load(b, agent.world, agent.spec, agent.shared)
        self.keys[b], self.entered[b] = agent.key, time.perf_counter()
        self.expected[b] = expected_moves(agent)
        self.stats.loaded += 1

    def refill(self, slots: np.ndarray, step: int) -> np.ndarray:
        got = np.zeros(len(slots), bool)
        for i, b in enumerate(slots.tolist()):
            self._hand_on(b)
            self.unload(b)
            if self.queue:
                self._enter(b)
                got[i] = True
            elif not self.dry:
                self.dry = True
                self.stats.dry_step.append(step)
        if not self.dry:
            self.stats.refills.append(sum(a is not None for a in self.agents))
        return got

    def _hand_on(self, b: int) -> None:
        """Agent b is done: its AgentResult, from its own rows, to on_result now."""
        a, world, shared = self.agents[b], self.worlds[b], self.shareds[b]
        E = a.episodes
        trace = greedy_trace(world, self, b, shared.max_steps)
        water = self.water
        r = AgentResult(a, self.records[b, :E].copy(), np.array(self.d1[b]), self.Q[b].copy(),
                        self.belief.ptable[b].copy(), trace,
                        time.perf_counter() - self.entered[b], shared.max_steps,
                        np.array(self.d_qstar[b]),
                        *((self.escape_rec[b, :E].copy(), water.level[b].copy())
                          if water is not None else ()))
        # the progress total: this agent's estimate replaced by what it took
        self.totals[0] += r.moves - self.expected[b]
        self.on_result(self.keys[b], r)

    def progress_of(self, done_eps: int, moves: int) -> tuple:
        return self.moves_before + moves, self.totals[0]


def train_pool(agents: Sequence[PoolAgent], *,
               on_result: Callable[[Hashable, AgentResult], None],
               width: int | None = None,
               progress: Callable[[float, float], None] | None = None,
               should_stop: Callable[[], bool] | None = None,
               stats: PoolStats | None = None) -> None:
    """Train every agent; on_result(key, result) is called the moment each agent finishes
    (in this thread), so callers write results while the pool trains. `width`: the slots
    at most (None: pool_width; a width beyond pool_width is reduced to it).
    progress(agent-moves done, expected total) now and then; should_stop() -> True
    raises KeyboardInterrupt, and results already handed on stay handed on. `stats`, if
    given, is filled (PoolStats)."""
    stats = stats if stats is not None else PoolStats()
    totals = [sum(expected_moves(a) for a in agents)]
    done = 0
    for group in _classes(agents).values():
        if len(group) <= fastpath.FAST_MAX and _fast(group):
            for a in group:  # a few agents: each alone in plain Python (the same bits)
                r = train_agents(a.world, [a.spec], a.shared, should_stop=should_stop)[0]
                totals[0] += r.moves - expected_moves(a)
                done += r.moves
                on_result(a.key, r)
                if progress is not None:
                    progress(done, totals[0])
            continue
        # an explicit width is an upper bound: never more slots than the memory allows
        w = max(1, min(int(width) if width else WIDTH_MAX, pool_width(group), len(group)))
        # by block, longest first (ties in the given order): the queue is popped from its end
        queue = sorted(group, key=queue_order)[::-1]
        first = group[0]
        pool = _Pool.empty(first.world, first.shared, w,
                           max(a.spec.episodes for a in group),
                           max(world_words(a.world) for a in group),
                           any(LEVELS[a.spec.level].shaped for a in group
                               if a.spec.level in LEVELS))
        for a in group:
            if a.spec.episodes < 1:
                raise ValueError(f"agent {a.key!r}: episodes must be >= 1")
        pool.start(queue, on_result, stats, done, totals)
        stats.width.append(w)
        steps, moves = train_lockstep(pool, progress, should_stop)
        stats.steps += steps
        stats.moves += moves
        done += moves
    if progress is not None:
        progress(done, done)


def _fast(group: Sequence[PoolAgent]) -> bool:
    """Every agent of the group would take the plain-Python path alone."""
    return all(a.spec.level in LEVELS and LEVELS[a.spec.level].twin is not None
               and not LEVELS[a.spec.level].shaped for a in group)
