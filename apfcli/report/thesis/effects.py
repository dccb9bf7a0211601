"""A claim as a number: scale-free effect sizes of the rank tests, and the power of a design.

Every test a claim rule uses has an effect that is 0 under its null and ±1 at complete
separation, so that the effects of comparisons on different metrics can be set side by
side (an intersection–union claim takes the smallest): Cliff's δ (= 2·P(a > b) − 1, the
Mann–Whitney U over n·m rescaled) between two runs, the sign balance (share of positive
minus share of negative paired differences) within one run's seeds, Spearman's ρ for a
trend. Each comes with an approximate 95% interval: Hanley–McNeil's standard error of
P(a > b), a Wilson interval of the share of positive differences, Fisher's z for ρ.

`smallest_p` is the smallest p-value a test can give with a number of seeds (an exact
permutation test cannot go below one over its number of arrangements): a design whose
smallest p is not below α can never decide, whatever the data (docs/robustness.md).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

Z95 = 1.959963984540054

# the kinds of test a claim's rule decides by (claims/registry.py `claim(id, tests=...)`)
MANN_WHITNEY, SIGN_FLIP, SPEARMAN = "mann-whitney", "sign-flip", "spearman"
INTERVAL, COUNT, IDENTITY = "interval", "count", "identity"
KINDS = (MANN_WHITNEY, SIGN_FLIP, SPEARMAN, INTERVAL, COUNT, IDENTITY)


# the values an effect can take, by what its description says it is (a claim's `effect_is`,
# robustness.json's effect "is"): its interval is cut there, a ratio never below 0
EFFECT_RANGES: tuple[tuple[str, tuple[float | None, float | None]], ...] = (
    ("−1 to 1", (-1.0, 1.0)),  # Cliff's δ, a sign balance, Spearman's ρ
    ("share of", (0.0, 1.0)),
    ("goal rate", (0.0, 1.0)),
    ("over its peak", (0.0, None)),  # d1's last values over its peak: a ratio of d1 values
    ("a ratio, ≥ 0", (0.0, None)),
)


def effect_range(what: str | None) -> tuple[float | None, float | None]:
    """(lowest, highest) value of an effect described as `what` (EFFECT_RANGES; None where
    unbounded or the description says nothing)."""
    text = what or ""
    return next((rng for key, rng in EFFECT_RANGES if key in text), (None, None))


def finite_number(x: Any) -> float | None:
    """x as a finite float; None for NaN, ±inf or anything that is not a number."""
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def clip_to(ci, rng) -> list | None:
    """An interval [lo, hi] cut at rng (either end None: unbounded); None stays None."""
    if not ci or len(ci) != 2 or any(x is None for x in ci):
        return ci
    lo, hi = float(ci[0]), float(ci[1])
    a, b = rng
    if a is not None:
        lo, hi = max(lo, a), max(hi, a)
    if b is not None:
        lo, hi = min(lo, b), min(hi, b)
    return [lo, hi]


def _clip(x: float, lo: float = -1.0, hi: float = 1.0) -> float:
    return max(lo, min(hi, x))


def _finite(v: Iterable) -> list[float]:
    out = []
    for x in v or []:
        try:
            f = float(x)
        except (TypeError, ValueError):
            continue
        if math.isfinite(f):
            out.append(f)
    return out


def wilson(k: float, n: int, z: float = Z95) -> tuple[float | None, float | None]:
    """The Wilson score interval of a proportion k/n (None, None for n = 0)."""
    if n == 0:
        return None, None
    p = k / n
    d = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(max(0.0, p * (1 - p) / n + z * z / (4 * n * n))) / d
    return max(0.0, mid - half), min(1.0, mid + half)


def cliff(a: Sequence[float], b: Sequence[float]) -> tuple[float | None, float | None, float | None]:
    """Cliff's δ of a against b (> 0: a tends to be larger) with Hanley–McNeil's 95%
    interval (never of width 0); (None, None, None) if a side is empty."""
    a, b = _finite(a), _finite(b)
    n, m = len(a), len(b)
    if not n or not m:
        return None, None, None
    auc = sum((x > y) + 0.5 * (x == y) for x in a for y in b) / (n * m)
    # the standard error at complete separation is 0: take it half a pair inside instead
    e = min(max(auc, 0.5 / (n * m)), 1 - 0.5 / (n * m))
    q1, q2 = e / (2 - e), 2 * e * e / (1 + e)
    var = max(0.0, (e * (1 - e) + (n - 1) * (q1 - e * e) + (m - 1) * (q2 - e * e)) / (n * m))
    se = math.sqrt(var)
    return 2 * auc - 1, _clip(2 * (auc - Z95 * se) - 1), _clip(2 * (auc + Z95 * se) - 1)


def sign_balance(d: Sequence[float]) -> tuple[float | None, float | None, float | None]:
    """(share of d > 0) − (share of d < 0), with the Wilson interval of the share of positive
    differences (ties counting ½) mapped the same way; (None, None, None) without data."""
    d = _finite(d)
    if not d:
        return None, None, None
    pos, neg = sum(x > 0 for x in d), sum(x < 0 for x in d)
    lo, hi = wilson(pos + 0.5 * (len(d) - pos - neg), len(d))
    return (pos - neg) / len(d), 2 * lo - 1, 2 * hi - 1


def rho_interval(rho: float | None, n: int) -> tuple[float | None, float | None, float | None]:
    """Spearman's ρ with Fisher's z 95% interval over n points."""
    if rho is None or not math.isfinite(rho):
        return None, None, None
    if n <= 3 or abs(rho) >= 1:
        return rho, (rho if abs(rho) >= 1 else -1.0), (rho if abs(rho) >= 1 else 1.0)
    z, s = math.atanh(rho), Z95 / math.sqrt(n - 3)
    return rho, math.tanh(z - s), math.tanh(z + s)


def smallest_p(kind: str, seeds: int) -> float | None:
    """The smallest p-value a test of this kind can give with `seeds` seeds per run (its
    most extreme arrangement, one-sided); None for a rule that uses no p-value."""
    if kind == MANN_WHITNEY or kind == SPEARMAN:  # a trend's test ends with the runs at its two ends
        return 1.0 / math.comb(2 * seeds, seeds) if seeds > 0 else 1.0
    if kind == SIGN_FLIP:
        return 2.0 ** -seeds
    return None


def can_decide(kinds: Sequence[str], seeds: int, alpha: float) -> bool:
    """Can a claim decided by tests of these kinds reach α with `seeds` seeds (each test
    of an intersection–union claim must; an interval over seeds needs two)?"""
    for k in kinds:
        p = smallest_p(k, seeds)
        if p is not None and not p < alpha:
            return False
        if k == INTERVAL and seeds < 2:
            return False
    return True


def design_p(kinds: Sequence[str], seeds: int) -> float | None:
    """The smallest p-value the claim's design can reach: the largest of its tests' smallest
    p (an intersection–union test's p is its largest); None if it uses no p-value."""
    ps = [p for p in (smallest_p(k, seeds) for k in kinds) if p is not None]
    return max(ps) if ps else None


def seeds_needed(kinds: Sequence[str], alpha: float, most: int = 64) -> int | None:
    """The fewest seeds with which the design can decide at α."""
    return next((n for n in range(1, most + 1) if can_decide(kinds, n, alpha)), None)
