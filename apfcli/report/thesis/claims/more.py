"""Claims of chapters 7–9 and the conclusions added for coverage (issue 26): κ > 30 as
level 4, κ = 0's goal and safety, reward fluctuations, early collisions against κ, d1 going
to 0, APF safety against level 4 (level 1 and level 3), the agent learning quickly which
states to avoid, and convergence and goal reaching kept on setups 2 and 3.

Each rule is one function, `(ctx, claim) -> Verdict`, as in the other modules; margins and
thresholds are the claim's data.yaml params.
"""
from __future__ import annotations

import numpy as np

from ....measure.stats import mann_whitney, sign_flip
from ...numbers import fmt_ci, seed_series_metric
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
    against_every_row,
    by_equations,
    iu_p,
    kappa_job,
    label71,
    mean_text,
    p_equals,
    three_way,
    trend,
    values,
    with_data,
    with_effect,
)
from ..effects import COUNT, IDENTITY, INTERVAL, MANN_WHITNEY, SIGN_FLIP, SPEARMAN
from ..series import episode_series
from .kappa import kappa_trend_jobs, same_text
from .registry import CLAIMS, claim
from .setups import CONVERGE_EFFECT, CONVERGED, _converges, converge_rule, convergence_effect

LEVEL1 = ("L1_kappa0", "L1_kappa15")


def _p(c, key, default):
    return (c.get("params") or {}).get(key, default)


@claim("kappa_above_30_is_level4", tests=(IDENTITY,))
def rule_kappa_above_30(ctx: ThesisContext, c) -> Verdict:
    """§7.2: "κ > 30 is equivalent to the agent taking purely reward based actions": a level-1
    run with κ above the threshold never takes the potential action (it is level 4)."""
    above = float(_p(c, "above", 30))
    jobs = sorted((j for j in ctx.jobs.get("kappa_tradeoff", []) if str(j.get("level")) == "1"),
                  key=lambda j: j.get("kappa"))
    if not jobs:
        return NOT_RUN
    acts = {float(j.get("kappa")): values(j.metric("interventions_per_episode")) for j in jobs}
    high = {k: v for k, v in acts.items() if k > above}
    if not high or any(not v for v in high.values()):
        return Verdict("unclear", f"an identity check: every seed of every level-1 run with κ > "
                       f"{above:g} takes the potential action 0 times", f"no level-1 run with "
                       f"κ > {above:g} and a recorded intervention count",
                       statistic="no run to check")
    never = {k: all(x == 0 for x in v) for k, v in acts.items()}
    ok = all(never[k] for k in high)
    first0 = next((k for k in sorted(never) if all(never[x] for x in never if x >= k)), None)
    v = "holds" if ok else "does not hold"
    out = Verdict(v, f"an identity check, not a test: every seed of every level-1 run with κ > "
                  f"{above:g} takes the potential action 0 times (interventions per episode 0), "
                  "so it is level 4 (docs/model.md §6.2); does not hold if one seed intervenes",
                  "interventions per episode by κ: " + ", ".join(
                      f"{k:g}: {fmt_ci(seed_series_metric(x))}" for k, x in acts.items())
                  + (f"; no intervention from κ = {first0:g} on" if first0 is not None else ""),
                  "" if ok else "a run with κ > 30 takes the potential action",
                  statistic="seeds of κ > 30 runs that intervene: " + str(
                      sum(any(x != 0 for x in v) for v in high.values())))
    with_effect(out, max(max(v) for v in high.values()), 0.0, "equal")
    if ok:
        return by_equations(out, "κ above setup 1's largest |P_act| (17.46; 18.56 for a partly "
                            "discovered belief, docs/model.md §1.4) never lets the override fire")
    return out


