"""Numbers as a report prints and compares them: means with their 95% intervals.

Every metric of a summary is `{"mean", "ci95": [lo, hi], "per_seed", "n"}`, its interval by
the one rule of apfcli/measure/intervals.py. `fmt_ci` prints one as every table does
(fmt_interval: digits from the half-width, cut at the metric's range); `thesis_num` prints
a thesis value exactly as transcribed; `above` orders two by their intervals (non-overlap),
`reciprocal` maps an interval through 1/x.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ..measure.intervals import clip, decimals_for, fixed, fmt_interval, fnum, interval  # noqa: F401
from ..measure.metrics import range_of_config

CI_NOTE = ("Every number is the mean over seeds with its 95% Student-t interval of the mean: "
           "`m ± h` is the interval [m − h, m + h], `m [lo, hi]` an interval cut at the values "
           "the metric can take (a rate lies in [0, 1], a speed in [0, vmax·√2], a count is "
           "≥ 0, a return at most the optimal episode's); with fewer than three seeds there "
           "is no interval and `m (seeds a, b)` lists "
           "the seeds. The half-width has two significant digits and the mean as many "
           "decimals; the thesis' values are printed as the thesis prints them.")


def bounds_of(name: str, config: Any = None,
              optimal: float | None = None) -> tuple[float | None, float | None]:
    """The range of metric `name` (measure.metrics.RANGES) for a run's config (its vmax,
    episodes and start.random_episodes; the defaults without one) and its optimal
    episode's return (None: unknown)."""
    return range_of_config(name, config or {}, optimal)


def fmt_ci(m: dict[str, Any]) -> str:
    """A metric dict as a report prints it (measure.intervals.fmt_interval): `m ± h`,
    `m [lo, hi]` where cut at its range (`bounds`), `m (seeds a, b)` below three seeds."""
    return fmt_interval(m, m.get("bounds"))


def bounded(name: str, m: dict[str, Any], config: Any = None,
            optimal: float | None = None) -> dict[str, Any]:
    """The metric dict with the range of metric `name` attached (`bounds`), if it has one."""
    b = bounds_of(name, config, optimal)
    return m if b == (None, None) or "bounds" in m else {**m, "bounds": b}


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


def ci_of(m: dict[str, Any]) -> tuple[float | None, float | None, float | None]:
    """(mean, lower, upper) of a metric; None where undefined."""
    lo, hi = (m.get("ci95") or [None, None])[:2]
    return m.get("mean"), lo, hi


def drawn_ci(m: dict[str, Any]) -> tuple[float | None, float | None, float | None]:
    """(mean, lower, upper) as a figure draws it: the interval cut at the metric's bounds."""
    mean, lo, hi = ci_of(m)
    if lo is None or hi is None:
        return mean, lo, hi
    lo, hi = clip(lo, hi, m.get("bounds"))
    return mean, lo, hi


def above(a: dict[str, Any], b: dict[str, Any]) -> bool | None:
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


def seed_series_metric(values: Iterable[float], name: str = "",
                       config: Any = None) -> dict[str, Any]:
    """A metric dict (mean, 95% interval by the one rule) of per-seed values; with `name`
    the interval is cut at that metric's range and the range attached."""
    m = interval([float(v) for v in values], bounds_of(name, config) if name else None)
    return bounded(name, m, config) if name else m


def in_ci(value: float, m: dict[str, Any]) -> bool | None:
    """Is `value` inside the metric's 95% interval (None without one)?"""
    _, lo, hi = ci_of(m)
    if lo is None or hi is None:
        return None
    return lo <= value <= hi
