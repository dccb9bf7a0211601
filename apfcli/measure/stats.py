"""Statistics shared by the run metrics and the reports (docs/model.md §7.7).

The Student-t quantiles of the 95% interval of the mean (the interval itself, cut at a
metric's range, is intervals.py), 100-episode block means, rank correlation, and the tests
the thesis comparison decides its claims by: Mann–Whitney's rank test, a paired sign-flip
test, Spearman's ρ with a permutation p-value, Kendall's W, and the spread a row of k-run
means would have by resampling. Plain numpy: nothing here knows what a run is.
"""
from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

BLOCK = 100

# two-sided 95% Student-t quantiles t_{0.975, df}; beyond df = 30 the normal 1.96 is
# within 2% (rliable-style bootstrap intervals come with the report)
_T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201,
         2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074,
         2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def block_means(x: np.ndarray, block: int = BLOCK) -> np.ndarray:
    """Means of consecutive blocks of `block` episodes; a last partial block is its own mean."""
    x = np.asarray(x, float)
    n = len(x)
    edges = np.arange(0, n, block)
    return np.add.reduceat(x, edges) / np.diff(np.r_[edges, n])


def t975(df: int) -> float:
    """The two-sided 95% Student-t quantile for `df` degrees of freedom."""
    return _T975[df - 1] if df <= len(_T975) else 1.96


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation (ties get their average rank); nan if a side is constant."""
    def ranks(v):
        v = np.asarray(v, float)
        order = np.argsort(v, kind="mergesort")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for val in np.unique(v):
            idx = v == val
            r[idx] = r[idx].mean()
        return r
    rx, ry = ranks(x), ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


# --------------------------------------------------------------------------- rank tests
# Exact where the permutation distribution is small enough to enumerate (the 4–8 seeds of a
# thesis comparison always are), else a normal approximation or a Monte-Carlo permutation
# with a fixed generator, so that a p-value is the same on every run.

EXACT_MAX = 200_000  # largest number of permutations enumerated exactly
MC_PERMUTATIONS = 20_000  # Monte-Carlo permutations beyond it (fixed seed)
ALTERNATIVES = ("greater", "less", "two-sided")


def _check_alternative(alternative: str) -> None:
    if alternative not in ALTERNATIVES:
        raise ValueError(f"alternative must be one of {ALTERNATIVES}, not {alternative!r}")


def midranks(v: Sequence[float]) -> np.ndarray:
    """Ranks 1..n of the values, ties sharing their average rank."""
    v = np.asarray(v, float)
    order = np.argsort(v, kind="mergesort")
    r = np.empty(len(v))
    r[order] = np.arange(1, len(v) + 1, dtype=float)
    for val in np.unique(v):
        idx = v == val
        if idx.sum() > 1:
            r[idx] = r[idx].mean()
    return r


def _tail(null: np.ndarray, obs: float, centre: float, alternative: str,
          sampled: bool = False) -> float:
    """P(null ≥ obs), P(null ≤ obs) or P(|null − centre| ≥ |obs − centre|), with a small
    tolerance so that the observed value counts itself despite rounding. A sampled null
    (Monte-Carlo) gives (hits + 1) / (draws + 1), never 0."""
    tol = 1e-9 * max(1.0, abs(obs))
    if alternative == "greater":
        hits = np.count_nonzero(null >= obs - tol)
    elif alternative == "less":
        hits = np.count_nonzero(null <= obs + tol)
    else:
        hits = np.count_nonzero(np.abs(null - centre) >= abs(obs - centre) - tol)
    if sampled:
        return float((hits + 1) / (len(null) + 1))
    return float(hits / len(null))


@functools.lru_cache(maxsize=64)
def _combinations(total: int, n: int) -> np.ndarray:
    """Every choice of n of `total` indices, (C(total, n), n)."""
    return np.array(list(itertools.combinations(range(total), n)), np.int64)


@functools.lru_cache(maxsize=256)
def _rank_sums(r: tuple, n: int) -> np.ndarray:
    """The rank sum of every group of n of these (mid)ranks: Mann–Whitney's exact null."""
    return np.asarray(r)[_combinations(len(r), n)].sum(axis=1)


