"""Claims on level 3b over τ and q (thesis §7.3, Table 7.2; preset table7_2)."""
from __future__ import annotations

import numpy as np

from ....measure.stats import aggregate
from ...numbers import above, fci
from ...sections.tau_q import q_invariance
from ..context import NOT_RUN, TREND_RULE, ThesisContext, Verdict, t72_cells, trend
from .registry import claim


@claim("level3b_depends_on_q")
def rule_q_dependence(ctx: ThesisContext, c) -> Verdict:
    """§7.3: level 3b's performance and safety depend on q."""
    taus, qs, cells = t72_cells(ctx)
    if not cells:
        return NOT_RUN
    inv = q_invariance(taus, qs, cells)
    sig = []
    for t in taus:
        row = [(q, cells[(t, q)]) for q in qs if (t, q) in cells]
        for m in ("r_avg", "safmet"):
            for i in range(len(row)):
                for k in range(i + 1, len(row)):
                    if above(row[i][1].metric(m), row[k][1].metric(m)) is not None:
                        sig.append(f"τ={t:g} {m}: q={row[i][0]:g} vs q={row[k][0]:g}")
    ident = bool(inv) and all(r["identical"] for r in inv)
    v = "does not hold" if ident else ("holds" if sig else "unclear")
    nums = (f"{sum(r['identical'] for r in inv)}/{len(inv)} τ rows are identical over all q "
            f"(same seeds, same per-seed metrics, bit-identical episodes.npz); pairs of q cells "
            f"with non-overlapping intervals: {len(sig)}"
            + (f" ({'; '.join(sig[:6])})" if sig else ""))
    return Verdict(v, "does not hold if every τ row is the same run for every q (then q has no "
                   "effect at all); holds if some τ row has two q cells whose r_avg or safmet "
                   "intervals do not overlap; else unclear", nums)


@claim("low_tau_best")
def rule_low_tau(ctx: ThesisContext, c) -> Verdict:
    """§7.3: a low τ gives the best performance and safety."""
    taus, qs, cells = t72_cells(ctx)
    if len(taus) < 2:
        return NOT_RUN
    per_tau = {}
    for m in ("r_avg", "safmet"):
        ms = []
        for t in taus:
            row = [cells[(t, q)].metric(m)["per_seed"] for q in qs if (t, q) in cells]
            ms.append(aggregate([float(np.mean(v)) for v in zip(*row)]))  # per seed, mean over q
        per_tau[m] = ms
    vr, nr = trend(taus, per_tau["r_avg"], up=False)
    vs, ns = trend(taus, per_tau["safmet"], up=True)
    v = "holds" if vr == vs == "holds" else ("does not hold" if "does not hold" in (vr, vs) else "unclear")
    nums = (f"per τ, each seed averaged over the q columns: r_avg falls with τ: {vr} ({nr}); "
            f"safmet rises with τ: {vs} ({ns}). r_avg by τ: " +
            ", ".join(f"{t:g}: {fci(m)}" for t, m in zip(taus, per_tau["r_avg"])) +
            ". safmet by τ: " + ", ".join(f"{t:g}: {fci(m)}" for t, m in zip(taus, per_tau["safmet"])))
    return Verdict(v, "each half (r_avg falls with τ; safmet rises with τ) by the trend rule (" +
                   TREND_RULE + "); holds if both hold, does not hold if either does not", nums)
