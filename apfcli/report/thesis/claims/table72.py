"""Claims on level 3b over τ and q (thesis §7.3, Table 7.2; preset table7_2).

Every cell of the grid runs the same seeds, so a comparison between cells of the same seeds
is paired (a sign-flip test on the per-seed differences); cells of other seeds are compared
by Mann–Whitney. Where every q column of a τ row is the same run (3b: q·P(s) cancels in the
softmax, docs/model.md §6.4), q has no effect at all.
"""
from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from ....measure.stats import sign_flip
from ...sections.tau_q import q_invariance
from ..context import (ALPHA, NOT_RUN, PAIRED_RULE, RANK_RULE, TREND_RULE, Comparisons, ThesisContext, Verdict,
                       mean_text, pe, t72_cells, three_way, trend)
from ..series import NO_DATA, settle_episodes
from .registry import claim


def per_seed_of(j, metric: str) -> Optional[list[float]]:
    """A job's per-seed values of a run metric, or of `settle` (the reward's settling episode)."""
    if metric == "settle":
        return settle_episodes(j)
    v = j.metric(metric).get("per_seed") or []
    return [np.nan if x is None else float(x) for x in v]


def row_means(cells, taus, qs, metric: str, keep: Callable[[float], bool] = lambda q: True):
    """Per τ, each seed's value averaged over the q columns kept: [per-seed list] by τ."""
    out = []
    for t in taus:
        cols = [per_seed_of(cells[(t, q)], metric) for q in qs if (t, q) in cells and keep(q)]
        cols = [c for c in cols if c is not None]
        n = min((len(c) for c in cols), default=0)
        out.append([float(np.nanmean([c[i] for c in cols])) for i in range(n)])
    return out


def _same_seeds(cells) -> bool:
    seeds = {tuple(j.seeds) for j in cells.values()}
    return len(seeds) == 1


def _q_effect(ctx: ThesisContext, metric: str, want: str):
    """q > 0 against q = 0 within each τ row, per seed, pooled over the rows: (taus, qs,
    cells, all identical?, mean difference, p in the `want` direction, p the other way)."""
    taus, qs, cells = t72_cells(ctx)
    inv = q_invariance(taus, qs, cells)
    ident = bool(inv) and all(r["identical"] for r in inv)
    d = []
    if 0.0 in qs and _same_seeds(cells):
        base = row_means(cells, taus, qs, metric, lambda q: q == 0)
        more = row_means(cells, taus, qs, metric, lambda q: q > 0)
        d = [b - a for ra, rb in zip(base, more) for a, b in zip(ra, rb)]
    other = "less" if want == "greater" else "greater"
    stat, p = sign_flip(d, want)
    _, p_rev = sign_flip(d, other)
    return taus, qs, cells, inv, ident, stat, p, p_rev


def _diff_text(stat: float, ident: bool) -> str:
    """The pooled mean difference (exactly 0 where the runs are the same: the average over
    the q columns may leave a rounding residue)."""
    return "mean difference 0 (the same runs)" if ident else f"mean difference {stat:.4g}"


def _ident_text(inv) -> str:
    return (f"{sum(r['identical'] for r in inv)}/{len(inv)} τ rows are the same run in every q "
            "column (same seeds, same per-seed metrics, bit-identical episodes.npz)")


@claim("level3b_performance_benefits_from_q")
def rule_q_performance(ctx: ThesisContext, c) -> Verdict:
    """§7.3: level 3b's performance (r_avg) benefits from q > 0."""
    taus, qs, cells, inv, ident, stat, p, p_rev = _q_effect(ctx, "r_avg", "greater")
    if not cells:
        return NOT_RUN
    v = "does not hold" if ident else three_way(p < ALPHA, p_rev < ALPHA)
    tests = [{"what": "r_avg(q > 0) − r_avg(q = 0) > 0", "test": "sign-flip (paired, one-sided)",
              "statistic": stat, "p_value": p}]
    return Verdict(v, "per τ row and seed, r_avg averaged over the q > 0 columns minus r_avg at "
                   "q = 0, pooled over the rows; holds if that difference is positive by a "
                   f"one-sided sign-flip test at α = {ALPHA:g}; does not hold if it is "
                   "significantly negative, or if every τ row is the same run for every q (q "
                   "has no effect at all); else unclear",
                   f"{_ident_text(inv)}; {_diff_text(stat, ident)} ({pe(p)})",
                   "no effect of q at all: every q column of every τ row is the same run" if ident else
                   ("" if v == "holds" else f"mean difference {stat:.4g}, {pe(p)}"),
                   "one-sided sign-flip p", p, tests)


@claim("level3b_no_safety_benefit_from_q")
def rule_q_safety(ctx: ThesisContext, c) -> Verdict:
    """§7.3: q gives level 3b no safety benefit (safmet not lower with q > 0)."""
    taus, qs, cells, inv, ident, stat, p, p_rev = _q_effect(ctx, "safmet", "less")
    if not cells:
        return NOT_RUN
    v = "does not hold" if (p < ALPHA and not ident) else "holds"
    tests = [{"what": "safmet(q > 0) − safmet(q = 0) < 0", "test": "sign-flip (paired, one-sided)",
              "statistic": stat, "p_value": p}]
    return Verdict(v, "per τ row and seed, safmet averaged over the q > 0 columns minus safmet at "
                   "q = 0, pooled over the rows; a safety benefit is a negative difference by a "
                   f"one-sided sign-flip test at α = {ALPHA:g}; holds if there is none; does not "
                   "hold if there is",
                   f"{_ident_text(inv)}; {_diff_text(stat, ident)} ({pe(p)})",
                   "" if v == "holds" else f"q > 0 lowers safmet ({pe(p)})",
                   "one-sided sign-flip p", p, tests)


