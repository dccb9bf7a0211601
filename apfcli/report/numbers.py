"""Numbers as a report prints and compares them: means with their 95% intervals.

Every metric of a summary is `{"mean", "ci95": [lo, hi], "per_seed", "n"}`. `fci` prints one
with the digits its interval supports (the half-width to two significant digits, the mean to
the same decimal place) and within the values the metric can take (`BOUNDS`: a rate in
[0, 1], a count or a speed ≥ 0); `thesis_num` prints a thesis value exactly as transcribed;
`above` orders two by their intervals (non-overlap), `reciprocal` maps an interval through 1/x.
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Optional

import numpy as np

from ..measure.stats import aggregate

CI_NOTE = ("Every number is the mean over seeds with its 95% Student-t interval of the mean: "
           "`m ± h` is the interval [m − h, m + h], `m [lo, hi]` an interval cut at the values "
           "the metric can take (a rate lies in [0, 1], a count or a speed is ≥ 0); `(n=1)` "
           "marks a single seed (no interval). The half-width has two significant digits and "
           "the mean as many decimals; the thesis' values are printed as the thesis prints them.")

RATES = ("goal_rate", "goal_rate_last500", "greedy_reaches_goal")
NONNEGATIVE = ("safmet", "obstacle_hits_per_episode", "wall_hits_per_episode",
               "interventions_per_episode", "overshoots_per_episode", "moves_per_episode",
               "mean_obstacle_speed", "mean_wall_speed", "max_obstacle_speed_100",
               "max_obstacle_hits_100", "max_wall_speed_100", "max_wall_hits_100", "final_d1",
               "greedy_obstacle_hits", "safest_collisions", "final_d_qstar",
               "first_goal_episode")
# metric -> (lowest, highest) value it can take: what its printed and drawn intervals respect
BOUNDS: dict[str, tuple[Optional[float], Optional[float]]] = {
    **{m: (0.0, 1.0) for m in RATES}, **{m: (0.0, None) for m in NONNEGATIVE}}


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


def decimals_for(half: float) -> Optional[int]:
    """Decimal places that give `half` two significant digits (0 at least): 116.8 -> 0,
    0.0892 -> 3, 0.0005492 -> 5; None for 0 or a non-finite half-width."""
    if not (math.isfinite(half) and half > 0):
        return None
    return max(0, 1 - math.floor(math.log10(half)))


def fixed(x: float, dec: int) -> str:
    """x with `dec` decimals; never "-0"."""
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    s = f"{x:.{dec}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s


def fci(m: dict[str, Any]) -> str:
    """`mean ± half` of a metric dict (symmetric t-interval), `mean [lo, hi]` if asymmetric
    or cut at the metric's bounds; digits as the interval supports (decimals_for)."""
    mean = m.get("mean")
    if mean is None:
        return "—"
    lo, hi = (m.get("ci95") or [None, None])[:2]
    if lo is None or hi is None:
        return f"{fnum(mean)} (n={m.get('n', 1)})"
    cut_lo, cut_hi = clip_ci(lo, hi, m.get("bounds"))
    half = (hi - lo) / 2
    dec = decimals_for(half)
    if dec is None:
        return f"{fnum(mean)} ± {fnum(half)}" if math.isfinite(half) else \
            f"{fnum(mean)} [{fnum(lo)}, {fnum(hi)}]"
    symmetric = abs((lo + hi) / 2 - mean) <= 1e-9 * max(1.0, abs(mean))
    if symmetric and (cut_lo, cut_hi) == (lo, hi):
        return f"{fixed(mean, dec)} ± {fixed(half, dec)}"
    return f"{fixed(mean, dec)} [{fixed(cut_lo, dec)}, {fixed(cut_hi, dec)}]"


def clip_ci(lo: float, hi: float, bounds) -> tuple[float, float]:
    """An interval cut at (lowest, highest) bounds, either of which may be None."""
    if bounds:
        b_lo, b_hi = bounds
        if b_lo is not None:
            lo, hi = max(lo, b_lo), max(hi, b_lo)
        if b_hi is not None:
            lo, hi = min(lo, b_hi), min(hi, b_hi)
    return lo, hi


def bounded(name: str, m: dict[str, Any]) -> dict[str, Any]:
    """The metric dict with the bounds of metric `name` (BOUNDS) attached, if it has any."""
    b = BOUNDS.get(name)
    return m if b is None or "bounds" in m else {**m, "bounds": b}


def thesis_num(x: Any) -> str:
    """A value of the thesis exactly as data.yaml transcribes it (−221.78, 0.04818, −1406),
    not rounded to a report's digits."""
    if x is None:
        return "—"
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        return str(x)
    if isinstance(x, (int, np.integer)) or float(x).is_integer():
        return str(int(x))
    return repr(float(x))


def ci_of(m: dict[str, Any]) -> tuple[Optional[float], Optional[float], Optional[float]]:
    """(mean, lower, upper) of a metric; None where undefined."""
    lo, hi = (m.get("ci95") or [None, None])[:2]
    return m.get("mean"), lo, hi


def drawn_ci(m: dict[str, Any]) -> tuple[Optional[float], Optional[float], Optional[float]]:
    """(mean, lower, upper) as a figure draws it: the interval cut at the metric's bounds."""
    mean, lo, hi = ci_of(m)
    if lo is None or hi is None:
        return mean, lo, hi
    lo, hi = clip_ci(lo, hi, m.get("bounds"))
    return mean, lo, hi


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
