"""Claims on the level comparison of setup 1 (thesis §7.2, Table 7.1; preset table7_1)."""
from __future__ import annotations

import numpy as np

from ....measure.stats import block_means
from ...jobs import goal_halves
from ...numbers import above, fci, fnum
from ..context import (NOT_RUN, Comparisons, ThesisContext, Verdict, all_ran, ci_order_text,
                       label71, rows71, three_way)
from .registry import claim


@claim("level4_best_reward")
def rule_level4_best_reward(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 4 has the highest mean reward of Table 7.1."""
    rows = ctx.t71()
    l4 = rows.get("L4")
    others = {k: j for k, j in rows.items() if k != "L4" and j is not None}
    if l4 is None or not others:
        return NOT_RUN
    cmp = Comparisons()
    for k, j in others.items():
        cmp.need("4", l4.metric("r_avg"), label71(ctx, k), j.metric("r_avg"))
    best = max((kv for kv in rows.items() if kv[1]), key=lambda kv: kv[1].metric("r_avg")["mean"])
    note = cmp.note()
    for k, j in others.items():
        if above(l4.metric("r_avg"), j.metric("r_avg")) is None:
            note += (f"; {label71(ctx, k)} per seed: "
                     + ", ".join(fnum(v) for v in j.metric("r_avg")["per_seed"])
                     + " (goal rate of the last 500 episodes per seed: "
                     + ", ".join(fnum(v) for v in j.metric("goal_rate_last500")["per_seed"]) + ")")
    return Verdict(cmp.verdict(), "holds if level 4's r_avg interval lies above every other "
                   "row's; does not hold if some row's interval lies above level 4's; else unclear",
                   f"r_avg: {rows71(ctx, 'r_avg')}; highest mean: {label71(ctx, best[0])}", note)


@claim("kappa0_stops_reaching_goal")
def rule_kappa0_stops(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 1 with κ = 0 reaches the goal early, then stops reaching it."""
    j = ctx.t71().get("L1_kappa0")
    if j is None:
        return NOT_RUN
    gh = goal_halves(j)
    if gh is None:
        return Verdict("unclear", "", "episodes.npz missing")
    first, last, n = gh
    per_first = first["per_seed"]
    reached_early = sum(1 for v in per_first if v and v > 0)
    order = above(first, last)
    nums = (f"goal rate, first {n} episodes {fci(first)}, last {n} {fci(last)}; "
            f"{reached_early}/{len(per_first)} seeds reached G in the first {n}; "
            f"whole run {fci(j.metric('goal_rate'))}; first goal at episode "
            f"{fci(j.metric('first_goal_episode'))}")
    return Verdict(three_way(order is True, order is False or (last["mean"] or 0) >= (first["mean"] or 0)),
                   f"holds if the goal rate of the last {n} episodes lies below that of the first "
                   f"{n} with non-overlapping 95% intervals; does not hold if it is not lower; "
                   "else unclear", nums)


@claim("level1_safer_than_level4")
def rule_level1_safer(ctx: ThesisContext, c) -> Verdict:
    """§7.2: both level-1 rows collide less often and more slowly than level 4."""
    rows = ctx.t71()
    l4 = rows.get("L4")
    l1 = [(k, rows.get(k)) for k in ("L1_kappa0", "L1_kappa15")]
    if l4 is None or not all(j for _, j in l1):
        return NOT_RUN
    cmp = Comparisons()
    for m in ("max_obstacle_speed_100", "max_obstacle_hits_100"):
        for k, j in l1:
            cmp.need("4", l4.metric(m), label71(ctx, k), j.metric(m), m)
    nums = [f"{m}: {rows71(ctx, m)}" for m in ("max_obstacle_speed_100", "max_obstacle_hits_100")]
    for m in ("obstacle_hits_per_episode", "mean_obstacle_speed"):
        nums.append(f"(also {m}: " + ", ".join(f"{label71(ctx, k)} {fci(j.metric(m))}" for k, j in l1)
                    + f", 4 {fci(l4.metric(m))})")
    return Verdict(cmp.verdict(),
                   "on Table 7.1's columns max_obstacle_speed_100 and max_obstacle_hits_100: holds "
                   "if level 4's interval lies above both level-1 rows' in both columns; does not "
                   "hold if any level-1 interval lies above level 4's; else unclear",
                   "; ".join(nums), cmp.note())


@claim("walls_hit_more_than_obstacles")
def rule_walls(ctx: ThesisContext, c) -> Verdict:
    """§7.2: walls are hit more often and faster than obstacles."""
    rows = {k: j for k, j in ctx.t71().items() if j}
    if not rows:
        return NOT_RUN
    cmp = Comparisons()
    for k, j in rows.items():
        lab = label71(ctx, k)
        cmp.need(f"{lab} wall", j.metric("max_wall_hits_100"), "obstacle",
                 j.metric("max_obstacle_hits_100"), "max number")
        cmp.need(f"{lab} wall", j.metric("max_wall_speed_100"), "obstacle",
                 j.metric("max_obstacle_speed_100"), "max velocity")
    nums = "; ".join(f"{label71(ctx, k)}: wall / obstacle max number "
                     f"{fci(j.metric('max_wall_hits_100'))} / {fci(j.metric('max_obstacle_hits_100'))}, "
                     f"max velocity {fci(j.metric('max_wall_speed_100'))} / "
                     f"{fci(j.metric('max_obstacle_speed_100'))}" for k, j in rows.items())
    note = cmp.note()
    if cmp.reversed and all(r.startswith("max number: 3c") or r.startswith("max velocity: 3c")
                            for r in cmp.reversed):
        note += (". Only 3c breaks it: exp(q·P(s)·Q(s,a)/τ) with P < 0 and Q < 0 favours the "
                 "worst actions where the field is felt (the thesis' own explanation of 3c, §7.2), "
                 "so 3c runs into the obstacles more often than into the walls")
    return Verdict(cmp.verdict(), "holds if in every row the wall interval lies above the obstacle "
                   "interval for both max number and max velocity; does not hold if any is the "
                   "other way; else unclear", nums, note)


def _3c_and_others(ctx: ThesisContext):
    """Table 7.1's rows, its 3c row and the other rows that ran (c3 is None if not run)."""
    rows = ctx.t71()
    c3 = rows.get("L3c")
    return rows, c3, {k: j for k, j in rows.items() if k != "L3c" and j}


@claim("level3c_worst")
def rule_3c_worst(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 3c performs worst."""
    rows, c3, others = _3c_and_others(ctx)
    if c3 is None or not others:
        return NOT_RUN
    cmp = Comparisons()
    for k, j in others.items():
        cmp.need(label71(ctx, k), j.metric("r_avg"), "3c", c3.metric("r_avg"))
    nums = f"r_avg: {rows71(ctx, 'r_avg')}; goal rate of 3c {fci(c3.metric('goal_rate'))}"
    return Verdict(cmp.verdict(), "holds if 3c's r_avg interval lies below every other row's; does "
                   "not hold if some row's interval lies below 3c's; else unclear", nums, cmp.note())


@claim("level3c_most_collisions")
def rule_3c_collisions(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 3c has the most and fastest obstacle collisions."""
    rows, c3, others = _3c_and_others(ctx)
    if c3 is None or not others:
        return NOT_RUN
    cmp = Comparisons()
    for m in ("max_obstacle_speed_100", "max_obstacle_hits_100"):
        for k, j in others.items():
            cmp.need("3c", c3.metric(m), label71(ctx, k), j.metric(m), m)
    nums = "; ".join(f"{m}: {rows71(ctx, m)}" for m in ("max_obstacle_speed_100", "max_obstacle_hits_100",
                                                          "obstacle_hits_per_episode", "mean_obstacle_speed"))
    blocks = []
    for k, j in rows.items():
        ep = j.episodes() if j else None
        if ep and "obstacle_speed" in ep:
            arg = [int(np.argmax(block_means(r))) + 1 for r in np.asarray(ep["obstacle_speed"], float)]
            blocks.append(f"{label71(ctx, k)} {min(arg)}–{max(arg)}")
    if blocks:
        nums += ("; the 100-episode block holding the max obstacle velocity, over seeds: "
                 + ", ".join(blocks))
    note = cmp.note()
    if blocks and cmp.overlap:
        note += (". The max of the 100-episode mean collision speed falls in the first blocks, "
                 "while ε is high (0.6 → 0.52 over episodes 1–100) and every level explores at "
                 "random, so it separates the levels little")
    return Verdict(cmp.verdict(), "holds if 3c's interval lies above every other row's in both max "
                   "obstacle velocity and max obstacle number; does not hold if any row's lies above "
                   "3c's; else unclear", nums, note)


@claim("level1_k15_similar_reward_to_3b")
def rule_l1k15_vs_3b(ctx: ThesisContext, c) -> Verdict:
    """§7.2: level 1 κ = 15 and level 3b have very similar mean rewards."""
    rows = ctx.t71()
    a, b = rows.get("L1_kappa15"), rows.get("L3b")
    if not all_ran(a, b):
        return NOT_RUN
    ma, mb = a.metric("r_avg"), b.metric("r_avg")
    means = [j.metric("r_avg")["mean"] for j in rows.values() if j]
    spread = max(means) - min(means)
    diff = abs(ma["mean"] - mb["mean"])
    order = above(ma, mb)
    v = "does not hold" if order is not None else ("holds" if diff <= 0.1 * spread else "unclear")
    return Verdict(v, "holds if the two r_avg intervals overlap and the means differ by at most "
                   "10% of the spread of Table 7.1's mean rewards (largest − smallest row mean); "
                   "does not hold if the intervals do not overlap; else unclear",
                   f"{ci_order_text('1 (κ = 15)', ma, '3b', mb)}; |Δ| = {diff:.4g}, "
                   f"{diff / spread if spread else 0:.1%} of the spread {spread:.4g} "
                   f"(the thesis: −511.7 vs −511.6)",
                   "" if v == "holds" else ("the intervals do not overlap" if order is not None
                                           else f"|Δ| is {diff / spread:.0%} of the spread"))