@claim("table72_q40_best_safety")
def rule_q40_safest(ctx: ThesisContext, c) -> Verdict:
    """§7.3: of the q > 0 columns, q = 40 gives the lowest safmet."""
    taus, qs, cells = t72_cells(ctx)
    q0 = float((c.get("params") or {}).get("q", 40))
    if not cells or q0 not in qs:
        return NOT_RUN
    inv = q_invariance(taus, qs, cells)
    ident = bool(inv) and all(r["identical"] for r in inv)
    col = {q: row_means(cells, taus, [q], "safmet") for q in qs if q > 0}
    per_seed = {q: [float(np.mean(x)) for x in zip(*rows)] for q, rows in col.items()}
    cmp = Comparisons()
    paired = _same_seeds(cells)
    for q, v in per_seed.items():
        if q != q0:
            cmp.need(f"q = {q:g}", v, f"q = {q0:g}", per_seed[q0], "safmet", paired=paired)
    v = "does not hold" if ident else cmp.verdict()
    out = cmp.result(f"per seed, safmet averaged over the τ rows, by q column; holds if q = {q0:g}'s "
                     f"is below every other q > 0 column's; {PAIRED_RULE if paired else RANK_RULE}; "
                     "does not hold if another "
                     "q > 0 column is significantly below it, or if every column is the same run "
                     "(no q is better than another); else unclear",
                     ", ".join(f"q = {q:g}: {mean_text(x)}" for q, x in per_seed.items())
                     + f"; {_ident_text(inv)}; " + cmp.numbers(),
                     "every q column is the same run" if ident else "")
    out.verdict = v
    return out


@claim("low_tau_best")
def rule_low_tau(ctx: ThesisContext, c) -> Verdict:
    """§7.3: a low τ gives the best performance and safety."""
    taus, qs, cells = t72_cells(ctx)
    if len(taus) < 2:
        return NOT_RUN
    rr, ss = row_means(cells, taus, qs, "r_avg"), row_means(cells, taus, qs, "safmet")
    vr, nr, tr = trend(taus, rr, up=False)
    vs, ns, ts = trend(taus, ss, up=True)
    v = three_way(vr == vs == "holds", "does not hold" in (vr, vs))
    tests = tr + ts
    nums = (f"per τ, each seed averaged over the q columns: r_avg falls with τ: {vr} ({nr}); "
            f"safmet rises with τ: {vs} ({ns}). r_avg by τ: "
            + ", ".join(f"{t:g}: {mean_text(m)}" for t, m in zip(taus, rr))
            + ". safmet by τ: " + ", ".join(f"{t:g}: {mean_text(m)}" for t, m in zip(taus, ss)))
    return Verdict(v, "each half (r_avg falls with τ; safmet rises with τ) by the trend rule (" +
                   TREND_RULE + "); holds if both hold, does not hold if either does not", nums,
                   "" if v == "holds" else f"r_avg: {vr}; safmet: {vs}",
                   "largest of the one-sided p-values of both halves",
                   max(t["p_value"] for t in tests if t["p_value"] is not None), tests)


@claim("table72_best_reward_at_tau5")
def rule_best_tau5(ctx: ThesisContext, c) -> Verdict:
    """§7.3: the best r_avg of Table 7.2 lies at τ = 5."""
    taus, qs, cells = t72_cells(ctx)
    t0 = float((c.get("params") or {}).get("tau", 5))
    if t0 not in taus or len(taus) < 2:
        return NOT_RUN
    rr = dict(zip(taus, row_means(cells, taus, qs, "r_avg")))
    best = max(taus, key=lambda t: np.mean(rr[t]))
    cmp = Comparisons()
    paired = _same_seeds(cells)
    for t in taus:
        if t != t0:
            cmp.need(f"τ = {t0:g}", rr[t0], f"τ = {t:g}", rr[t], "r_avg", paired=paired)
    return cmp.result(f"per τ row, each seed's r_avg averaged over the q columns; holds if τ = "
                      f"{t0:g} is above every other τ row; {PAIRED_RULE if paired else RANK_RULE}; "
                      "does not hold if some row "
                      "is significantly above it; else unclear",
                      ", ".join(f"τ = {t:g}: {mean_text(rr[t])}" for t in taus)
                      + f"; highest mean at τ = {best:g}; " + cmp.numbers())


@claim("low_tau_learns_quickly")
def rule_low_tau_quick(ctx: ThesisContext, c) -> Verdict:
    """§7.3: a low τ learns quickly (the reward settles earlier)."""
    taus, qs, cells = t72_cells(ctx)
    if len(taus) < 2:
        return NOT_RUN
    if any(cells[k].episodes() is None for k in cells):
        return Verdict("unclear", "", NO_DATA)
    ee = row_means(cells, taus, qs, "settle")
    v, nums, tests = trend(taus, ee, up=True)
    return Verdict(v, "a seed's reward settles at the end of the first 100-episode block from "
                   "which every later block mean stays within 10% of the curve's range of its end "
                   "level (the mean of the last 500 episodes), averaged over the q columns; that "
                   "episode rises with τ by the trend rule (" + TREND_RULE + ")",
                   "settling episode by τ: " + ", ".join(f"{t:g}: {mean_text(e)}"
                                                         for t, e in zip(taus, ee)) + f"; {nums}",
                   "" if v == "holds" else "the settling episode does not rise significantly "
                   "with τ", "one-sided p of the rank correlation", tests[0]["p_value"], tests)

