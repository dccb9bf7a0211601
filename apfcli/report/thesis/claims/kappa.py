"""Claims on the κ trade-off of level 1 (thesis §7.2, Fig. 7.8; preset kappa_tradeoff).

κ values whose runs are bit-identical (on setup 1 every κ above the largest |P_act| a
belief can reach, 18.56, is level 4: docs/model.md §1.4, §6.2) are one run: they count once,
at their smallest κ, in every trend and in the best trade-off.
"""
from __future__ import annotations

from ...numbers import fmt_ci
from ...sections.kappa import best_tradeoff, kappa_points
from ..context import (
    TREND_RULE,
    NotRun,
    ThesisContext,
    Verdict,
    iu_p,
    mean_text,
    three_way,
    trend,
    with_data,
    with_effect,
)
from ..effects import COUNT, MANN_WHITNEY, SPEARMAN, wilson
from ..series import same_runs, settle_episodes
from .registry import claim


def distinct_kappa_jobs(ctx: ThesisContext) -> tuple[list, list[list[float]]]:
    """The level-1 jobs of the κ sweep, one per distinct run (its smallest κ), by κ; and the
    κ values of every group of two or more identical runs."""
    jobs = sorted((j for j in ctx.jobs.get("kappa_tradeoff", []) if str(j.get("level")) == "1"),
                  key=lambda j: j.get("kappa"))
    groups = same_runs(jobs)
    same = [[float(j.get("kappa")) for j in g] for g in groups if len(g) > 1]
    return sorted((g[0] for g in groups), key=lambda j: j.get("kappa")), same


def kappa_trend_jobs(ctx: ThesisContext) -> tuple[list, list[list[float]]]:
    """distinct_kappa_jobs, for a rule that needs two distinct runs at least (else NotRun)."""
    jobs, same = distinct_kappa_jobs(ctx)
    if len(jobs) < 2:
        raise NotRun
    return jobs, same


def same_text(same: list[list[float]]) -> str:
    """Which κ values are one run, as text."""
    if not same:
        return "no two κ values are the same run"
    return "; ".join("κ = " + ", ".join(f"{k:g}" for k in g) + " are one run (bit-identical "
                     f"episodes.npz), counted once as κ = {g[0]:g}" for g in same)


@claim("kappa_reward_rises_safety_falls", tests=(SPEARMAN, MANN_WHITNEY,))
def rule_kappa_trend(ctx: ThesisContext, c) -> Verdict:
    """§7.2: a higher κ gives a higher r_avg and a lower safety (higher safmet)."""
    jobs, same = kappa_trend_jobs(ctx)
    pts = kappa_points(jobs)
    ks = [p["kappa"] for p in pts]
    vr, nr, tr = trend(ks, [p["r_avg"] for p in pts], up=True)
    vs, ns, ts = trend(ks, [p["safmet"] for p in pts], up=True)  # 1/safmet falls = safmet rises
    v = three_way(vr == vs == "holds", "does not hold" in (vr, vs))
    tests = tr + ts
    nums = (f"r_avg rises with κ: {vr} ({nr}); safety falls (safmet rises) with κ: {vs} ({ns}). "
            "r_avg by κ: " + ", ".join(f"{p['kappa']:g}: {fmt_ci(p['r_avg'])}" for p in pts) +
            ". safmet by κ: " + ", ".join(f"{p['kappa']:g}: {fmt_ci(p['safmet'])}" for p in pts)
            + f". {same_text(same)}")
    return Verdict(v, "each half (r_avg rises; safmet rises, i.e. 1/safmet falls) by the trend rule "
                   "(" + TREND_RULE + "); the claim holds if both halves hold, does not hold if "
                   "either does not", nums, "" if v == "holds" else f"r_avg: {vr}; safmet: {vs}",
                   "largest of the one-sided p-values of both halves",
                   max(t["p_value"] for t in tests if t["p_value"] is not None), tests)


@claim("kappa_best_tradeoff_10_15", tests=(COUNT,))
def rule_kappa_best(ctx: ThesisContext, c) -> Verdict:
    """§7.2: the best performance–safety trade-off lies at κ between 10 and 15."""
    jobs, same = kappa_trend_jobs(ctx)
    lo, hi = (c.get("params") or {}).get("range", [10, 15])
    pts = kappa_points(jobs)
    bt = best_tradeoff(pts)
    if bt is None:
        return Verdict("unclear", "", "r_avg or safmet undefined")
    inside = lo <= bt["kappa"] <= hi
    ps = bt["per_seed"]
    k_in = sum(lo <= k <= hi for k in ps)
    maj = k_in * 2 >= len(ps) if ps else inside
    v = three_way(inside and maj, not inside and not maj)
    share = k_in / len(ps) if ps else float(inside)
    dist = ", ".join(f"{p['kappa']:g}: {d:.2f}" for p, d in zip(pts, bt["distance"]))
    return with_effect(Verdict(v, f"best trade-off = the κ closest (Euclidean) to the utopia point (1, 1) after "
                   f"min–max normalising mean r_avg (1 = best) and mean safmet (1 = lowest) over the "
                   f"distinct runs of the sweep; holds if that κ is in [{lo:g}, {hi:g}] and at least "
                   f"half of the seeds, each normalised on its own, pick a κ in [{lo:g}, {hi:g}]; "
                   "does not hold if neither; else unclear",
                   f"best κ = {bt['kappa']:g}; per seed: {', '.join(f'{k:g}' for k in ps)} "
                   f"({k_in}/{len(ps)} in range); distance to utopia by κ: {dist}; {same_text(same)}",
                   "" if v == "holds" else f"best κ {bt['kappa']:g}, {k_in}/{len(ps)} seeds in range",
                   statistic=f"best κ = {bt['kappa']:g}; seeds whose own best κ is in "
                   f"[{lo:g}, {hi:g}]: {k_in}/{len(ps)}"),
        share, 0.5, "at least", list(wilson(k_in, len(ps))) if ps else None,
        f"share of seeds whose own best trade-off κ is in [{lo:g}, {hi:g}]")


@claim("convergence_earlier_with_kappa", tests=(SPEARMAN, MANN_WHITNEY,))
def rule_convergence_earlier(ctx: ThesisContext, c) -> Verdict:
    """§7.2: the reward settles to its baseline earlier for a higher κ."""
    jobs, same = kappa_trend_jobs(ctx)
    ks, eps = [], []
    for j in jobs:
        e = with_data(settle_episodes(j))
        ks.append(float(j.get("kappa")))
        eps.append(e)
    v, nums, tests = trend(ks, eps, up=False)
    return Verdict(v, "a seed's reward settles at the end of the first 100-episode block from "
                   "which every later block mean stays within 10% of the curve's range (largest − "
                   "smallest block mean) of its end level (the mean of the last 500 episodes); "
                   "that episode falls with κ by the trend rule (" + TREND_RULE + ")",
                   "settling episode by κ: " + ", ".join(
                       f"{k:g}: {mean_text(e)}" for k, e in zip(ks, eps)) + f"; {nums}; "
                   + same_text(same), "" if v == "holds" else "the settling episode does not "
                   "fall significantly with κ", "largest of the two one-sided p-values "
                   "(intersection–union test)", iu_p(tests), tests)