@functools.lru_cache(maxsize=16)
def _signs(n: int) -> np.ndarray:
    """Every pattern of n signs, (2^n, n)."""
    return 1 - 2 * ((np.arange(2 ** n)[:, None] >> np.arange(n)[None, :]) & 1)


@functools.lru_cache(maxsize=16)
def _permutations(n: int) -> np.ndarray:
    """Every order of n indices, (n!, n)."""
    return np.array(list(itertools.permutations(range(n))), np.int64)


@functools.lru_cache(maxsize=64)
def _shuffles(groups: tuple, n: int) -> np.ndarray:
    """MC_PERMUTATIONS orders of n indices, each permuting only within the groups (tuples of
    indices), from a fixed generator."""
    rng = np.random.default_rng(0)
    perms = np.tile(np.arange(n), (MC_PERMUTATIONS, 1))
    for g in groups:
        g = np.asarray(g)
        perms[:, g] = g[rng.permuted(np.tile(np.arange(len(g)), (MC_PERMUTATIONS, 1)), axis=1)]
    return perms


def mann_whitney(x: Sequence[float], y: Sequence[float],
                 alternative: str = "greater") -> tuple[float, float]:
    """Mann–Whitney U of x against y (pairs with x > y, ties counting ½) and its p-value
    for "x tends to be larger" (greater), smaller (less) or either (two-sided). Exact: every
    split of the pooled midranks into groups of len(x) and len(y), when there are at most
    EXACT_MAX; beyond, the normal approximation with tie and continuity correction.
    (nan, nan) if a group is empty."""
    _check_alternative(alternative)
    x, y = np.asarray(x, float), np.asarray(y, float)
    n, m = len(x), len(y)
    if n == 0 or m == 0:
        return float("nan"), float("nan")
    r = midranks(np.r_[x, y])
    u = float(r[:n].sum() - n * (n + 1) / 2)
    centre = n * m / 2
    if math.comb(n + m, n) <= EXACT_MAX:
        null = _rank_sums(tuple(r), n) - n * (n + 1) / 2
        return u, _tail(null, u, centre, alternative)
    _, counts = np.unique(r, return_counts=True)
    var = n * m / 12 * ((n + m + 1) - float((counts ** 3 - counts).sum()) / ((n + m) * (n + m - 1)))
    if var <= 0:  # every value tied
        return u, 1.0
    sd = math.sqrt(var)

    def upper(d: float) -> float:  # P(U − E[U] ≥ d), continuity-corrected
        return 0.5 * math.erfc((d - 0.5) / sd / math.sqrt(2))

    p = {"greater": upper(u - centre), "less": upper(centre - u),
         "two-sided": 2 * upper(abs(u - centre))}[alternative]
    return u, float(min(1.0, p))


def sign_flip(d: Sequence[float], alternative: str = "greater") -> tuple[float, float]:
    """Paired permutation test of the mean of paired differences d (e.g. per seed, late −
    early): the mean and its p-value under random signs, for mean > 0 (greater), < 0
    (less) or ≠ 0 (two-sided). Exact over all 2^n sign patterns up to n = 17, else
    Monte-Carlo. (nan, nan) without data."""
    _check_alternative(alternative)
    d = np.asarray([v for v in d if v is not None and math.isfinite(v)], float)
    n = len(d)
    if n == 0:
        return float("nan"), float("nan")
    obs = float(d.mean())
    exact = 2 ** n <= EXACT_MAX
    if exact:
        signs = _signs(n)
    else:
        signs = np.random.default_rng(0).choice([-1.0, 1.0], size=(MC_PERMUTATIONS, n))
    null = (signs * d[None, :]).mean(axis=1)
    return obs, _tail(null, obs, 0.0, alternative, sampled=not exact)


