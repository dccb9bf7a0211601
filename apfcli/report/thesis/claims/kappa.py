"""Claims on the κ trade-off of level 1 (thesis §7.2, Fig. 7.8; preset kappa_tradeoff)."""
from __future__ import annotations

from ...numbers import fci
from ...sections.kappa import best_tradeoff, kappa_points
from ..context import NOT_RUN, TREND_RULE, ThesisContext, Verdict, trend
from .registry import claim


@claim("kappa_reward_rises_safety_falls")
def rule_kappa_trend(ctx: ThesisContext, c) -> Verdict:
    """§7.2: a higher κ gives a higher r_avg and a lower safety (higher safmet)."""
    jobs = [j for j in ctx.jobs["kappa_tradeoff"] if str(j.get("level")) == "1"]
    if len(jobs) < 2:
        return NOT_RUN
    pts = kappa_points(jobs)
    ks = [p["kappa"] for p in pts]
    vr, nr = trend(ks, [p["r_avg"] for p in pts], up=True)
    vs, ns = trend(ks, [p["safmet"] for p in pts], up=True)  # safety 1/safmet falls = safmet rises
    v = "holds" if vr == vs == "holds" else ("does not hold" if "does not hold" in (vr, vs) else "unclear")
    nums = (f"r_avg rises with κ: {vr} ({nr}); safety falls (safmet rises) with κ: {vs} ({ns}). "
            "r_avg by κ: " + ", ".join(f"{p['kappa']:g}: {fci(p['r_avg'])}" for p in pts) +
            ". safmet by κ: " + ", ".join(f"{p['kappa']:g}: {fci(p['safmet'])}" for p in pts))
    return Verdict(v, "each half (r_avg rises; safmet rises, i.e. 1/safmet falls) by the trend rule "
                   "(" + TREND_RULE + "); the claim holds if both halves hold, does not hold if "
                   "either does not", nums)


@claim("kappa_best_tradeoff_10_15")
def rule_kappa_best(ctx: ThesisContext, c) -> Verdict:
    """§7.2: the best performance–safety trade-off lies at κ between 10 and 15."""
    jobs = [j for j in ctx.jobs["kappa_tradeoff"] if str(j.get("level")) == "1"]
    if len(jobs) < 2:
        return NOT_RUN
    lo, hi = (c.get("params") or {}).get("range", [10, 15])
    pts = kappa_points(jobs)
    bt = best_tradeoff(pts)
    if bt is None:
        return Verdict("unclear", "", "r_avg or safmet undefined")
    inside = lo <= bt["kappa"] <= hi
    ps = bt["per_seed"]
    k_in = sum(lo <= k <= hi for k in ps)
    maj = k_in * 2 >= len(ps) if ps else inside
    v = "holds" if inside and maj else ("does not hold" if not inside and not maj else "unclear")
    dist = ", ".join(f"{p['kappa']:g}: {d:.2f}" for p, d in zip(pts, bt["distance"]))
    return Verdict(v, f"best trade-off = the κ closest (Euclidean) to the utopia point (1, 1) after "
                   f"min–max normalising mean r_avg (1 = best) and mean safmet (1 = lowest) over the "
                   f"swept κ; holds if that κ is in [{lo:g}, {hi:g}] and at least half of the seeds, "
                   f"each normalised on its own, pick a κ in [{lo:g}, {hi:g}]; does not hold if "
                   "neither; else unclear",
                   f"best κ = {bt['kappa']:g}; per seed: {', '.join(f'{k:g}' for k in ps)} "
                   f"({k_in}/{len(ps)} in range); distance to utopia by κ: {dist}")
