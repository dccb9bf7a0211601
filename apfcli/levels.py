"""The levels of autonomy (SPEC §6; thesis §III.B, §5.2.1, Fig. 7).

A level is one small function `(q, ctx) -> Choice`: from the Q-rows of the agents at their
current states and what each agent knows (its P-table belief, via `ctx`), it says what the
ε-greedy shell (`act`) should act on — scores to maximise or logits to sample — and,
optionally, an override. Adding a level means adding one function here and one YAML file
in conf/level/. Every array has the batch axis first: q: (n, 9), ctx.kappa: (n,).
"""
from __future__ import annotations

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


class Ctx:
    """What the agents know at this step (SPEC §4.2), gathered lazily from their belief.

    `p_here`: P-table at the agent's cell; `p_pred`: P-table at the cell its own dynamics
    predict for each action; `pot_action`/`p_act_norm`: the potential action and |P_act|.
    """

    def __init__(self, belief, ids, s, params):
        self.belief, self.ids, self.s = belief, ids, s
        self.kappa, self.q, self.tau = params["kappa"], params["q"], params["tau"]
        self.boost, self.cutoff = params["pnet_boost"], params["cutoff"]
        self._cache: dict = {}

    def _get(self, key, fn):
        v = self._cache.get(key)
        if v is None:
            v = self._cache[key] = fn()
        return v

    @property
    def pos(self) -> np.ndarray:
        return self._get("pos", lambda: self.s % self.belief.n_pos)

    @property
    def p_here(self) -> np.ndarray:
        return self._get("p_here", lambda: self.belief.ptable[self.ids, self.pos])

    @property
    def p_pred(self) -> np.ndarray:
        return self._get("p_pred", lambda: self.belief.ptable[self.ids[:, None],
                                                                 self.belief.pred_pos[self.s]])

    @property
    def p_act_norm(self) -> np.ndarray:
        return self._get("p_act_norm", lambda: self.belief.pnorm[self.ids, self.pos])

    @property
    def pot_action(self) -> np.ndarray:
        return self._get("pot_action", lambda: self.belief.pot_action_table[
            self.belief.pstar[self.ids, self.pos], self.s // self.belief.n_pos])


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


LEVELS: dict[str, Callable[[np.ndarray, Ctx], Choice]] = {
    "1": level_1, "2": level_2, "3a": level_3a, "3b": level_3b, "3c": level_3c, "4": level_4,
}
NEEDS_P_ACT = {"1"}  # levels that read the potential action (besides pnet_boost > 0)


# --------------------------------------------------------------------------- the shell

def softmax_cdf(logits: np.ndarray) -> np.ndarray:
    """Unnormalised cumulative softmax, stable for any finite logits (max subtracted).

    Sampling compares u·cdf[-1] against the cumulative sum: a sequential sum, so every row
    gives the same bits alone or inside any batch.
    """
    z = logits - logits.max(1, keepdims=True)
    z = np.nan_to_num(z, nan=0.0, neginf=-np.inf)
    return np.cumsum(np.exp(z), axis=1)


def softmax_probs(logits: np.ndarray) -> np.ndarray:
    c = softmax_cdf(logits)
    return np.diff(c, axis=1, prepend=0.0) / c[:, -1:]


def act(choice: Choice, u: np.ndarray, eps: np.ndarray, ctx: Ctx, greedy: bool = False):
    """The ε-greedy shell (SPEC §6): returns (actions (n,), override fired (n,) bool).

    u: (n, 2) uniforms: u[:,0] decides exploration, u[:,1] picks the random action or the
    softmax sample. `greedy=True` (the final-policy trace) takes the mode instead.
    """
    v = choice.values
    if choice.kind == "greedy" or greedy:
        a = v.argmax(1)
    else:
        if ctx.boost.any():
            # Fig. 5.15: raise the potential action's probability by pnet_boost*|P_act|
            p = softmax_probs(v)
            p[np.arange(len(p)), ctx.pot_action] += ctx.boost * ctx.p_act_norm
            c = np.cumsum(p, axis=1)
        else:
            c = softmax_cdf(v)
        a = np.minimum((c < u[:, 1:2] * c[:, -1:]).sum(1), N_ACTIONS - 1)
    if not greedy:
        explore = u[:, 0] < eps
        a = np.where(explore, (u[:, 1] * N_ACTIONS).astype(np.int64), a)
    fired = choice.override
    if fired is not None:
        a = np.where(fired, choice.override_action, a)
    else:
        fired = np.zeros(len(a), bool)
    return a, fired
