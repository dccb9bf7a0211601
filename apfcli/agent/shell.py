"""The ε-greedy shell every level runs in (docs/model.md §6.1), and softmax sampling.

`choose` turns a level's Choice into actions: with probability ε a uniformly random action
(among the allowed ones, when a safety layer restricts them), else the greedy action or a
sample of the softmax; an override (level 1's potential action) wins over both. Sampling
compares u·cdf[-1] against the cumulative sum of exp(logit − max): a sequential sum, so a
row gives the same bits alone or inside any batch. exp is apfcli/agent/portable_exp.py's,
built from IEEE-exact operations, so the samples do not depend on the CPU either
(docs/model.md §10.1). `sample_softmax_one` is the same for one agent in plain Python
(the small-batch trainer path).
"""
from __future__ import annotations

from bisect import bisect_left
from itertools import accumulate

import numpy as np

from ..world.kinematics import N_ACTIONS
from .levels import GREEDY, Choice, ScalarContext, StepContext
from .portable_exp import exp, exp_cumsum_list


def softmax_cdf(logits: np.ndarray) -> np.ndarray:
    """Unnormalised cumulative softmax, stable for any finite logits (max subtracted).

    Sampling compares u·cdf[-1] against the cumulative sum: a sequential sum, so every row
    gives the same bits alone or inside any batch.
    """
    z = logits - logits.max(1, keepdims=True)
    c = np.cumsum(exp(z), axis=1)
    if np.isnan(c[:, -1].sum()):  # a NaN anywhere in a row reaches its last sum
        z = np.nan_to_num(z, nan=0.0, neginf=-np.inf)
        c = np.cumsum(exp(z), axis=1)
    return c


def _sample_cdf(c: np.ndarray, u1: np.ndarray) -> np.ndarray:
    """The action whose cumulative interval holds u1·cdf[-1]: (n, 9), (n,) -> (n,)."""
    return np.minimum((c < (u1 * c[:, -1])[:, None]).sum(1), N_ACTIONS - 1)


WIDE = 32  # from this many rows on, sample on the actions-major (9, n) layout (faster)


def _sample_softmax_wide(v: np.ndarray, u1: np.ndarray) -> np.ndarray | None:
    """_sample_cdf(softmax_cdf(v), u1) for rows without NaN, computed actions × agents:
    the same element-wise operations and the same sequential cumulative sum, so the
    same bits, with every operation running along contiguous memory (None on a NaN)."""
    vt = v.T  # (9, n): contiguous if v came actions-major
    e = vt - vt.max(0)
    exp(e, out=e)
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


def sample_softmax(v: np.ndarray, u1: np.ndarray, ctx: StepContext) -> np.ndarray:
    """Sample each row's softmax(v) with its uniform u1 (docs/model.md §6.4), pnet_boost applied
    row by row (Fig. 5.15: the potential action's probability raised by boost·|P_act|)."""
    boost = ctx.boost
    if np.count_nonzero(boost):
        c = softmax_cdf(v)
        b = np.flatnonzero(boost)
        p = np.diff(c[b], axis=1, prepend=0.0) / c[b, -1:]
        p[np.arange(len(b)), ctx.pot_action[b]] += boost[b] * ctx.p_act_norm[b]
        c[b] = np.cumsum(p, axis=1)
        return _sample_cdf(c, u1)
    return sample_plain(v, u1)


def plain_rows(choice: Choice, ctx: StepContext) -> bool:
    """Is `choose` on this choice an argmax or `sample_plain`, then ε's random action, then
    the override — no safety layer, no pnet_boost? Such rows of several levels may be
    chosen together (the trainer does), each with the bits it gets alone."""
    return choice.allowed is None and (choice.kind == GREEDY or not np.count_nonzero(ctx.boost))


def sample_plain(v: np.ndarray, u1: np.ndarray) -> np.ndarray:
    """`sample_softmax` without pnet_boost: row by row, so rows of several levels may be
    sampled in one call (the trainer does) with the bits each gets alone."""
    if len(v) >= WIDE:
        a = _sample_softmax_wide(v, u1)
        if a is not None:
            return a
    return _sample_cdf(softmax_cdf(v), u1)


def act(choice: Choice, u: np.ndarray, eps: np.ndarray, ctx: StepContext, greedy: bool = False):
    """The ε-greedy shell (docs/model.md §6.1): returns (actions (n,), override fired (n,) bool).

    u: (n, 2) uniforms: u[:,0] decides exploration, u[:,1] picks the random action or the
    softmax sample. `greedy=True` (the final-policy trace) takes the mode instead.
    """
    a, fired = choose(choice, u[:, 0], u[:, 1], eps, ctx, greedy=greedy)
    return a, (fired if fired is not None else np.zeros(len(a), bool))


def choose(choice: Choice, u0, u1, eps, ctx: StepContext, greedy: bool = False, random_action=None,
           q_rows=None):
    """`act` on the two uniforms as separate (n,) arrays; `random_action` may bring
    (u1·9) as int, computed ahead; `q_rows=(q, same values row-major)` lets a level that
    acts on q itself take the faster argmax. Returns (actions, override mask or None)."""
    v = choice.values
    allowed = choice.allowed
    if allowed is not None:  # a safety layer: only the allowed actions (docs/model.md §6.8)
        return _choose_allowed(choice, allowed, u0, u1, eps, ctx, greedy)
    if choice.kind == GREEDY or greedy:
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


def _choose_allowed(choice: Choice, allowed, u0, u1, eps, ctx: StepContext, greedy: bool):
    v = np.where(allowed, choice.values, -np.inf)
    if choice.kind == GREEDY or greedy:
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


def sample_softmax_one(v: list, u1: float, s: int, c: ScalarContext) -> int | None:
    """`sample_softmax` for one agent's row (a list), the same bits; None if a logit is not
    finite (the caller then takes the batched code on a one-row batch)."""
    total = sum(v)
    if total - total != 0.0:  # an inf or a NaN (or an overflowing sum)
        return None
    m = max(v)
    cs = exp_cumsum_list(v, m)  # np.cumsum's order
    if c.boost:  # Fig. 5.15, as sample_softmax does per row
        last = cs[-1]
        p = [cs[0] / last] + [(cs[j] - cs[j - 1]) / last for j in range(1, len(cs))]
        pa = c.pot_action(s)
        p[pa] = p[pa] + c.boost * c.pnorm[s % c.P]
        cs = list(accumulate(p))
        x = u1 * cs[-1]
        return min(sum(1 for y in cs if y < x), N_ACTIONS - 1)
    # the number of cumulative sums below u1*c[-1] (sums of exp never decrease)
    return min(bisect_left(cs, u1 * cs[-1]), N_ACTIONS - 1)
