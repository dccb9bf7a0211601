"""The levels of autonomy (SPEC §6; thesis §III.B, §5.2.1, Fig. 7).

A level is one small function `(q, ctx) -> Choice`: from the Q-rows of the agents at their
current states and what each agent knows (its P-table belief, via `ctx`), it says what the
ε-greedy shell (`act`) should act on — scores to maximise or logits to sample — and,
optionally, an override. Adding a level means adding one function here and one YAML file
in conf/level/. Every array has the batch axis first: q: (n, 9), ctx.kappa: (n,).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

N_ACTIONS = 9


@dataclass
class Choice:
    kind: str  # "greedy": ε-greedy on values | "softmax": sample softmax(values)
    values: np.ndarray  # (n, 9) scores or logits
    override: Optional[np.ndarray] = None  # (n,) bool: take `override_action` instead
    override_action: Optional[np.ndarray] = None  # (n,) int
    # (n, 9) bool, a safety layer's actions left (SPEC §6 shield): the greedy choice, the
    # softmax and ε's random action all range over these only (each row has one at least)
    allowed: Optional[np.ndarray] = None
    intervened: Optional[np.ndarray] = None  # (n,) bool: counted as an intervention


class Ctx:
    """What the agents know at this step (SPEC §4.2), gathered lazily from their belief.

    `p_here`: P-table at the agent's cell; `p_pred`: P-table at the cell its own dynamics
    predict for each action; `pot_action`/`p_act_norm`: the potential action and |P_act|.
    A caller that already has them may pass `rows` (= ids*S + s: `pot_action` then comes
    from one gather of the belief's per-state table) and `pos` (= s % P); same values.
    """

    def __init__(self, belief, ids, s, params, rows=None, pos=None):
        self.belief, self.ids, self.s = belief, ids, s
        self.kappa, self.q, self.tau = params["kappa"], params["q"], params["tau"]
        self.boost, self.cutoff = params["pnet_boost"], params["cutoff"]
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


# --------------------------------------------------------------------------- the levels

def level_1(q, ctx: Ctx) -> Choice:
    """Potential action where P_act ≠ 0 and |P_act| ≥ κ, overriding Q and ε; else ε-greedy."""
    norm = ctx.p_act_norm
    fire = (norm > 0) & (norm >= ctx.kappa)
    return Choice("greedy", q, fire, ctx.pot_action)


def level_2(q, ctx: Ctx) -> Choice:
    """Deterministic Q-shaping (Eq. 3): ε-greedy on Q(s,a) + q·P(ŝ_a); not written into Q."""
    return Choice("greedy", q + ctx.q[:, None] * ctx.p_pred)


def level_3a(q, ctx: Ctx) -> Choice:
    """Softmax on (Q(s,a) + q·P(s)) / τ (Eq. 5). q·P(s) is action-independent: it cancels."""
    return Choice("softmax", (q + (ctx.q * ctx.p_here)[:, None]) / ctx.tau[:, None])


def level_3b(q, ctx: Ctx) -> Choice:
    """Softmax on Q(s,a)/τ + q·P(s) (Eq. 5). q·P(s) is action-independent: it cancels."""
    return Choice("softmax", q / ctx.tau[:, None] + (ctx.q * ctx.p_here)[:, None])


def level_3c(q, ctx: Ctx) -> Choice:
    """Softmax on q·P(s)·Q(s,a)/τ (Eq. 5); uniform where q·P(s) = 0."""
    return Choice("softmax", (ctx.q * ctx.p_here)[:, None] * q / ctx.tau[:, None])


def level_4(q, ctx: Ctx) -> Choice:
    """Plain ε-greedy Q-learning; the potential acts only through the rewards."""
    return Choice("greedy", q)


# ----------------------------------------------------------- beyond the thesis (SPEC §6, §V)

def level_3s(q, ctx: Ctx) -> Choice:
    """Softmax on Q(s,a)/τ + q·P(ŝ_a): the potential of the predicted cell, action-dependent."""
    return Choice("softmax", q / ctx.tau[:, None] + ctx.q[:, None] * ctx.p_pred)


@functools.lru_cache(maxsize=None)
def predicted_paths(width: int, height: int, vmax: int) -> tuple[np.ndarray, np.ndarray]:
    """The cells each move's sub-steps enter by the agent's own kinematics (SPEC §2), from
    every state: (cells (S, 9, vmax) int64, valid (S, 9, vmax) bool), s = k*P + p. A
    sub-step is valid if it is planned (i < n) and inside the grid; a path that leaves the
    grid never comes back (it is a straight line), so outside cells are simply left out.
    Agent-side knowledge only: no map is read."""
    from .world import kinematics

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


def shield_mask(ctx: Ctx) -> np.ndarray:
    """(n, 9) bool: actions whose predicted path enters no cell with P-table <= cutoff."""
    b = ctx.belief
    cells, valid = predicted_paths(b.width, b.height, b.vmax)
    pt = b.ptable[ctx.ids[:, None, None], cells[ctx.s]]  # (n, 9, vmax)
    unsafe = (valid[ctx.s] & (pt <= ctx.cutoff[:, None, None])).any(-1)
    return ~unsafe


def level_shield(q, ctx: Ctx) -> Choice:
    """Fig. 21: remove the actions whose predicted path enters a cell with P <= cutoff, then
    ε-greedy on Q over the rest (exploration uniform among them); if none is left, the
    action whose predicted cell has the highest P (ties: lowest index) is the only one."""
    allowed = shield_mask(ctx)
    removed = ~allowed.all(1)
    none = ~allowed.any(1)
    if none.any():
        j = np.flatnonzero(none)
        allowed[j] = False
        allowed[j, ctx.p_pred[j].argmax(1)] = True
    return Choice("greedy", q, allowed=allowed, intervened=removed)


def level_pbrs(q, ctx: Ctx) -> Choice:
    """Level 4's choice; the shaping F = γ^n·q·P(s') − q·P(s) acts in the learning target
    only (trainer: SHAPED levels), never in the reported reward."""
    return Choice("greedy", q)


LEVELS: dict[str, Callable[[np.ndarray, Ctx], Choice]] = {
    "1": level_1, "2": level_2, "3a": level_3a, "3b": level_3b, "3c": level_3c, "4": level_4,
    "3s": level_3s, "shield": level_shield, "pbrs": level_pbrs,
}
SHAPED = {"pbrs"}  # levels whose learning target adds potential-based shaping (trainer)
NEEDS_P_ACT = {"1"}  # levels that read the potential action (besides pnet_boost > 0)


# --------------------------------------------------------------------------- the shell

def softmax_cdf(logits: np.ndarray) -> np.ndarray:
    """Unnormalised cumulative softmax, stable for any finite logits (max subtracted).

    Sampling compares u·cdf[-1] against the cumulative sum: a sequential sum, so every row
    gives the same bits alone or inside any batch.
    """
    z = logits - logits.max(1, keepdims=True)
    c = np.cumsum(np.exp(z), axis=1)
    if np.isnan(c[:, -1].sum()):  # a NaN anywhere in a row reaches its last sum
        z = np.nan_to_num(z, nan=0.0, neginf=-np.inf)
        c = np.cumsum(np.exp(z), axis=1)
    return c


def softmax_probs(logits: np.ndarray) -> np.ndarray:
    c = softmax_cdf(logits)
    return np.diff(c, axis=1, prepend=0.0) / c[:, -1:]


def _sample_cdf(c: np.ndarray, u1: np.ndarray) -> np.ndarray:
    """The action whose cumulative interval holds u1·cdf[-1]: (n, 9), (n,) -> (n,)."""
    return np.minimum((c < (u1 * c[:, -1])[:, None]).sum(1), N_ACTIONS - 1)


_WIDE = 32  # from this many rows on, sample on the actions-major (9, n) layout (faster)


def _sample_softmax_wide(v: np.ndarray, u1: np.ndarray) -> Optional[np.ndarray]:
    """_sample_cdf(softmax_cdf(v), u1) for rows without NaN, computed actions × agents:
    the same element-wise operations and the same sequential cumulative sum, so the
    same bits, with every operation running along contiguous memory (None on a NaN)."""
    vt = v.T  # (9, n): contiguous if v came actions-major
    e = vt - vt.max(0)
    np.exp(e, out=e)
    prev = e[0]
    for cur in e[1:]:  # cumsum: c[j] = c[j-1] + e[j]
        np.add(prev, cur, out=cur)
        prev = cur
    last = e[-1]
    total = last.sum()
    if total != total:
        return None
    n = (e < u1 * last).sum(0)
    return np.minimum(n, N_ACTIONS - 1, out=n)


def sample_softmax(v: np.ndarray, u1: np.ndarray, ctx: Ctx) -> np.ndarray:
    """Sample each row's softmax(v) with its uniform u1 (SPEC §6), pnet_boost applied
    row by row (Fig. 5.15: the potential action's probability raised by boost·|P_act|)."""
    boost = ctx.boost
    if np.count_nonzero(boost):
        c = softmax_cdf(v)
        b = np.flatnonzero(boost)
        p = np.diff(c[b], axis=1, prepend=0.0) / c[b, -1:]
        p[np.arange(len(b)), ctx.pot_action[b]] += boost[b] * ctx.p_act_norm[b]
        c[b] = np.cumsum(p, axis=1)
        return _sample_cdf(c, u1)
    if len(v) >= _WIDE:
        a = _sample_softmax_wide(v, u1)
        if a is not None:
            return a
    return _sample_cdf(softmax_cdf(v), u1)


def act(choice: Choice, u: np.ndarray, eps: np.ndarray, ctx: Ctx, greedy: bool = False):
    """The ε-greedy shell (SPEC §6): returns (actions (n,), override fired (n,) bool).

    u: (n, 2) uniforms: u[:,0] decides exploration, u[:,1] picks the random action or the
    softmax sample. `greedy=True` (the final-policy trace) takes the mode instead.
    """
    a, fired = choose(choice, u[:, 0], u[:, 1], eps, ctx, greedy=greedy)
    return a, (fired if fired is not None else np.zeros(len(a), bool))


def choose(choice: Choice, u0, u1, eps, ctx: Ctx, greedy: bool = False, random_action=None,
           q_rows=None):
    """`act` on the two uniforms as separate (n,) arrays; `random_action` may bring
    (u1·9) as int, computed ahead; `q_rows=(q, same values row-major)` lets a level that
    acts on q itself take the faster argmax. Returns (actions, override mask or None)."""
    v = choice.values
    allowed = choice.allowed
    if allowed is not None:  # a safety layer: only the allowed actions (SPEC §6 shield)
        return _choose_allowed(choice, allowed, u0, u1, eps, ctx, greedy)
    if choice.kind == "greedy" or greedy:
        a = (q_rows[1] if q_rows is not None and v is q_rows[0] else v).argmax(1)
    else:
        a = sample_softmax(v, u1, ctx)
    if not greedy:
        if random_action is None:
            random_action = (u1 * N_ACTIONS).astype(np.int64)
        a = np.where(u0 < eps, random_action, a)
    if choice.override is not None:
        a = np.where(choice.override, choice.override_action, a)
    return a, choice.override


def allowed_random(allowed: np.ndarray, u1: np.ndarray) -> np.ndarray:
    """ε's random action among the allowed ones: the floor(u1·k)-th of the k allowed (in
    index order), so with all nine allowed it is floor(u1·9), the unshielded action."""
    k = allowed.sum(1)
    j = np.minimum((u1 * k).astype(np.int64), k - 1)
    return (np.cumsum(allowed, 1) <= j[:, None]).sum(1)


def _choose_allowed(choice: Choice, allowed, u0, u1, eps, ctx: Ctx, greedy: bool):
    v = np.where(allowed, choice.values, -np.inf)
    if choice.kind == "greedy" or greedy:
        a = v.argmax(1)
    else:
        a = sample_softmax(v, u1, ctx)
    if not greedy:
        a = np.where(u0 < eps, allowed_random(allowed, u1), a)
    fired = choice.override
    if fired is not None:
        a = np.where(fired, choice.override_action, a)
    if choice.intervened is not None:
        fired = choice.intervened if fired is None else fired | choice.intervened
    return a, fired
