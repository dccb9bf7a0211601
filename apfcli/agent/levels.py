"""The levels of autonomy (docs/model.md §6; thesis §III.B, §5.2.1, Fig. 7) and their registry.

A level is one small function `(q, ctx) -> Choice`: from the Q rows of the agents at their
current states and what each agent knows (its P-table belief, via `ctx`), it says what the
ε-greedy shell (apfcli/agent/shell.py) should act on — scores to maximise or logits to
sample — and, optionally, an override or the actions a safety layer leaves.

Each level registers itself with `@level(name, ...)`: its scalar twin (the same decision
for one agent in plain Python, used by the small-batch trainer path; None: always batched),
whether its learning target is shaped, and the config keys that tell its variants apart in
a report. Validation, the trainer, the reports and the beyond-the-thesis comparison all read
`LEVELS`; adding a level is one function here and one YAML file in conf/level/
(docs/contributing.md). Every array has the batch axis first: q: (n, 9), ctx.kappa: (n,).
"""
from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..registry import Registry
from ..world.kinematics import N_ACTIONS, kinematics

GREEDY, SOFTMAX = "greedy", "softmax"


@dataclass
class Choice:
    """What the shell acts on for n agents (docs/model.md §6.1)."""

    kind: str  # "greedy": ε-greedy on values | "softmax": sample softmax(values)
    values: np.ndarray  # (n, 9) scores or logits
    override: np.ndarray | None = None  # (n,) bool: take `override_action` instead
    override_action: np.ndarray | None = None  # (n,) int
    # (n, 9) bool, a safety layer's actions left (docs/model.md §6.8): the greedy choice, the
    # softmax and ε's random action all range over these only (each row has one at least)
    allowed: np.ndarray | None = None
    intervened: np.ndarray | None = None  # (n,) bool: counted as an intervention