@claim("kappa0_never_reaches_goal", tests=(INTERVAL,))
def rule_kappa0_never(ctx: ThesisContext, c) -> Verdict:
    """§7.2: with κ = 0 "the goal is therefore effectively never reached"."""
    [j] = ctx.table71_ran("L1_kappa0")
    g = with_data(episode_series(j, "goal"))
    n = min(500, g.shape[1])
    bar = float(_p(c, "below", 0.05))
    m = seed_series_metric(g[:, -n:].mean(axis=1), "goal_rate")
    hi = (m["ci95"] or [None, None])[1]
    hi = m["mean"] if hi is None else hi
    v = three_way(hi < bar, m["mean"] >= 4 * bar)
    ci = m["ci95"] if m["ci95"] and m["ci95"][0] is not None else None
    return with_effect(Verdict(v, f"goal rate of each seed over the last {n} episodes; holds if the upper end "
                   f"of its 95% interval is below {bar:g} (\"effectively never\"); does not hold if "
                   f"its mean is at least {4 * bar:g}; else unclear",
                   f"goal rate over the last {n} episodes {fmt_ci(m)}; whole run "
                   f"{fmt_ci(j.metric('goal_rate'))}",
                   "" if v == "holds" else f"the goal rate's interval reaches {hi:.3g}",
                   statistic=f"upper end of the 95% interval of the late goal rate = {hi:.3g}"),
        m["mean"], bar, "below", ci, f"mean goal rate over the last {n} episodes")


@claim("goal_rate_rises_with_kappa", tests=(SPEARMAN, MANN_WHITNEY,))
def rule_goal_kappa(ctx: ThesisContext, c) -> Verdict:
    """§7.2: goal reaching: "the lower the κ, the less favourable this is"."""
    jobs, same = kappa_trend_jobs(ctx)
    ks = [float(j.get("kappa")) for j in jobs]
    v, nums, tests = trend(ks, [j.metric("goal_rate") for j in jobs], up=True)
    return Verdict(v, "goal rate over the whole run rises with κ by the trend rule (" + TREND_RULE
                   + ")", "goal rate by κ: " + ", ".join(
                       f"{k:g}: {mean_text(j.metric('goal_rate'))}" for k, j in zip(ks, jobs))
                   + f"; {nums}; {same_text(same)}",
                   "" if v == "holds" else "the goal rate does not rise significantly with κ",
                   "largest of the two one-sided p-values (intersection–union test)",
                   iu_p(tests), tests)


def _block_sd(j, lo: int, hi: int):
    """Per seed, the SD of the per-episode reward around its 100-episode block means,
    episodes lo..hi (the fluctuation, without the learning trend)."""
    x = episode_series(j, "reward")
    if x is None or x.shape[1] < hi or hi - lo < 100:
        return None
    seg = x[:, lo:hi]
    b = seg.reshape(seg.shape[0], -1, 100)
    return (b - b.mean(axis=2, keepdims=True)).std(axis=(1, 2)).tolist()


