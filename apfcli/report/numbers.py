"""Numbers as a report prints and compares them: means with their 95% intervals.

Every metric of a summary is `{"mean", "ci95": [lo, hi], "per_seed", "n"}`. `fci` prints one,
`above` orders two by their intervals (non-overlap), `reciprocal` maps an interval
through 1/x.
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Optional

import numpy as np

from ..measure.stats import aggregate

CI_NOTE = ("Every number is the mean over seeds with its 95% Student-t interval of the mean: "
           "`m ± h` is the interval [m − h, m + h]; `(n=1)` marks a single seed (no interval).")


def fnum(x: Any) -> str:
    """A number with 4 significant digits; — for None, ∞ for infinities."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    s = f"{x:.4g}"
    return "0" if s in ("-0", "0") else s


def fci(m: dict[str, Any]) -> str:
    """`mean ± half` of a metric dict (symmetric t-interval), `[lo, hi]` if asymmetric."""
    mean = m.get("mean")
    if mean is None:
        return "—"
    lo, hi = (m.get("ci95") or [None, None])[:2]
    if lo is None or hi is None:
        return f"{fnum(mean)} (n={m.get('n', 1)})"
    half = (hi - lo) / 2
    if math.isfinite(half) and abs((lo + hi) / 2 - mean) <= 1e-9 * max(1.0, abs(mean)):
        return f"{fnum(mean)} ± {fnum(half)}"
    return f"{fnum(mean)} [{fnum(lo)}, {fnum(hi)}]"


def ci_of(m: dict[str, Any]) -> tuple[Optional[float], Optional[float], Optional[float]]:
    """(mean, lower, upper) of a metric; None where undefined."""
    lo, hi = (m.get("ci95") or [None, None])[:2]
    return m.get("mean"), lo, hi


def above(a: dict[str, Any], b: dict[str, Any]) -> Optional[bool]:
    """True if a's 95% interval lies wholly above b's, False if wholly below, None if they
    overlap or an interval is missing."""
    _, alo, ahi = ci_of(a)
    _, blo, bhi = ci_of(b)
    if None in (alo, ahi, blo, bhi):
        return None
    if alo > bhi:
        return True
    if ahi < blo:
        return False
    return None


def reciprocal(m: dict[str, Any]) -> dict[str, Any]:
    """1/mean with the interval [1/hi, 1/lo] (the exact image of the interval of the mean
    under x -> 1/x; ∞ where the interval reaches 0)."""
    mean, lo, hi = ci_of(m)
    inv = lambda v: math.inf if v is None or v <= 0 else 1.0 / v  # noqa: E731
    if mean is None:
        return {"mean": None, "ci95": [None, None], "n": 0}
    ci = [None, None] if lo is None else [inv(hi), inv(lo)]
    return {"mean": inv(mean), "ci95": ci, "n": m.get("n")}


def seed_series_metric(values: Iterable[float]) -> dict[str, Any]:
    """A metric dict (mean, 95% interval) of per-seed values."""
    return aggregate([float(v) for v in values])


def in_ci(value: float, m: dict[str, Any]) -> Optional[bool]:
    """Is `value` inside the metric's 95% interval (None without one)?"""
    _, lo, hi = ci_of(m)
    if lo is None or hi is None:
        return None
    return lo <= value <= hi