def spearman_test(x: Sequence[float], y: Sequence[float], alternative: str = "two-sided",
                  strata: Sequence[Any] | None = None) -> tuple[float, float]:
    """Spearman's ρ of x and y and its permutation p-value for ρ > 0 (greater), ρ < 0
    (less) or ρ ≠ 0 (two-sided). With `strata` (e.g. the τ rows of a grid) ρ is taken within
    them: both sides ranked within each stratum, the centred ranks correlated over all
    strata together, and y permuted within each stratum only; a stratum where a side is
    constant adds nothing. Exact for up to 8 points without strata, else Monte-Carlo with a
    fixed generator. (nan, nan) if a side is constant (in every stratum)."""
    _check_alternative(alternative)
    x, y = np.asarray(x, float), np.asarray(y, float)
    groups = ([np.arange(len(y))] if strata is None else
              [np.flatnonzero(np.asarray(strata, object) == s) for s in dict.fromkeys(strata)])
    rx, ry = np.zeros(len(x)), np.zeros(len(y))
    for g in groups:
        a, b = midranks(x[g]), midranks(y[g])
        rx[g], ry[g] = a - a.mean(), b - b.mean()
    scale = math.sqrt(float((rx ** 2).sum() * (ry ** 2).sum()))
    if scale == 0 or len(x) < 3:
        return float("nan"), float("nan")
    rho = float((rx * ry).sum() / scale)
    exact = strata is None and math.factorial(len(y)) <= EXACT_MAX
    perms = (_permutations(len(y)) if exact else
             _shuffles(tuple(tuple(int(i) for i in g) for g in groups), len(y)))
    null = (ry[perms] * rx[None, :]).sum(axis=1) / scale
    return rho, _tail(null, rho, 0.0, alternative, sampled=not exact)


def kendall_w(table: Sequence[Sequence[float]]) -> tuple[float, float]:
    """Kendall's W (the Friedman test's concordance, 0..1) of a blocks × treatments table:
    do the blocks (rows) rank the treatments (columns) alike? Its p-value for W larger than
    by chance: each row's values permuted independently (Monte-Carlo, fixed generator)."""
    t = np.asarray(table, float)
    m, k = t.shape
    if m < 2 or k < 2:
        return float("nan"), float("nan")
    ranks = np.vstack([midranks(row) for row in t])

    def w_of(rk: np.ndarray) -> np.ndarray:
        s = ((rk.sum(axis=-2) - m * (k + 1) / 2) ** 2).sum(axis=-1)
        return 12 * s / (m ** 2 * (k ** 3 - k))

    obs = float(w_of(ranks))
    rng = np.random.default_rng(0)
    null = w_of(rng.permuted(np.broadcast_to(ranks, (MC_PERMUTATIONS, m, k)).copy(), axis=2))
    return obs, _tail(null, obs, 0.0, "greater", sampled=True)


def spread_of_cell_means(cells: Sequence[Sequence[float]], k: int, reps: int = MC_PERMUTATIONS,
                         seed: int = 0, relative: bool = False) -> np.ndarray:
    """The standard deviation (ddof = 1) of a row of cell means, each cell's k values drawn
    with replacement from that cell's own values (cells × values): the spread a row of
    k-run means of these cells
    would have; `relative`: over the row's mean (the coefficient of variation). (reps,)
    draws from a fixed generator."""
    rng = np.random.default_rng(seed)
    means = []
    for v in cells:
        v = np.asarray([x for x in v if x is not None and math.isfinite(x)], float)
        if len(v) == 0:
            return np.full(reps, np.nan)
        means.append(v[rng.integers(0, len(v), size=(reps, k))].mean(axis=1))
    if len(means) < 2:
        return np.full(reps, np.nan)
    m = np.stack(means, axis=1)
    sd = m.std(axis=1, ddof=1)
    return sd / np.abs(m.mean(axis=1)) if relative else sd
