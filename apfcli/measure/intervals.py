"""One interval rule for every number apf prints or draws (docs/model.md §7.7).

A metric's interval over seeds is the Student-t 95% interval of the mean, cut at the values
the metric can take (its range, `metrics.RANGES`): a rate never leaves [0, 1], a collision
speed never exceeds vmax·√2, a first episode is never below 1. With fewer than
`MIN_BAND_SEEDS` seeds there is no interval (t_{0.975,1} = 12.7 makes a two-seed band say
nothing): tables show the seeds themselves and figures draw them.

`interval(values, rng)` is the rule for one metric, `band(ys, rng)` the same per episode
for a figure, `fmt_interval(m)` the one way to print either: the half-width to two
significant digits and the mean (and cut ends) to the same decimal place.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .stats import t975

MIN_BAND_SEEDS = 3  # fewer seeds: the seeds themselves, no t band
Range = tuple[float | None, float | None]


def clip(lo: float, hi: float, rng: Range | None) -> tuple[float, float]:
    """[lo, hi] cut at the range (lowest, highest), either of which may be None."""
    if rng:
        a, b = rng
        if a is not None:
            lo, hi = max(lo, a), max(hi, a)
        if b is not None:
            lo, hi = min(lo, b), min(hi, b)
    return lo, hi


def interval(values: Sequence[float | None], rng: Range | None = None) -> dict[str, Any]:
    """{"mean", "ci95": [lo, hi], "per_seed", "n"} of per-seed values: the mean of the
    defined ones (null and nan left out), and with at least MIN_BAND_SEEDS of them the 95%
    t-interval of the mean cut at `rng`; else ci95 is [null, null] (the seeds stand alone)."""
    vals = [float(v) for v in values
            if v is not None and not (isinstance(v, float) and math.isnan(v))]
    out: dict[str, Any] = {"mean": None, "ci95": [None, None], "per_seed": list(values),
                           "n": len(vals)}
    if not vals:
        return out
    m = float(np.mean(vals))
    out["mean"] = m
    if len(vals) >= MIN_BAND_SEEDS:
        half = t975(len(vals) - 1) * float(np.std(vals, ddof=1)) / math.sqrt(len(vals))
        out["ci95"] = list(clip(m - half, m + half, rng))
    return out


def band(ys: np.ndarray, rng: Range | None = None):
    """Per column of ys (seeds × points): the mean over the finite values and the interval
    of `interval` — (mean, lo, hi), lo and hi nan where fewer than MIN_BAND_SEEDS seeds
    have a value there."""
    ys = np.asarray(ys, float)
    with np.errstate(invalid="ignore"):
        cnt = np.sum(np.isfinite(ys), 0)
        mean = np.where(cnt > 0, np.nansum(ys, 0) / np.maximum(cnt, 1), np.nan)
        sd = np.sqrt(np.nansum((ys - mean) ** 2, 0) / np.maximum(cnt - 1, 1))
    t = np.array([t975(int(c) - 1) if c >= MIN_BAND_SEEDS else np.nan for c in cnt])
    half = t * sd / np.sqrt(np.maximum(cnt, 1))
    lo, hi = mean - half, mean + half
    if rng:
        a, b = rng
        if a is not None:
            lo, hi = np.maximum(lo, a), np.maximum(hi, a)
        if b is not None:
            lo, hi = np.minimum(lo, b), np.minimum(hi, b)
    return mean, lo, hi


# --------------------------------------------------------------------------- printing

def decimals_for(half: float) -> int | None:
    """Decimal places that give `half` two significant digits (0 at least): 116.8 -> 0,
    0.0892 -> 3, 0.0005492 -> 5; None for 0 or a non-finite half-width."""
    if not (math.isfinite(half) and half > 0):
        return None
    return max(0, 1 - math.floor(math.log10(half)))


def fixed(x: float, dec: int) -> str:
    """x with `dec` decimals; never "-0"; ∞ for infinities."""
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    s = f"{x:.{dec}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s


def fnum(x: Any, digits: int = 4) -> str:
    """A number without an interval: `digits` significant digits; — for None."""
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
    s = f"{x:.{digits}g}"
    if "e" in s:  # 1.5e+05 reads worse than 150000 in a table
        s = f"{x:.{max(0, digits - 1 - int(math.floor(math.log10(abs(x)))))}f}"
    return "0" if s in ("-0", "0") else s


def _spread_decimals(values: Sequence[float]) -> int:
    """Decimals that tell seeds apart: two significant digits of their spread (or of the
    value itself when they agree), at most 6."""
    v = [float(x) for x in values]
    spread = max(v) - min(v)
    ref = spread if spread > 0 else max(abs(x) for x in v)
    dec = decimals_for(ref / 2)
    return 0 if dec is None else min(dec, 6)


def interval_parts(m: Mapping[str, Any]) -> tuple[str, str]:
    """(mean, `[lo, hi]`) of a metric as a table with separate columns prints them, with
    fmt_interval's digits; the interval is — without one (fewer than three seeds)."""
    mean = m.get("mean")
    lo, hi = (m.get("ci95") or [None, None])[:2]
    if mean is None:
        return "—", "—"
    if lo is None or hi is None:
        seeds = [float(v) for v in (m.get("per_seed") or [])
                 if v is not None and math.isfinite(float(v))]
        return (fixed(float(mean), _spread_decimals(seeds)) if len(seeds) > 1
                else fnum(mean)), "—"
    dec = decimals_for(max(hi - mean, mean - lo))
    if dec is None:
        return fnum(mean), f"[{fnum(lo)}, {fnum(hi)}]"
    return fixed(float(mean), dec), f"[{fixed(float(lo), dec)}, {fixed(float(hi), dec)}]"


def fmt_interval(m: Mapping[str, Any], rng: Range | None = None) -> str:
    """A metric as every table prints it: `m ± h` (the t-interval, symmetric), `m [lo, hi]`
    (cut at the metric's range: `rng` or the interval's own ends), `m (seeds a, b)` with
    fewer than MIN_BAND_SEEDS seeds, — if undefined. Digits from the half-width."""
    mean = m.get("mean")
    if mean is None:
        return "—"
    lo, hi = (m.get("ci95") or [None, None])[:2]
    if lo is None or hi is None:
        seeds = [float(v) for v in (m.get("per_seed") or [])
                 if v is not None and math.isfinite(float(v))]
        if len(seeds) < 2:
            return f"{fnum(mean)} (1 seed)" if m.get("n", len(seeds)) == 1 else fnum(mean)
        dec = _spread_decimals(seeds)
        return f"{fixed(mean, dec)} (seeds {', '.join(fixed(v, dec) for v in seeds)})"
    mean, lo, hi = float(mean), float(lo), float(hi)
    cut_lo, cut_hi = clip(lo, hi, rng)
    half = max(hi - mean, mean - lo)  # the t half-width, whatever was cut
    dec = decimals_for(half)
    if dec is None:
        if math.isfinite(half):  # every seed the same: the mean's own digits
            return f"{fnum(mean)} ± 0"
        return f"{fnum(mean)} [{fnum(cut_lo)}, {fnum(cut_hi)}]"
    symmetric = abs((mean - cut_lo) - (cut_hi - mean)) <= 1e-9 * max(1.0, abs(mean), half)
    if symmetric:
        return f"{fixed(mean, dec)} ± {fixed(half, dec)}"
    return f"{fixed(mean, dec)} [{fixed(cut_lo, dec)}, {fixed(cut_hi, dec)}]"