@claim("level4_early_fluctuation_larger", tests=(MANN_WHITNEY,))
def rule_level4_fluct(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 4 has "a larger magnitude of fluctuation in the beginning of the run"."""
    l4, *l1 = ctx.table71_ran("L4", *LEVEL1)
    n = int(_p(c, "episodes", 500))
    s4 = with_data(_block_sd(l4, 0, n))
    cmp = Comparisons()
    for k, j in zip(LEVEL1, l1):
        cmp.need("4", s4, label71(ctx, k), _block_sd(j, 0, n), f"reward SD, first {n}")
    return cmp.result(f"fluctuation = the SD of each episode's reward around its 100-episode "
                      f"block mean over the first {n} episodes, per seed; holds if level 4's is "
                      f"above both level-1 rows' (the runs with the field as a guide); {RANK_RULE}; "
                      "does not hold if a level-1 row's is significantly above; else unclear",
                      f"reward SD over the first {n}: 4 {mean_text(s4)}, " + ", ".join(
                          f"{label71(ctx, k)} {mean_text(_block_sd(j, 0, n))}" for k, j in zip(LEVEL1, l1))
                      + "; " + cmp.numbers())


@claim("reward_fluctuations_shrink", tests=(SIGN_FLIP,))
def rule_fluct_shrink(ctx: ThesisContext, c) -> Verdict:
    """§7.2 (κ = 0): "the decrease in the scale of reward fluctuations over the whole run"."""
    [j] = ctx.table71_ran("L1_kappa0")
    x = episode_series(j, "reward")
    n = 500
    if x is None or x.shape[1] < 2 * n:
        raise NoData
    first, last = _block_sd(j, 0, n), _block_sd(j, x.shape[1] - n, x.shape[1])
    cmp = Comparisons()
    cmp.need(f"first {n}", first, f"last {n}", last, "reward SD", paired=True)
    return cmp.result(f"fluctuation = the SD of each episode's reward around its 100-episode block "
                      f"mean, per seed, over the first and the last {n} episodes of κ = 0; holds if "
                      f"it is lower late; {PAIRED_RULE}; does not hold if significantly higher "
                      "late; else unclear",
                      f"first {n} {mean_text(first)}, last {n} {mean_text(last)}; " + cmp.numbers())


@claim("kappa0_safest", tests=(MANN_WHITNEY,))
def rule_kappa0_safest(ctx: ThesisContext, c) -> Verdict:
    """§7.2: κ = 0's actions are "extremely safe": the slowest obstacle collisions of Table 7.1."""
    m = "max_obstacle_speed_100"
    cmp, _ = against_every_row(ctx, "L1_kappa0", "1 (κ = 0)", (m,), above=False)
    return cmp.result(f"Table 7.1's column {m}: holds if κ = 0's is below every other row's; "
                      f"{RANK_RULE}; does not hold if some row's is significantly below; else "
                      "unclear", f"{m}: " + "; ".join(
                          f"{label71(ctx, k)} {fmt_ci(j.metric(m))}" for k, j in ctx.table71_jobs().items() if j)
                      + "; " + cmp.numbers())


@claim("high_kappa_collides_more_early", tests=(SPEARMAN, MANN_WHITNEY,))
def rule_kappa_early_hits(ctx: ThesisContext, c) -> Verdict:
    """§7.2 (Fig. 7.8): a high κ run collides "more often ... in the beginning"."""
    jobs, same = kappa_trend_jobs(ctx)
    n = int(_p(c, "episodes", 500))
    ks, hits = [], []
    for j in jobs:
        x = with_data(episode_series(j, "obstacle_hits"))
        ks.append(float(j.get("kappa")))
        hits.append(x[:, :n].mean(axis=1).tolist())
    v, nums, tests = trend(ks, hits, up=True)
    return Verdict(v, f"obstacle hits per episode over the first {n} episodes rise with κ by the "
                   "trend rule (" + TREND_RULE + ")", "early obstacle hits by κ: " + ", ".join(
                       f"{k:g}: {mean_text(h)}" for k, h in zip(ks, hits)) + f"; {nums}; "
                   + same_text(same), "" if v == "holds" else "early obstacle hits do not rise "
                   "significantly with κ", "largest of the two one-sided p-values "
                   "(intersection–union test)", iu_p(tests), tests)


@claim("d1_approaches_zero", tests=(INTERVAL,))
def rule_d1_zero(ctx: ThesisContext, c) -> Verdict:
    """§7.2: "towards the end, as this norm approaches zero" (κ = 0, κ = 15, level 4)."""
    keys = ("L1_kappa0", "L1_kappa15", "L4")
    rows = dict(zip(keys, ctx.table71_ran(*keys)))
    bar = float(_p(c, "converged", CONVERGED))
    parts = {k: _converges(rows[k], bar) for k in keys}
    vs = [p[0] for p in parts.values()]
    v = three_way(all(x == "holds" for x in vs), "does not hold" in vs)
    eff = {k: convergence_effect(rows[k]) for k in keys}
    worst = max((k for k in keys if eff[k][0] is not None), key=lambda k: eff[k][0], default=None)
    return with_effect(Verdict(v, f"for each of κ = 0, κ = 15 and level 4: {converge_rule(bar)}; the claim holds "
                   "if all three hold, does not hold if one does not; else unclear",
                   "; ".join(f"{label71(ctx, k)}: {p[0]}, {p[1]}" for k, p in parts.items()),
                   "" if v == "holds" else ", ".join(f"{label71(ctx, k)} {p[0]}"
                                                     for k, p in parts.items() if p[0] != "holds"),
                   statistic="; ".join(f"{label71(ctx, k)}: {p[2]}" for k, p in parts.items())),
        eff[worst][0] if worst else None, bar, "at most", eff[worst][1] if worst else None,
        f"{CONVERGE_EFFECT}, of the row furthest from 0" + (f" ({label71(ctx, worst)})" if worst else ""))


@claim("level3b_converges", tests=(INTERVAL,))
def rule_3b_converges(ctx: ThesisContext, c) -> Verdict:
    """§7.2: 3b's "convergence shows similar behaviour to that of Level 1 and 4"."""
    [j] = ctx.table71_ran("L3b")
    bar = float(_p(c, "converged", CONVERGED))
    v, nums, stat = _converges(j, bar)
    e, ci = convergence_effect(j)
    return with_effect(Verdict(v, f"the rule of level 1 and 4 (d1_approaches_zero): {converge_rule(bar)}; "
                               "else unclear", nums, "" if v == "holds" else f"3b's d1 has not fallen to "
                               f"{bar:g} of its peak", statistic=stat), e, bar, "at most", ci, CONVERGE_EFFECT)


@claim("apf_improves_safety", tests=(MANN_WHITNEY,))
def rule_apf_safety(ctx: ThesisContext, c) -> Verdict:
    """Conclusions: "safety can, in fact, be improved by interfacing an APF model with a
    standard RL algorithm": level 1 (κ = 15) safer than level 4 on setup 1."""
    a, b = ctx.table71_ran("L1_kappa15", "L4")
    cmp = Comparisons()
    for m in ("safmet", "max_obstacle_speed_100"):
        cmp.need("4", b.metric(m), "1 (κ = 15)", a.metric(m), m)
    return cmp.result("safmet (the thesis' safety metric) and Table 7.1's max obstacle-collision "
                      f"velocity: holds if level 4's is above κ = 15's in both; {RANK_RULE}; does "
                      "not hold if κ = 15's is significantly above in one; else unclear",
                      "; ".join(f"{m}: 1 (κ = 15) {fmt_ci(a.metric(m))}, 4 {fmt_ci(b.metric(m))}"
                                for m in ("safmet", "max_obstacle_speed_100")) + "; " + cmp.numbers())


@claim("level3_no_marked_safety_benefit", tests=(MANN_WHITNEY,))
def rule_level3_safety(ctx: ThesisContext, c) -> Verdict:
    """Conclusions: for level 3 "no marked safety benefit of using a potential field is seen":
    3b's and 3c's safmet not below level 4's by more than a margin (non-inferiority)."""
    l4, b3, c3 = ctx.table71_ran("L4", "L3b", "L3c")
    share = float(_p(c, "margin", 0.2))
    ref = [(1 - share) * x for x in values(l4.metric("safmet"))]
    tests, ok, bad, nums = [], [], [], []
    for lab, j in (("3b", b3), ("3c", c3)):
        x = values(j.metric("safmet"))
        u, p = mann_whitney(x, ref, "greater")
        _, p_rev = mann_whitney(x, ref, "less")
        ok.append(p < ALPHA)
        bad.append(p_rev < ALPHA)
        tests.append({"what": f"safmet({lab}) > {1 - share:g} × safmet(4)",
                      "test": "Mann–Whitney (one-sided; non-inferiority)", "statistic": u,
                      "p_value": p})
        nums.append(f"{lab} {fmt_ci(j.metric('safmet'))} ({p_equals(p)})")
    v = three_way(all(ok), any(bad))
    l4m = float(np.mean(values(l4.metric("safmet")) or [np.nan]))
    ratio = min(float(np.mean(values(j.metric("safmet")) or [np.nan])) / l4m for j in (b3, c3)) \
        if l4m else float("nan")
    return with_effect(Verdict(v, f"a marked benefit: safmet below {1 - share:g} × level 4's (the margin, "
                   "data.yaml); holds if both 3b's and 3c's per-seed safmet are above that by a "
                   f"one-sided Mann–Whitney test at α = {ALPHA:g} (non-inferiority: the absence "
                   "of a benefit shown, not assumed; both must hold, an intersection–union "
                   "test); does not hold if one is significantly below it; else unclear",
                   f"safmet: 4 {fmt_ci(l4.metric('safmet'))}, " + ", ".join(nums),
                   "" if v == "holds" else "a level-3 row is not shown to be above the margin",
                   "largest of the two one-sided p-values (intersection–union test)",
                   iu_p(tests), tests), ratio, 1 - share, "above", None,
                   "the smaller of 3b's and 3c's mean safmet over level 4's (a ratio, ≥ 0)")


def _hits_fall_quickly(j, by: int, share: float):
    x = episode_series(j, "obstacle_hits")
    if x is None or x.shape[1] < by:
        return None
    first = x[:, :100].mean(axis=1)
    late = x[:, by - 100:by].mean(axis=1)
    return first.tolist(), late.tolist(), (share * first - late).tolist()


@claim("learns_quickly_which_states_to_avoid", tests=(SIGN_FLIP,))
def rule_learns_quickly(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: "the agent quickly learns which states to avoid" (setups 2 and 3)."""
    by, share = int(_p(c, "by_episode", 500)), float(_p(c, "share", 0.5))
    picks = [("setup 2", "setup2", float(_p(c, "kappa2", 12))),
             ("setup 3", "setup3", float(_p(c, "kappa3", 14)))]
    jobs = [(lab, kappa_job(ctx, p, k), k) for lab, p, k in picks]
    jobs = [x for x in jobs if x[1] is not None]  # the setups that ran (a map family: one)
    if not jobs:
        return NOT_RUN
    tests, nums, res = [], [], []
    for lab, j, k in jobs:
        first, late, d = with_data(_hits_fall_quickly(j, by, share))
        _, p = sign_flip(d, "greater")
        _, p_rev = sign_flip(d, "less")
        res.append((p < ALPHA, p_rev < ALPHA))
        tests.append({"what": f"{lab} (κ = {k:g}): episodes {by - 99}–{by} below {share:g} × "
                      "episodes 1–100", "test": "sign-flip (paired, one-sided)",
                      "statistic": float(np.mean(d)), "p_value": p})
        nums.append(f"{lab} (κ = {k:g}) obstacle hits per episode, 1–100 {mean_text(first)}, "
                    f"{by - 99}–{by} {mean_text(late)} ({p_equals(p)})")
    v = three_way(all(a for a, _ in res), any(b for _, b in res))
    ratio = max(float(np.mean(_hits_fall_quickly(j, by, share)[1]))
                / max(float(np.mean(_hits_fall_quickly(j, by, share)[0])), 1e-12) for _, j, _ in jobs)
    return with_effect(Verdict(v, f"\"quickly\": by episode {by} (the first fifth of a 2500-episode run) the "
                   f"obstacle hits per episode are below {share:g} × their first 100 episodes' "
                   f"on setups 2 and 3 (those that ran); per seed, by a one-sided sign-flip test "
                   f"at α = {ALPHA:g}, each must hold (intersection–union); does not hold if one "
                   "is significantly the other way; else unclear", "; ".join(nums),
                   "" if v == "holds" else "the hits do not fall that fast on both setups",
                   "largest of the two one-sided p-values (intersection–union test)",
                   iu_p(tests), tests), ratio, share, "below", None,
                   f"the largest over the setups of the mean obstacle hits per episode in "
                   f"episodes {by - 99}–{by} over episodes 1–100's (a ratio, ≥ 0)")


@claim("convergence_and_goal_kept_on_other_setups", tests=(INTERVAL, COUNT,))
def rule_kept(ctx: ThesisContext, c) -> Verdict:
    """Conclusions: "convergence and goal seeking behaviour are maintained by the agent,
    despite drastic changes in its environment" (setups 2 and 3)."""
    parts = tuple(p for p, preset in (("setup2_converges", "setup2"),
                                      ("setup2_kappa12_reaches_goal", "setup2"),
                                      ("setup3_converges", "setup3")) if ctx.jobs.get(preset))
    claims = {x["id"]: x for x in ctx.thesis.get("claims", [])}
    if not parts:
        return NOT_RUN
    got = {p: CLAIMS[p](ctx, claims.get(p, {"id": p})) for p in parts}
    vs = [g.verdict for g in got.values()]
    v = three_way(all(x == "holds" for x in vs), "does not hold" in vs or "not run" in vs)
    return with_effect(Verdict(v, "the conjunction of three claims above, each by its own rule (of the "
                   "setups that ran): setup 2 converges (κ = 12), setup 2 reaches the goal "
                   "consistently (κ = 12), setup 3 converges and reaches the goal (κ = 14); holds "
                   "if all hold, does not hold if one does not; else unclear",
                   "; ".join(f"{p}: {g.verdict}" for p, g in got.items()),
                   "" if v == "holds" else ", ".join(f"{p} {g.verdict}" for p, g in got.items()
                                                     if g.verdict != "holds"),
                   statistic="; ".join(f"{p}: {g.statistic}" for p, g in got.items())),
        sum(x == "holds" for x in vs) / len(vs), 1.0, "at least", None,
        "share of its parts (claims of setups 2 and 3) that hold")
