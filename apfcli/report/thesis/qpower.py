"""The q-spread section's checks of its own strength (issue 26): what Kendall's W over the
thesis' 5 × 6 Table 7.2 could have seen (power), the resampling null without the bootstrap's
shrinkage, and the softmax evaluated as Eq. 7.3 is written — without subtracting the largest
logit — whose underflow (exp below −745 is 0 in float64) would let q act after all."""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

EXP_UNDERFLOW = -745.13  # float64: exp(x) rounds to 0 below this (half the smallest subnormal)
EFFECTS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)  # column-effect SD over the cell noise SD


def w_null(m: int, k: int, reps: int = 20000, seed: int = 0) -> np.ndarray:
    """Kendall's W of m rows × k columns of independent random rankings (reps,)."""
    rng = np.random.default_rng(seed)
    r = rng.random((reps, m, k)).argsort(axis=2).argsort(axis=2) + 1.0
    s = ((r.sum(axis=1) - m * (k + 1) / 2) ** 2).sum(axis=1)
    return 12 * s / (m ** 2 * (k ** 3 - k))


def w_power(m: int, k: int, alpha: float, effects: Sequence[float] = EFFECTS, reps: int = 4000,
            seed: int = 1) -> list[dict[str, float]]:
    """Power of the W test at α on an m × k table whose cells are a column effect plus unit
    noise: the column effects evenly spaced with SD `effect` (in units of a cell's noise SD)."""
    crit = float(np.quantile(w_null(m, k), 1 - alpha))
    rng = np.random.default_rng(seed)
    base = np.linspace(-1, 1, k)
    base = base / base.std(ddof=1)
    out = []
    for e in effects:
        t = e * base[None, None, :] + rng.standard_normal((reps, m, k))
        r = t.argsort(axis=2).argsort(axis=2) + 1.0
        s = ((r.sum(axis=1) - m * (k + 1) / 2) ** 2).sum(axis=1)
        w = 12 * s / (m ** 2 * (k ** 3 - k))
        out.append({"effect": float(e), "power": float(np.mean(w > crit))})
    return out


def effect_for(power: list[dict[str, float]], want: float = 0.8) -> float | None:
    """The smallest effect of the grid with at least `want` power (None if none has)."""
    return next((p["effect"] for p in power if p["power"] >= want), None)


def unshrunk(v: Sequence[float]) -> list[float]:
    """Per-seed values whose spread is inflated by √(n/(n−1)) about their mean, so that
    resampling them with replacement has the unbiased variance (the plain bootstrap of n
    values has (n−1)/n of it)."""
    x = np.asarray([a for a in v if a is not None and math.isfinite(a)], float)
    if len(x) < 2:
        return list(x)
    return list(x.mean() + (x - x.mean()) * math.sqrt(len(x) / (len(x) - 1)))


def naive_softmax_failures(q_values: np.ndarray, p_state: np.ndarray, tau: float,
                           q: float) -> dict[str, float]:
    """3b's softmax exp(Q/τ + q·P(s)) / Σ exp(...) evaluated without subtracting the largest
    logit, over the states (rows of q_values): the share of states where every logit
    underflows (0/0: no distribution at all) and where the distribution differs from the
    exact one (total variation > 1e-3) — the states where q would act after all."""
    logits = q_values / tau + q * p_state[:, None]
    e = np.exp(logits)
    s = e.sum(axis=1)
    none = s == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        naive = e / s[:, None]
    ex = np.exp(logits - logits.max(axis=1, keepdims=True))
    ex /= ex.sum(axis=1, keepdims=True)
    tv = 0.5 * np.abs(naive - ex).sum(axis=1)
    off = none | (tv > 1e-3)
    return {"none": float(none.mean()), "off": float(off.mean())}


def underflow_grid(world, gamma: float, taus: Sequence[float], qs: Sequence[float]) -> dict[str, Any]:
    """naive_softmax_failures on every (τ, q) of a grid, on the map's free states with P(s) =
    the true field Φ at the state's cell (the belief once discovered), for two Q-tables: all
    zeros (the start of a run) and Q* (where learning converges, docs/model.md §11)."""
    from ...world.optimal import free_states_of, q_star_of

    free = free_states_of(world)
    p = np.tile(world.phi, world.kin.n_vel)[free]
    qstar = np.asarray(q_star_of(world, gamma))[free]
    sources = {"Q = 0 (start)": np.zeros_like(qstar), "Q* (converged)": qstar}
    cells = {name: {(float(t), float(qq)): naive_softmax_failures(qv, p, float(t), float(qq))
                    for t in taus for qq in qs} for name, qv in sources.items()}
    return {"cells": cells, "p_min": float(p.min()), "q_range": [float(qstar.min()), float(qstar.max())]}
