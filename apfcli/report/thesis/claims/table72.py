"""Claims on level 3b over τ and q (thesis §7.3, Table 7.2; preset table7_2).

Every cell of the grid runs the same seeds, so a comparison between cells of the same seeds
is paired (a sign-flip test on the per-seed differences); cells of other seeds are compared
by Mann–Whitney. Where every q column of a τ row is the same run (3b: q·P(s) cancels in the
softmax, docs/model.md §6.4), q has no effect at all.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ....measure.stats import sign_flip
from ...sections.tau_q import q_invariance
from ..context import (
    ALPHA,
    NOT_RUN,
    PAIRED_RULE,
    RANK_RULE,
    TREND_RULE,
    Comparisons,
    NoData,
    ThesisContext,
    Verdict,
    by_equations,
    iu_p,
    mean_text,
    p_equals,
    t72_cells,
    three_way,
    trend,
    with_effect,
)
from ..effects import MANN_WHITNEY, SIGN_FLIP, SPEARMAN
from ..series import settle_episodes
from .registry import claim


def per_seed_of(j, metric: str) -> list[float] | None:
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


def _ident_text(inv) -> str:
    return (f"{sum(r['identical'] for r in inv)}/{len(inv)} τ rows are the same run in every q "
            "column (same seeds, same per-seed metrics, bit-identical episodes.npz)")


IDENT_WHY = ("docs/model.md §6.4: in 3b the term q·P(s) is the same for every action and "
             "cancels in the softmax, so every q column of a τ row is the same run (checked bit "
             "for bit)")


def _ident(ctx: ThesisContext):
    taus, qs, cells = t72_cells(ctx)
    inv = q_invariance(taus, qs, cells)
    return taus, qs, cells, inv, bool(inv) and all(r["identical"] for r in inv)


def _mean(v) -> float:
    v = [x for x in v if x is not None and np.isfinite(x)]
    return float(np.mean(v)) if v else float("nan")


@claim("level3b_performance_benefits_from_q", tests=(SIGN_FLIP,))
def rule_q_performance(ctx: ThesisContext, c) -> Verdict:
    """§7.3: level 3b's performance (r_avg) benefits from q > 0 ("seems to"): read as the
    thesis' table shows it, the best q > 0 cell of most τ rows above the q = 0 cell."""
    taus, qs, cells, inv, ident = _ident(ctx)
    if not cells or 0.0 not in qs:
        return NOT_RUN
    paired = _same_seeds(cells)
    wins, worse, rows, tests = 0, 0, [], []
    for t in taus:
        base = per_seed_of(cells[(t, 0.0)], "r_avg")
        cand = {q: per_seed_of(cells[(t, q)], "r_avg") for q in qs if q > 0 and (t, q) in cells}
        if not cand:
            continue
        qb = max(cand, key=lambda q: _mean(cand[q]))
        cmp = Comparisons()
        r = cmp.need(f"τ = {t:g}, q = {qb:g}", cand[qb], "q = 0", base, "r_avg", paired=paired)
        wins, worse = wins + (r is True), worse + (r is False)
        tests += cmp.tests
        rows.append(f"τ = {t:g}: best q > 0 is q = {qb:g}, {mean_text(cand[qb])} vs q = 0 "
                    f"{mean_text(base)} ({p_equals(cmp.tests[0]['p_value'])})")
    n = len(rows)
    v = "does not hold" if ident else three_way(wins * 2 > n, worse * 2 >= n)
    ps = sorted(t["p_value"] for t in tests if t["p_value"] is not None)
    row_eff = sorted((t["effect"] for t in tests if t.get("effect") is not None), reverse=True)
    out = Verdict(v, "per τ row, the q > 0 column with the best mean r_avg against q = 0 "
                  f"({PAIRED_RULE if paired else RANK_RULE}; the column is picked by its mean, "
                  "which favours q > 0: five columns against one); holds if it is significantly "
                  "above q = 0 in more than half the τ rows (the thesis' Table 7.2: 3 of 5 above); "
                  "does not hold if every q column is the same run (q has no effect at all) or if "
                  "q = 0 is significantly better in at least half the rows; else unclear",
                  f"{_ident_text(inv)}; {wins}/{n} rows significant; " + "; ".join(rows),
                  "no effect of q at all: every q column of every τ row is the same run" if ident
                  else ("" if v == "holds" else f"significant in {wins}/{n} τ rows"),
                  f"the {n // 2 + 1}-th smallest of the {n} rows' one-sided p-values (a majority "
                  "of rows must be significant)", ps[n // 2] if len(ps) > n // 2 else None, tests)
    if len(row_eff) > n // 2:  # a majority of rows must hold: the effect of the majority's weakest
        with_effect(out, 0.0 if ident else row_eff[n // 2], 0.0, "above", None,
                    f"the {n // 2 + 1}-th largest of the τ rows' effects (best q > 0 against q = 0, "
                    "each on a scale from −1 to 1)")
    return by_equations(out, IDENT_WHY) if ident else out


@claim("level3b_no_safety_benefit_from_q", tests=(SIGN_FLIP,))
def rule_q_safety(ctx: ThesisContext, c) -> Verdict:
    """§7.3: q gives level 3b no safety benefit: safmet with q > 0 is not lower than at q = 0
    by more than a stated margin (a one-sided equivalence, non-inferiority, test)."""
    taus, qs, cells, inv, ident = _ident(ctx)
    if not cells or 0.0 not in qs or not _same_seeds(cells):
        return NOT_RUN
    share = float((c.get("params") or {}).get("margin", 0.2))
    base = row_means(cells, taus, qs, "safmet", lambda q: q == 0)
    more = row_means(cells, taus, qs, "safmet", lambda q: q > 0)
    d = [0.0 if ident else (b - a) / abs(a) for ra, rb in zip(base, more)
         for a, b in zip(ra, rb) if a]
    _, p = sign_flip([x + share for x in d], "greater")
    _, p_rev = sign_flip([x + share for x in d], "less")
    v = three_way(p < ALPHA, p_rev < ALPHA)
    m = float(np.mean(d)) if d else float("nan")
    tests = [{"what": f"safmet(q > 0) / safmet(q = 0) − 1 > −{share:g}",
              "test": "sign-flip (paired, one-sided; non-inferiority)", "statistic": m + share,
              "p_value": p}]
    out = Verdict(v, "per τ row and seed, the relative change of safmet from q = 0 to the mean of "
                  f"the q > 0 columns, pooled over the rows; a safety benefit is a fall of more than "
                  f"{share:.0%} (the margin, data.yaml); holds if the change is above −{share:.0%} "
                  f"by a one-sided sign-flip test at α = {ALPHA:g} (an equivalence test: the "
                  "absence of a benefit shown, not assumed); does not hold if it is significantly "
                  "below; else unclear",
                  f"{_ident_text(inv)}; mean relative change {m:+.2%}"
                  + (" (the same runs: exactly 0)" if ident else "") + f" ({p_equals(p)})",
                  "" if v == "holds" else f"mean relative change {m:+.2%}, {p_equals(p)}",
                  "one-sided sign-flip p of the non-inferiority test", p, tests)
    with_effect(out, m, -share, "above")
    return by_equations(out, IDENT_WHY) if ident else out


def _col_best(cells, taus, q, metric="safmet"):
    """The τ row whose cell of column q has the lowest mean, and that cell's per-seed values."""
    rows = [t for t in taus if (t, q) in cells]
    t = min(rows, key=lambda t: _mean(per_seed_of(cells[(t, q)], metric)))
    return t, per_seed_of(cells[(t, q)], metric)


@claim("table72_q40_best_safety", tests=(SIGN_FLIP,))
def rule_q40_safest(ctx: ThesisContext, c) -> Verdict:
    """§7.3: of the q > 0 columns, q = 40 has the lowest safmet cell (the thesis' bold cell)."""
    taus, qs, cells, inv, ident = _ident(ctx)
    q0 = float((c.get("params") or {}).get("q", 40))
    if not cells or q0 not in qs:
        return NOT_RUN
    best = {q: _col_best(cells, taus, q) for q in qs if q > 0}
    cmp = Comparisons()
    paired = _same_seeds(cells)
    for q, (t, v) in best.items():
        if q != q0:
            cmp.need(f"q = {q:g} (τ = {t:g})", v, f"q = {q0:g} (τ = {best[q0][0]:g})", best[q0][1],
                     "safmet", paired=paired)
    v = "does not hold" if ident else cmp.verdict()
    out = cmp.result(f"each q > 0 column's lowest safmet cell (the τ row with the lowest mean); "
                     f"holds if q = {q0:g}'s is below every other column's; "
                     f"{PAIRED_RULE if paired else RANK_RULE}; does not hold if another column's "
                     "is significantly below it, or if every column is the same run (no q is "
                     "better than another); else unclear",
                     ", ".join(f"q = {q:g}: τ = {t:g}, {mean_text(x)}" for q, (t, x) in best.items())
                     + f"; {_ident_text(inv)}; " + cmp.numbers(),
                     "every q column is the same run" if ident else "")
    out.verdict = v
    return by_equations(out, IDENT_WHY) if ident else out


@claim("lowest_safmet_at_q0", tests=(SIGN_FLIP,))
def rule_lowest_q0(ctx: ThesisContext, c) -> Verdict:
    """§7.3: "the lowest safmet value is for the no potential case (q = 0)"."""
    taus, qs, cells, inv, ident = _ident(ctx)
    if not cells or 0.0 not in qs:
        return NOT_RUN
    t0, v0 = _col_best(cells, taus, 0.0)
    best = {q: _col_best(cells, taus, q) for q in qs if q > 0}
    cmp = Comparisons()
    paired = _same_seeds(cells)
    for q, (t, v) in best.items():
        cmp.need(f"q = {q:g} (τ = {t:g})", v, f"q = 0 (τ = {t0:g})", v0, "safmet", paired=paired)
    v = "does not hold" if ident else cmp.verdict()
    out = cmp.result("the lowest safmet cell of the q = 0 column (the τ row with the lowest mean) "
                     "against the lowest of each q > 0 column; holds if q = 0's is below every one; "
                     f"{PAIRED_RULE if paired else RANK_RULE}; does not hold if one is "
                     "significantly below it, or if every q column is the same run (q = 0 only "
                     "ties); else unclear",
                     f"q = 0: τ = {t0:g}, {mean_text(v0)}; " + ", ".join(
                         f"q = {q:g}: τ = {t:g}, {mean_text(x)}" for q, (t, x) in best.items())
                     + f"; {_ident_text(inv)}; " + cmp.numbers(),
                     "every q column is the same run: q = 0 ties with every q" if ident else "")
    out.verdict = v
    return by_equations(out, IDENT_WHY) if ident else out


@claim("low_tau_best", tests=(SPEARMAN, MANN_WHITNEY,))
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


@claim("table72_best_reward_at_tau5", tests=(SIGN_FLIP,))
def rule_best_tau5(ctx: ThesisContext, c) -> Verdict:
    """§7.3: the best r_avg cell of Table 7.2 (its green cell) lies in the τ = 5 row."""
    taus, qs, cells = t72_cells(ctx)
    t0 = float((c.get("params") or {}).get("tau", 5))
    if t0 not in taus or len(taus) < 2:
        return NOT_RUN

    def best_of(t):
        q = max((q for q in qs if (t, q) in cells),
                key=lambda q: _mean(per_seed_of(cells[(t, q)], "r_avg")))
        return q, per_seed_of(cells[(t, q)], "r_avg")

    best = {t: best_of(t) for t in taus}
    top = max(taus, key=lambda t: _mean(best[t][1]))
    cmp = Comparisons()
    paired = _same_seeds(cells)
    for t in taus:
        if t != t0:
            cmp.need(f"τ = {t0:g} (q = {best[t0][0]:g})", best[t0][1],
                     f"τ = {t:g} (q = {best[t][0]:g})", best[t][1], "r_avg", paired=paired)
    return cmp.result(f"each τ row's best cell (the q column with the highest mean r_avg); holds "
                      f"if τ = {t0:g}'s is above every other row's; "
                      f"{PAIRED_RULE if paired else RANK_RULE}; does not hold if some row's is "
                      "significantly above it; else unclear",
                      ", ".join(f"τ = {t:g}: q = {q:g}, {mean_text(v)}" for t, (q, v) in best.items())
                      + f"; best cell at τ = {top:g}; " + cmp.numbers())


@claim("low_tau_learns_quickly", tests=(SPEARMAN, MANN_WHITNEY,))
def rule_low_tau_quick(ctx: ThesisContext, c) -> Verdict:
    """§7.3: a low τ learns quickly (the reward settles earlier)."""
    taus, qs, cells = t72_cells(ctx)
    if len(taus) < 2:
        return NOT_RUN
    if any(cells[k].episodes() is None for k in cells):
        raise NoData
    ee = row_means(cells, taus, qs, "settle")
    v, nums, tests = trend(taus, ee, up=True)
    return Verdict(v, "a seed's reward settles at the end of the first 100-episode block from "
                   "which every later block mean stays within 10% of the curve's range of its end "
                   "level (the mean of the last 500 episodes), averaged over the q columns; that "
                   "episode rises with τ by the trend rule (" + TREND_RULE + ")",
                   "settling episode by τ: " + ", ".join(f"{t:g}: {mean_text(e)}"
                                                         for t, e in zip(taus, ee)) + f"; {nums}",
                   "" if v == "holds" else "the settling episode does not rise significantly "
                   "with τ", "largest of the two one-sided p-values (intersection–union test)",
                   iu_p(tests), tests)

