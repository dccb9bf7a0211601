"""Statistics shared by the run metrics and the reports (docs/model.md §7.7).

Means over seeds with a Student-t 95% interval of the mean, 100-episode block means, and
rank correlation. Plain numpy: nothing here knows what a run is.
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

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


def aggregate(values: list[Optional[float]]) -> dict[str, Any]:
    """{"mean", "ci95": [lo, hi], "per_seed"}; a Student-t 95% interval of the mean over
    seeds (null with one seed); seeds where the metric is undefined (null) are left out."""
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    out: dict[str, Any] = {"mean": None, "ci95": [None, None], "per_seed": list(values),
                           "n": len(vals)}
    if not vals:
        return out
    m = float(np.mean(vals))
    out["mean"] = m
    if len(vals) > 1:
        half = t975(len(vals) - 1) * float(np.std(vals, ddof=1)) / math.sqrt(len(vals))
        out["ci95"] = [m - half, m + half]
    return out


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
