"""Claims on levels 1 and 4 in setup 1 (thesis §7.2, Figs. 7.5–7.7, Table 7.1; preset table7_1).

Every comparison is a one-sided rank test on per-seed values at α (context.Comparisons):
Mann–Whitney between two runs, a sign-flip test between two parts of the same seeds' runs.
"""
from __future__ import annotations

from ...numbers import fmt_ci, seed_series_metric
from ..context import (
    PAIRED_RULE,
    RANK_RULE,
    Comparisons,
    ThesisContext,
    Verdict,
    against_every_row,
    label71,
    rows71,
    three_way,
    with_data,
    with_effect,
)
from ..effects import COUNT, INTERVAL, MANN_WHITNEY, SIGN_FLIP
from ..series import d1_shapes, early_late, episode_series
from .registry import claim

LEVEL_1_4 = ("L1_kappa0", "L1_kappa15", "L4")  # the "three settings" of Figs. 7.5–7.7


@claim("level4_best_reward", tests=(MANN_WHITNEY,))
def rule_level4_best_reward(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 4 has the highest mean reward of Table 7.1."""
    cmp, _ = against_every_row(ctx, "L4", "4", ("r_avg",), above=True)
    best = max((kv for kv in ctx.table71_jobs().items() if kv[1]), key=lambda kv: kv[1].metric("r_avg")["mean"])
    return cmp.result("holds if level 4's per-seed r_avg is above every other row's; "
                      f"{RANK_RULE}; every comparison must hold; does not hold if some row is "
                      "significantly above level 4; else unclear",
                      f"r_avg: {rows71(ctx, 'r_avg')}; highest mean: {label71(ctx, best[0])}; "
                      + cmp.numbers())


@claim("level4_reaches_goal_late", tests=(INTERVAL,))
def rule_level4_goal_late(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 4 reaches the goal consistently over the last ~1000 episodes."""
    [j] = ctx.table71_ran("L4")
    g = with_data(episode_series(j, "goal"))
    n = min(1000, g.shape[1])
    bar, bad = (float((c.get("params") or {}).get(k, d)) for k, d in (("at_least", 0.9), ("fails_below", 0.5)))
    m = seed_series_metric(g[:, -n:].mean(axis=1), "goal_rate")
    lo = (m["ci95"] or [None])[0]
    lo = m["mean"] if lo is None else lo
    v = three_way(lo >= bar, m["mean"] < bad)
    return with_effect(Verdict(v, f"goal rate of each seed over the last {n} episodes; holds if the lower end "
                   f"of its 95% interval is at least {bar:g} (\"consistently\", data.yaml); does "
                   f"not hold if its mean is below {bad:g}; else unclear",
                   f"goal rate over the last {n} episodes {fmt_ci(m)} (per seed "
                   + ", ".join(f"{x:.3f}" for x in m["per_seed"]) + ")",
                   "" if v == "holds" else f"the interval reaches below {bar:g} ({fmt_ci(m)})",
                   statistic=f"lower end of the 95% interval of the goal rate over the last {n} "
                   f"episodes = {lo:.3g}"),
        m["mean"], bar, "at least", m["ci95"], f"mean goal rate over the last {n} episodes")


@claim("kappa15_goal_rate_between", tests=(MANN_WHITNEY,))
def rule_kappa15_between(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 1 with κ = 15 reaches the goal between κ = 0 and level 4."""
    k0, k15, l4 = ctx.table71_ran("L1_kappa0", "L1_kappa15", "L4")
    cmp = Comparisons()
    cmp.need("1 (κ = 15)", k15.metric("goal_rate"), "1 (κ = 0)", k0.metric("goal_rate"), "goal rate")
    cmp.need("4", l4.metric("goal_rate"), "1 (κ = 15)", k15.metric("goal_rate"), "goal rate")
    return cmp.result("goal rate over the whole run: holds if κ = 15 is above κ = 0 and level 4 "
                      f"above κ = 15; {RANK_RULE}; does not hold if either is significantly the "
                      "other way round; else unclear",
                      f"goal rate: {rows71(ctx, 'goal_rate', LEVEL_1_4)}; goal rate of the last "
                      f"500: {rows71(ctx, 'goal_rate_last500', LEVEL_1_4)}; " + cmp.numbers())


@claim("kappa0_stops_reaching_goal", tests=(SIGN_FLIP, COUNT,))
def rule_kappa0_stops(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 1 with κ = 0 reaches the goal early, then stops reaching it."""
    [j] = ctx.table71_ran("L1_kappa0")
    first, last, n = with_data(early_late(j, "goal"))
    early = sum(1 for v in first if v > 0)
    cmp = Comparisons()
    cmp.need(f"first {n}", first, f"last {n}", last, "goal rate", paired=True)
    v = cmp.verdict()
    note = ""
    if early * 2 <= len(first):
        v, note = "does not hold", f"only {early}/{len(first)} seeds reach G in the first {n} episodes"
    out = cmp.result(f"holds if more than half the seeds reach G in the first {n} episodes and "
                     f"the goal rate of the last {n} episodes is below that of the first {n}; "
                     f"{PAIRED_RULE}; does not hold if at most half reach G early or the late rate "
                     "is significantly higher; else unclear",
                     f"goal rate, first {n} episodes {fmt_ci(seed_series_metric(first, 'goal_rate'))}, last {n} "
                     f"{fmt_ci(seed_series_metric(last, 'goal_rate'))}; {early}/{len(first)} seeds reached G in "
                     f"the first {n}; whole run {fmt_ci(j.metric('goal_rate'))}; first goal at "
                     f"episode {fmt_ci(j.metric('first_goal_episode'))}; " + cmp.numbers(), note)
    out.verdict = v
    return out


@claim("level1_safer_than_level4", tests=(MANN_WHITNEY,))
def rule_level1_safer(ctx: ThesisContext, c) -> Verdict:
    """§7.2: both level-1 rows collide less often and more slowly than level 4."""
    keys = ("L1_kappa0", "L1_kappa15")
    l4, *jobs = ctx.table71_ran("L4", *keys)
    l1 = list(zip(keys, jobs))
    cmp = Comparisons()
    for m in ("max_obstacle_speed_100", "max_obstacle_hits_100"):
        for k, j in l1:
            cmp.need("4", l4.metric(m), label71(ctx, k), j.metric(m), m)
    nums = [f"{m}: {rows71(ctx, m, LEVEL_1_4)}" for m in ("max_obstacle_speed_100",
                                                          "max_obstacle_hits_100")]
    for m in ("obstacle_hits_per_episode", "mean_obstacle_speed"):
        nums.append(f"(also {m}: {rows71(ctx, m, LEVEL_1_4)})")
    return cmp.result("on Table 7.1's columns max_obstacle_speed_100 and max_obstacle_hits_100: "
                      f"holds if level 4 is above both level-1 rows in both columns; {RANK_RULE}; "
                      "does not hold if a level-1 row is significantly above level 4; else unclear",
                      "; ".join(nums) + "; " + cmp.numbers())


@claim("collisions_fall_over_run", tests=(SIGN_FLIP,))
def rule_collisions_fall(ctx: ThesisContext, c) -> Verdict:
    """§7.2: in all three settings the number and velocity of collisions fall over the run."""
    rows = dict(zip(LEVEL_1_4, ctx.table71_ran(*LEVEL_1_4)))
    cmp = Comparisons()
    nums = []
    for k in LEVEL_1_4:
        lab = label71(ctx, k)
        for name, what in (("collisions", "collisions per episode"),
                           ("collision_speed", "mean collision speed")):
            first, last, n = with_data(early_late(rows[k], name))
            bnd = "obstacle_hits" if name == "collisions" else "obstacle_speed"
            cmp.need(f"{lab}, first {n}", first, f"last {n}", last, what, paired=True)
            nums.append(f"{lab} {what}: first {n} {fmt_ci(seed_series_metric(first, bnd))}, last {n} "
                        f"{fmt_ci(seed_series_metric(last, bnd))}")
    return cmp.result("collisions = obstacle and wall hits together, their speed the hit-weighted "
                      "mean of the episode; for κ = 0, κ = 15 and level 4, holds if both the "
                      "number and the speed are lower over the last 500 episodes than over the "
                      f"first 500; {PAIRED_RULE}; does not hold if one is significantly higher late; "
                      "else unclear", "; ".join(nums) + "; " + cmp.numbers())


@claim("d1_spike_except_kappa0", tests=(COUNT,))
def rule_d1_spike(ctx: ThesisContext, c) -> Verdict:
    """§7.2: d1 spikes early for κ = 15 and level 4, and falls throughout for κ = 0."""
    rows = dict(zip(LEVEL_1_4, ctx.table71_ran(*LEVEL_1_4)))
    shapes = {k: with_data(d1_shapes(rows[k])) for k in LEVEL_1_4}
    spike = {k: sum(s == "spike" for s in v) for k, v in shapes.items()}
    n = {k: len(v) for k, v in shapes.items()}
    ok = (spike["L1_kappa15"] * 2 > n["L1_kappa15"] and spike["L4"] * 2 > n["L4"]
          and spike["L1_kappa0"] * 2 < n["L1_kappa0"])
    bad = (spike["L1_kappa15"] * 2 < n["L1_kappa15"] or spike["L4"] * 2 < n["L4"]
           or spike["L1_kappa0"] * 2 > n["L1_kappa0"])
    v = three_way(ok, bad)
    share = {k: (n[k] - spike[k] if k == "L1_kappa0" else spike[k]) / n[k] for k in LEVEL_1_4}
    worst = min(share, key=share.get)
    first = {k: seed_series_metric(episode_series(rows[k], "d1")[:, 0]) for k in LEVEL_1_4}
    nums = ("; ".join(f"{label71(ctx, k)}: {spike[k]}/{n[k]} seeds spike" for k in LEVEL_1_4)
            + "; d1's first value (episodes 100 → 200): "
            + ", ".join(f"{label71(ctx, k)} {fmt_ci(first[k])}" for k in LEVEL_1_4))
    return with_effect(Verdict(v, "a seed's d1 (between consecutive ε = 0 evaluations) spikes if it rises to "
                   "at least 1.1 × its first value and then falls below that peak; holds if more "
                   "than half the seeds spike for κ = 15 and for level 4 and fewer than half for "
                   "κ = 0; does not hold if fewer than half spike for κ = 15 or level 4, or more "
                   "than half for κ = 0; else unclear", nums,
                   "" if v == "holds" else "seeds that spike: " + ", ".join(
                       f"{label71(ctx, k)} {spike[k]}/{n[k]}" for k in LEVEL_1_4),
                   statistic="seeds whose d1 spikes: " + ", ".join(
                       f"{label71(ctx, k)} {spike[k]}/{n[k]}" for k in LEVEL_1_4)),
        share[worst], 0.5, "above", None, "the smallest share of seeds as claimed (a spike for "
        f"κ = 15 and level 4, none for κ = 0); here {label71(ctx, worst)}")


@claim("walls_hit_more_than_obstacles", tests=(SIGN_FLIP,))
def rule_walls(ctx: ThesisContext, c) -> Verdict:
    """§7.2: in κ = 0, κ = 15 and level 4, walls are hit more often and faster than obstacles."""
    rows = {k: j for k, j in zip(LEVEL_1_4, ctx.table71_ran(*LEVEL_1_4))}
    cmp = Comparisons()
    for k, j in rows.items():
        lab = label71(ctx, k)
        cmp.need(f"{lab} wall", j.metric("max_wall_hits_100"), "obstacle",
                 j.metric("max_obstacle_hits_100"), "max number", paired=True)
        cmp.need(f"{lab} wall", j.metric("max_wall_speed_100"), "obstacle",
                 j.metric("max_obstacle_speed_100"), "max velocity", paired=True)
    nums = "; ".join(f"{label71(ctx, k)}: wall / obstacle max number "
                     f"{fmt_ci(j.metric('max_wall_hits_100'))} / {fmt_ci(j.metric('max_obstacle_hits_100'))}, "
                     f"max velocity {fmt_ci(j.metric('max_wall_speed_100'))} / "
                     f"{fmt_ci(j.metric('max_obstacle_speed_100'))}" for k, j in rows.items())
    return cmp.result("the three frameworks of Figs. 7.5–7.7 (κ = 0, κ = 15, level 4), Table 7.1's "
                      "max number and max velocity columns: holds if in every row the wall value is "
                      "above the obstacle value in both, " + PAIRED_RULE + " (wall − obstacle of "
                      "each seed); does not hold if one is significantly the other way; else unclear",
                      nums + "; " + cmp.numbers())