class StepContext:
    """What the agents know at this step (docs/model.md §4.2), gathered lazily from their belief.

    `p_here`: P-table at the agent's cell; `p_pred`: P-table at the cell its own dynamics
    predict for each action; `pot_action`/`p_act_norm`: the potential action and |P_act|.
    A caller that already has them may pass `rows` (= ids*S + s: `pot_action` then comes
    from one gather of the belief's per-state table) and `pos` (= s % P); same values.
    Every per-agent parameter (name -> (n,)) is an attribute: ctx.kappa, ctx.q, ctx.tau,
    ctx.cutoff, and any level setting added to AgentSpec; ctx.boost is pnet_boost.
    """

    def __init__(self, belief, ids, s, params, rows=None, pos=None):
        self.__dict__.update(params)
        self.belief, self.ids, self.s = belief, ids, s
        self.boost = params["pnet_boost"]
        self.rows = rows
        self._cache: dict = {} if pos is None else {"pos": pos}

    def _get(self, key, fn):
        v = self._cache.get(key)
        if v is None:
            v = self._cache[key] = fn()
        return v

    @property
    def pos(self) -> np.ndarray:
        return self._get("pos", lambda: self.s % self.belief.n_pos)

    @property
    def cells(self) -> np.ndarray:
        """Flat index ids*P + pos into the belief's (B, P) tables."""
        return self._get("cells", lambda: self.ids * self.belief.n_pos + self.pos)

    @property
    def p_here(self) -> np.ndarray:
        return self._get("p_here", lambda: self.belief.ptable.reshape(-1).take(self.cells))

    @property
    def p_pred(self) -> np.ndarray:
        return self._get("p_pred", lambda: self.belief.ptable[self.ids[:, None],
                                                                 self.belief.pred_pos[self.s]])

    @property
    def p_act_norm(self) -> np.ndarray:
        return self._get("p_act_norm", lambda: self.belief.pnorm.reshape(-1).take(self.cells))

    @property
    def pot_action(self) -> np.ndarray:
        v = self._cache.get("pot_action")
        if v is None:
            if self.rows is not None:
                v = self.belief.per_state("pot_action").take(self.rows)
            else:
                v = self.belief.pot_action_table[self.belief.pstar[self.ids, self.pos],
                                                 self.s // self.belief.n_pos]
            self._cache["pot_action"] = v
        return v


# --------------------------------------------------------------------------- the registry

@dataclass(frozen=True)
class Level:
    """A registered level: its choice function and what the rest of apf needs to know."""

    name: str
    choose: Callable[[np.ndarray, StepContext], Choice]
    twin: Callable | None = None  # (q row, s, ScalarContext) -> (kind, values, override or None)
    shaped: bool = False  # the learning target adds potential-based shaping (trainer)
    params: tuple[str, ...] = ()  # config keys that tell its variants apart (report labels)
    always_label: bool = False  # labels always show params (else only where a sweep varies them)
    thesis: bool = True  # a level of the thesis (False: beyond it, docs/model.md §6.7–§6.9)
    reads: tuple[str, ...] | None = None  # the config keys it reads (None: its params)

    @property
    def settings(self) -> tuple[str, ...]:
        """The config keys this level reads (`apf --list levels`, the README's key table)."""
        return self.params if self.reads is None else self.reads

    @property
    def summary(self) -> str:
        return (self.choose.__doc__ or "").strip().splitlines()[0]


# in registration order: the order of every table and report
LEVELS: Registry[Level] = Registry("level", columns=("settings", "shaped", "thesis", "summary"))


def level(name: str, *, twin: Callable | None = None, shaped: bool = False,
          params: tuple[str, ...] = (), always_label: bool = False, thesis: bool = True,
          reads: tuple[str, ...] | None = None):
    """Register the decorated `(q, ctx) -> Choice` function as level `name`."""
    def register(fn):
        LEVELS.add(name, Level(name, fn, twin, shaped, tuple(params), always_label, thesis,
                               None if reads is None else tuple(reads)))
        return fn
    return register


def shaped_levels() -> tuple[str, ...]:
    """The levels whose learning target adds potential-based shaping (docs/model.md §6.9)."""
    return tuple(n for n, lv in LEVELS.items() if lv.shaped)


def order(name: str) -> int:
    """A level's rank in tables (registration order; unknown names last)."""
    names = list(LEVELS)
    return names.index(name) if name in names else len(names)


class ScalarContext:
    """One agent's view for the scalar twins: its parameters (floats) and belief (lists).

    The small-batch trainer (apfcli/learn/fastpath.py) fills ptable, pnorm and pstar from
    the agent's Belief row whenever it changes."""

    def __init__(self, spec, P, pot_table, pred_pos):
        for f in dataclasses.fields(spec):  # every per-agent number, as a Python float
            if f.type in (float, "float"):
                setattr(self, f.name, float(getattr(spec, f.name)))
        self.boost = self.pnet_boost
        self.P, self.pot_table, self.pred_pos = P, pot_table, pred_pos
        self.ptable = self.pnorm = self.pstar = None

    def pot_action(self, s: int) -> int:
        """The potential action at state s (from the desired velocity of s's cell)."""
        return self.pot_table[self.pstar[s % self.P]][s // self.P]


# --------------------------------------------------------------------------- the levels
# Each twin computes, for one agent's Q row (a list), exactly what its level computes for
# that row: the same float operations in the same order (tests/test_trainer_perf_identity.py).

def _one_1(q, s, c: ScalarContext):
    norm = c.pnorm[s % c.P]
    if norm > 0 and norm >= c.kappa:
        return GREEDY, q, c.pot_action(s)
    return GREEDY, q, None


@level("1", twin=_one_1, params=("kappa",), always_label=True)
def level_1(q, ctx: StepContext) -> Choice:
    """Potential action where P_act ≠ 0 and |P_act| ≥ κ, overriding Q and ε; else ε-greedy."""
    norm = ctx.p_act_norm
    fire = (norm > 0) & (norm >= ctx.kappa)
    return Choice(GREEDY, q, fire, ctx.pot_action)


def _one_4(q, s, c: ScalarContext):
    return GREEDY, q, None


@level("4", twin=_one_4, params=("kappa",), reads=())  # labelled by κ where a sweep varies it
def level_4(q, ctx: StepContext) -> Choice:
    """Plain ε-greedy Q-learning; the potential acts only through the rewards."""
    return Choice(GREEDY, q)


def _one_2(q, s, c: ScalarContext):
    qq, pt = c.q, c.ptable
    return GREEDY, [x + qq * pt[p] for x, p in zip(q, c.pred_pos[s])], None


@level("2", twin=_one_2, params=("q",))
def level_2(q, ctx: StepContext) -> Choice:
    """Deterministic Q-shaping (Eq. 3): ε-greedy on Q(s,a) + q·P(ŝ_a); not written into Q."""
    return Choice(GREEDY, q + ctx.q[:, None] * ctx.p_pred)


def _one_3a(q, s, c: ScalarContext):
    h, tau = c.q * c.ptable[s % c.P], c.tau
    return SOFTMAX, [(x + h) / tau for x in q], None


@level("3a", twin=_one_3a, params=("tau", "q"))
def level_3a(q, ctx: StepContext) -> Choice:
    """Softmax on (Q(s,a) + q·P(s)) / τ (Eq. 5). q·P(s) is action-independent: it cancels."""
    return Choice(SOFTMAX, (q + (ctx.q * ctx.p_here)[:, None]) / ctx.tau[:, None])


def _one_3b(q, s, c: ScalarContext):
    h, tau = c.q * c.ptable[s % c.P], c.tau
    return SOFTMAX, [x / tau + h for x in q], None


@level("3b", twin=_one_3b, params=("tau", "q"))
def level_3b(q, ctx: StepContext) -> Choice:
    """Softmax on Q(s,a)/τ + q·P(s) (Eq. 5). q·P(s) is action-independent: it cancels."""
    return Choice(SOFTMAX, q / ctx.tau[:, None] + (ctx.q * ctx.p_here)[:, None])


def _one_3c(q, s, c: ScalarContext):
    h, tau = c.q * c.ptable[s % c.P], c.tau
    return SOFTMAX, [h * x / tau for x in q], None


@level("3c", twin=_one_3c, params=("tau", "q"))
def level_3c(q, ctx: StepContext) -> Choice:
    """Softmax on q·P(s)·Q(s,a)/τ (Eq. 5); uniform where q·P(s) = 0."""
    return Choice(SOFTMAX, (ctx.q * ctx.p_here)[:, None] * q / ctx.tau[:, None])


# ------------------------------------------------ beyond the thesis (docs/model.md §6.7–§6.9)

@level("3s", params=("tau", "q"), thesis=False)
def level_3s(q, ctx: StepContext) -> Choice:
    """Softmax on Q(s,a)/τ + q·P(ŝ_a): the potential of the predicted cell, action-dependent."""
    return Choice(SOFTMAX, q / ctx.tau[:, None] + ctx.q[:, None] * ctx.p_pred)


@functools.cache
def predicted_paths(width: int, height: int, vmax: int) -> tuple[np.ndarray, np.ndarray]:
    """The cells each move's sub-steps enter by the agent's own kinematics (docs/model.md
    §2), from every state: (cells (S, 9, vmax) int64, valid (S, 9, vmax) bool), s = k*P + p.
    A sub-step is valid if it is planned (i < n) and inside the grid; a path that leaves the
    grid never comes back (it is a straight line), so outside cells are simply left out.
    Agent-side knowledge only: no map is read."""
    kin = kinematics(vmax)
    P = width * height
    px = (np.arange(P) % width)[None, :, None, None]
    py = (np.arange(P) // width)[None, :, None, None]
    cx = px + kin.offset[:, None, :, :, 0]  # (K, P, 9, vmax)
    cy = py + kin.offset[:, None, :, :, 1]
    planned = np.arange(vmax)[None, None, None, :] < kin.n[:, None, :, None]
    valid = planned & (cx >= 0) & (cx < width) & (cy >= 0) & (cy < height)
    cells = np.where(valid, np.clip(cy, 0, height - 1) * width + np.clip(cx, 0, width - 1), 0)
    S = kin.n_vel * P
    return cells.reshape(S, N_ACTIONS, vmax), valid.reshape(S, N_ACTIONS, vmax)


def shield_mask(ctx: StepContext) -> np.ndarray:
    """(n, 9) bool: actions whose predicted path enters no cell with P-table <= cutoff."""
    b = ctx.belief
    cells, valid = predicted_paths(b.width, b.height, b.vmax)
    pt = b.ptable[ctx.ids[:, None, None], cells[ctx.s]]  # (n, 9, vmax)
    unsafe = (valid[ctx.s] & (pt <= ctx.cutoff[:, None, None])).any(-1)
    return ~unsafe


@level("shield", params=("level.cutoff",), thesis=False)
def level_shield(q, ctx: StepContext) -> Choice:
    """Fig. 21: ε-greedy on Q over the actions whose predicted path avoids P <= cutoff."""
    # if none is left, the action whose predicted cell has the highest P (ties: lowest
    # index) is the only one; exploration is uniform among the allowed actions
    allowed = shield_mask(ctx)
    removed = ~allowed.all(1)
    none = ~allowed.any(1)
    if none.any():
        j = np.flatnonzero(none)
        allowed[j] = False
        allowed[j, ctx.p_pred[j].argmax(1)] = True
    return Choice(GREEDY, q, allowed=allowed, intervened=removed)


@level("pbrs", shaped=True, params=("q",), thesis=False)
def level_pbrs(q, ctx: StepContext) -> Choice:
    """Level 4 with potential-based reward shaping F = γ^n·q·P(s') − q·P(s) in the target only."""
    # the shaping itself is the trainer's (apfcli/learn/lockstep.py: shaping), never in
    # the reported reward
    return Choice(GREEDY, q)


@level("3b_pbrs", shaped=True, params=("tau", "q"), thesis=False)
def level_3b_pbrs(q, ctx: StepContext) -> Choice:
    """Softmax on Q(s,a)/τ + q·P(s), as 3b, with q·P in the learning target as in pbrs.

    docs/model.md §6.11: one way the thesis' 3b could have depended on q."""
    # the choice is 3b's own (q·P(s) cancels in it, docs/model.md §6.4); q acts only
    # through the shaped target, F = γ^n·q·P(s') − q·P(s) (the trainer, as for pbrs)
    return level_3b(q, ctx)
