"""Claims on levels 3b and 3c in setup 1 (thesis §7.2, Figs. 7.9–7.10, Table 7.1; preset
table7_1): 3c worst and most colliding, what 3c and 3b learn, and 3b beside level 1 κ = 15.
"""
from __future__ import annotations

from ....measure.stats import mann_whitney, sign_flip
from ...numbers import fmt_ci, fnum, seed_series_metric
from ..context import (
    ALPHA,
    PAIRED_RULE,
    RANK_RULE,
    Comparisons,
    ThesisContext,
    Verdict,
    against_every_row,
    ci_order_text,
    p_equals,
    rows71,
    three_way,
    values,
    with_data,
    with_effect,
)
from ..effects import MANN_WHITNEY, SIGN_FLIP
from ..series import early_late
from .registry import claim

COLUMNS = ("max_obstacle_speed_100", "max_obstacle_hits_100", "max_wall_speed_100",
           "max_wall_hits_100")  # Table 7.1's collision columns
MARGINAL = 0.25  # default margins; a claim's data.yaml params.margin overrides them
SIMILAR = 0.10  # "very similar": a share of the level-1 range (κ = 0 to level 4)


@claim("level3c_worst", tests=(MANN_WHITNEY,))
def rule_3c_worst(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 3c almost never reaches the goal: the worst "in this sense"."""
    cmp, c3 = against_every_row(ctx, "L3c", "3c", ("goal_rate",), above=False, what="goal rate")
    nums = f"goal rate: {rows71(ctx, 'goal_rate')}; " + cmp.numbers()
    k0 = ctx.table71_jobs().get("L1_kappa0")
    if k0 is not None and k0.metric("r_avg")["mean"] and c3.metric("r_avg")["mean"] is not None:
        t = {r["key"]: r["values"]["r_avg"] for r in ctx.thesis["table7_1"]["rows"]}
        ratio = c3.metric("r_avg")["mean"] / k0.metric("r_avg")["mean"]
        nums += (f". Beside it, r_avg: the toolkit's 3c {fmt_ci(c3.metric('r_avg'))} is "
                 f"{ratio:.1f}× κ = 0's {fmt_ci(k0.metric('r_avg'))}, while the thesis' Table 7.1 has "
                 f"them nearly equal ({fnum(t.get('L3c'))} vs {fnum(t.get('L1_kappa0'))})")
    return cmp.result("the thesis' \"in this sense\" is reaching the goal: holds if 3c's goal rate "
                      f"(whole run) is below every other row's; {RANK_RULE}; does not hold if "
                      "some row's is significantly below 3c's; else unclear", nums)


@claim("level3c_most_collisions", tests=(MANN_WHITNEY,))
def rule_3c_collisions(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 3c's average obstacle collisions are higher than every other setting's."""
    cmp, _ = against_every_row(ctx, "L3c", "3c", ("obstacle_hits_per_episode", "mean_obstacle_speed"),
                               above=True)
    nums = "; ".join(f"{m}: {rows71(ctx, m)}" for m in (
        "obstacle_hits_per_episode", "mean_obstacle_speed", "max_obstacle_speed_100",
        "max_obstacle_hits_100"))
    return cmp.result("\"the average value\": the run means of the obstacle collisions, number "
                      "(hits per episode) and speed (mean per-episode collision speed); holds if "
                      f"3c is above every other row in both; {RANK_RULE}; does not hold if some "
                      "row is significantly above 3c; else unclear", nums + "; " + cmp.numbers())


@claim("level3c_collisions_decrease", tests=(SIGN_FLIP,))
def rule_3c_decrease(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 3c's obstacle collisions fall in number and velocity over the run."""
    [c3] = ctx.table71_ran("L3c")
    cmp = Comparisons()
    nums = []
    for name, what in (("obstacle_hits", "obstacle hits per episode"),
                       ("obstacle_speed", "mean obstacle-collision speed")):
        first, last, n = with_data(early_late(c3, name))
        cmp.need(f"first {n}", first, f"last {n}", last, what, paired=True)
        nums.append(f"{what}: first {n} {fmt_ci(seed_series_metric(first, name))}, last {n} "
                    f"{fmt_ci(seed_series_metric(last, name))}")
    return cmp.result(f"holds if both are lower over the last 500 episodes than over the first "
                      f"500; {PAIRED_RULE}; does not hold if one is significantly higher late; else "
                      "unclear", "; ".join(nums) + "; " + cmp.numbers())


@claim("level3c_reward_marginal", tests=(SIGN_FLIP,))
def rule_3c_marginal(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 3c's reward changes only marginally over the run (minimal learning)."""
    c3, l4 = ctx.table71_ran("L3c", "L4")
    e3, e4 = with_data(early_late(c3, "reward")), with_data(early_late(l4, "reward"))
    d3 = [b - a for a, b in zip(e3[0], e3[1])]
    d4 = [b - a for a, b in zip(e4[0], e4[1])]
    share = float((c.get("params") or {}).get("margin", MARGINAL))
    bar = abs(share * seed_series_metric(d4)["mean"])
    # equivalence by two one-sided tests: inside (−bar, bar) needs both; outside, either
    _, p_below_top = sign_flip([d - bar for d in d3], "less")
    _, p_above_floor = sign_flip([d + bar for d in d3], "greater")
    _, p_over = sign_flip([d - bar for d in d3], "greater")
    _, p_under = sign_flip([d + bar for d in d3], "less")
    p = max(p_below_top, p_above_floor)
    v = three_way(p < ALPHA, min(p_over, p_under) < ALPHA)
    n = e3[2]
    m3 = seed_series_metric(d3)["mean"]
    tests = [{"what": f"3c's change < +{share:g} × level 4's improvement",
              "test": "sign-flip (one-sided)", "statistic": m3 - bar, "p_value": p_below_top},
             {"what": f"3c's change > −{share:g} × level 4's improvement",
              "test": "sign-flip (one-sided)", "statistic": m3 + bar, "p_value": p_above_floor}]
    return with_effect(Verdict(v, f"change = mean reward of the last {n} episodes − of the first {n}, per seed; "
                   f"\"marginal\": within ± {share:g} × level 4's mean improvement (the margin, "
                   "data.yaml); holds if "
                   "3c's change is inside that band by two one-sided sign-flip tests (an "
                   f"equivalence test) at α = {ALPHA:g}; does not hold if it is significantly "
                   "outside it (a large gain, or a large loss: not a marginal improvement); else "
                   "unclear",
                   f"change: 3c {fmt_ci(seed_series_metric(d3))}, level 4 {fmt_ci(seed_series_metric(d4))}"
                   f", so the band is ± {fnum(bar)}; inside: {p_equals(p)}; above it: "
                   f"{p_equals(p_over)}; below it: {p_equals(p_under)}",
                   "" if v == "holds" else (
                       f"3c's change {fnum(m3)} lies outside ± {fnum(bar)}" if v == "does not hold"
                       else f"3c's change {fnum(m3)} is not clearly inside ± {fnum(bar)}"),
                   "equivalence: the larger of the two one-sided sign-flip p-values", p, tests),
        m3, bar, "inside ±")


@claim("level3b_learns_to_reach_goal", tests=(SIGN_FLIP,))
def rule_3b_learns(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 3b learns to reach the goal more often over the run."""
    [b3] = ctx.table71_ran("L3b")
    first, last, n = with_data(early_late(b3, "goal"))
    cmp = Comparisons()
    cmp.need(f"last {n}", last, f"first {n}", first, "goal rate", paired=True)
    return cmp.result(f"holds if 3b's goal rate over the last {n} episodes is above that of the "
                      f"first {n}; {PAIRED_RULE}; does not hold if significantly below; else unclear",
                      f"goal rate, first {n} {fmt_ci(seed_series_metric(first, 'goal'))}, last {n} "
                      f"{fmt_ci(seed_series_metric(last, 'goal'))}; " + cmp.numbers())


@claim("level1_k15_similar_reward_to_3b", tests=(MANN_WHITNEY,))
def rule_l1k15_vs_3b(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 1 κ = 15 and level 3b have very similar mean rewards."""
    a, b, k0, l4 = ctx.table71_ran("L1_kappa15", "L3b", "L1_kappa0", "L4")
    ma, mb = a.metric("r_avg"), b.metric("r_avg")
    xa, xb = values(ma), values(mb)
    share = float((c.get("params") or {}).get("margin", SIMILAR))
    scale = abs(l4.metric("r_avg")["mean"] - k0.metric("r_avg")["mean"])
    bar = share * scale
    # equivalence (TOST) by two one-sided Mann–Whitney tests on κ = 15's values shifted by the margin
    _, p_lo = mann_whitney([x + bar for x in xa], xb, "greater")  # a − b > −bar
    _, p_hi = mann_whitney([x - bar for x in xa], xb, "less")  # a − b < +bar
    _, p_out_lo = mann_whitney([x + bar for x in xa], xb, "less")
    _, p_out_hi = mann_whitney([x - bar for x in xa], xb, "greater")
    p = max(p_lo, p_hi)
    v = three_way(p < ALPHA, min(p_out_lo, p_out_hi) < ALPHA)
    diff = ma["mean"] - mb["mean"]
    note = ("" if v == "holds" else
            f"Δ = {diff:.4g} lies significantly outside ± {bar:.4g}" if v == "does not hold" else
            f"Δ = {diff:.4g} is not shown to lie inside ± {bar:.4g} ({p_equals(p)})")
    tests = [{"what": f"r_avg(1, κ = 15) − r_avg(3b) > −{bar:.4g}", "test": "Mann–Whitney (one-sided, shifted)",
              "statistic": None, "p_value": p_lo},
             {"what": f"r_avg(1, κ = 15) − r_avg(3b) < +{bar:.4g}", "test": "Mann–Whitney (one-sided, shifted)",
              "statistic": None, "p_value": p_hi}]
    return with_effect(Verdict(v, f"\"very similar\": the difference within ± {share:g} × the level-1 range, "
                   "|r_avg(level 4) − r_avg(κ = 0)| (the margin, data.yaml; a fixed scale that 3c "
                   "cannot stretch); holds if two one-sided Mann–Whitney tests on the per-seed "
                   f"r_avg, shifted by the margin, both reject at α = {ALPHA:g} (an equivalence "
                   "test, TOST: similarity shown, not assumed from a non-significant difference); "
                   "does not hold if the difference lies significantly outside the margin; else "
                   "unclear",
                   f"{ci_order_text('1 (κ = 15)', ma, '3b', mb)}; Δ = {diff:.4g}, the margin "
                   f"± {bar:.4g} ({share:g} × {scale:.4g}); inside: {p_equals(p)}; outside: "
                   f"{p_equals(min(p_out_lo, p_out_hi))}; the thesis: −511.7 vs −511.6",
                   note, "equivalence (TOST): the larger of the two one-sided p-values", p, tests),
        diff, bar, "inside ±")


@claim("kappa15_fewer_collisions_than_3b", tests=(MANN_WHITNEY,))
def rule_k15_vs_3b_collisions(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 1 κ = 15 collides less than level 3b on Table 7.1's collision columns."""
    a, b = ctx.table71_ran("L1_kappa15", "L3b")
    cmp = Comparisons()
    for m in COLUMNS:
        cmp.need("3b", b.metric(m), "1 (κ = 15)", a.metric(m), m)
    return cmp.result("Table 7.1's four collision columns (obstacle and wall, max velocity and "
                      f"max number): holds if 3b is above κ = 15 in all four; {RANK_RULE}; does "
                      "not hold if κ = 15 is significantly above 3b in one; else unclear",
                      "; ".join(f"{m}: {ci_order_text('1 (κ = 15)', a.metric(m), '3b', b.metric(m))}"
                                for m in COLUMNS) + "; " + cmp.numbers())
