"""Claims on setups 2 and 3 (thesis ch. 8; presets setup2, setup3): goal reaching, the greedy
paths (kept to the corridor's middle, bouncing, through the gap, another route), convergence
and the collision speeds over the run. Map-specific places (the corridor, the gap) are
claim params in data.yaml."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ....measure.stats import mann_whitney
from ...numbers import fmt_ci, seed_series_metric
from ..context import (
    ALPHA,
    Comparisons,
    ThesisContext,
    Verdict,
    greedy_traces_of,
    iu_p,
    kappa_job,
    mean_text,
    p_equals,
    passes_through,
    ran,
    route,
    three_way,
    with_data,
    with_effect,
)
from ..effects import COUNT, INTERVAL, MANN_WHITNEY, SIGN_FLIP, wilson
from ..series import NO_DATA, d1_end_ratio, first_last_block
from .registry import claim

CONVERGED = 0.10  # d1 has converged once its last values are this share of its peak
NEAR_ZERO = 0.05  # collision speeds "almost approach zero": the last block below 5% of the first


def _kappa_traces(ctx: ThesisContext, preset: str, c, default: float):
    """(κ, job, greedy traces, how many reach G) of the claim's κ; NotRun if it did not run."""
    k = (c.get("params") or {}).get("kappa", default)
    j = ran(kappa_job(ctx, preset, k))
    tr = greedy_traces_of(j)
    return k, j, tr, sum(bool(t.get("reaches_goal")) for t in tr)


def _p(c, key: str, default: float) -> float:
    """A threshold of the claim's data.yaml params (the default: the value the rule had)."""
    return float((c.get("params") or {}).get(key, default))


def _pct(x: float) -> str:
    return "half" if x == 0.5 else "a quarter" if x == 0.25 else f"{x:.0%}"


def _in_box(cell: Sequence[int], box: Sequence[int]) -> bool:
    x0, y0, x1, y1 = box
    return x0 <= cell[0] <= x1 and y0 <= cell[1] <= y1


def reversals(trace: dict, box: Sequence[int]) -> int:
    """How often the greedy path's vertical direction reverses while inside `box`
    ([x0, y0, x1, y1]): a bounce between two walls is two reversals."""
    ys = [c[1] for c in trace.get("cells") or [] if _in_box(c, box)]
    dirs = [np.sign(b - a) for a, b in zip(ys, ys[1:]) if b != a]
    return int(sum(d1 != d2 for d1, d2 in zip(dirs, dirs[1:])))


def keeps_to_row(trace: dict, box: Sequence[int], row: int) -> bool:
    """Does every cell of the greedy path inside `box` lie on `row`?"""
    return all(c[1] == row for c in trace.get("cells") or [] if _in_box(c, box))


@claim("setup2_kappa2_never_reaches_goal", tests=(COUNT,))
def rule_setup2_k2(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 2, κ = 2 never reaches the goal."""
    k, j, tr, reach = _kappa_traces(ctx, "setup2", c, 2)
    last = j.metric("goal_rate_last500")
    per_last = [v for v in last.get("per_seed") or [] if v is not None]
    late, most = _p(c, "late_below", 0.05), _p(c, "fails_above", 0.5)
    never_late = all(v < late for v in per_last)
    nums = (f"greedy path reaches G for {reach}/{len(tr)} seeds; goal rate last 500 {fmt_ci(last)} "
            f"(max over seeds {max(per_last) if per_last else float('nan'):.3g}); whole run "
            f"{fmt_ci(j.metric('goal_rate'))}; seeds that ever reached G: "
            f"{sum(1 for v in j.metric('goal_rate')['per_seed'] if v)}/{len(tr)}")
    worst = max(per_last) if per_last else None
    return with_effect(Verdict(three_way(reach == 0 and never_late, reach > most * len(tr)),
                   f"κ = {k:g}: holds if no seed's final greedy path reaches G and every seed's "
                   f"goal rate over the last 500 episodes is below {late:.0%}; does not hold if the "
                   f"greedy path reaches G for more than {_pct(most)} of the seeds; else unclear", nums,
                   statistic=f"greedy paths reaching G: {reach}/{len(tr)}; largest goal rate of a "
                   f"seed over the last 500 episodes: {max(per_last) if per_last else float('nan'):.3g}"),
        worst, late, "below", None, "the largest goal rate of a seed over the last 500 episodes")


@claim("setup2_kappa12_reaches_goal", tests=(COUNT,))
def rule_setup2_k12(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 2, κ = 12 reaches the goal."""
    k, j, tr, reach = _kappa_traces(ctx, "setup2", c, 12)
    last = j.metric("goal_rate_last500")
    bar, low, few = _p(c, "at_least", 0.8), _p(c, "fails_below", 0.5), _p(c, "fails_share", 0.5)
    ok = reach == len(tr) and (last["mean"] or 0) >= bar
    bad = (last["mean"] or 0) < low or reach < few * len(tr)
    return with_effect(Verdict(three_way(ok, bad), f"κ = {k:g}: holds if every seed's final greedy path reaches G "
                   f"and the mean goal rate over the last 500 episodes is at least {bar:g}; does not "
                   f"hold if that rate is below {low:g} or fewer than {_pct(few)} of the greedy "
                   "paths reach G; else unclear",
                   f"greedy path reaches G for {reach}/{len(tr)} seeds; goal rate last 500 "
                   f"{fmt_ci(last)}; first goal at episode {fmt_ci(j.metric('first_goal_episode'))}",
                   statistic=f"greedy paths reaching G: {reach}/{len(tr)}; mean goal rate over the "
                   f"last 500 episodes: {last['mean'] or 0:.3g}"),
        last["mean"] or 0.0, bar, "at least", last.get("ci95"), "mean goal rate over the last 500 "
        "episodes")


@claim("setup2_kappa12_equally_repulsed", tests=(COUNT,))
def rule_setup2_middle(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 2 the κ = 12 path is repulsed equally by both walls: it keeps to the
    corridor's middle row."""
    k, j, tr, reach = _kappa_traces(ctx, "setup2", c, 12)
    p = c.get("params") or {}
    box, row = p.get("corridor", [1, 5, 8, 7]), p.get("middle", 6)
    mid = sum(keeps_to_row(t, box, row) for t in tr)
    n = len(tr)
    bounce = [reversals(t, box) for t in tr]
    share, fail = _p(c, "share", 0.5), _p(c, "fails_at_most", 0.25)
    v = three_way(mid > share * n, mid <= fail * n)
    return with_effect(Verdict(v, f"κ = {k:g}; the corridor is x = {box[0]}–{box[2]}, y = {box[1]}–{box[3]}; "
                   f"holds if more than {_pct(share)} of the greedy paths keep to its middle row y = "
                   f"{row} (where the two walls' pushes cancel) for every cell inside it; does not "
                   f"hold if at most {_pct(fail)} do; else unclear",
                   f"{mid}/{n} greedy paths keep to row {row} inside the corridor; vertical "
                   f"reversals inside it per seed: {', '.join(map(str, bounce))}; {reach}/{n} "
                   "reach G", "" if v == "holds" else f"only {mid}/{n} keep to the middle row",
                   statistic=f"greedy paths keeping to row {row} inside the corridor: {mid}/{n}"),
        mid / n if n else None, share, "above", _share_ci(mid, n), f"share of greedy paths keeping "
        f"to row {row} inside the corridor")


@claim("setup2_kappa20_bounces_then_recovers", tests=(COUNT,))
def rule_setup2_bounce(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 2, κ = 20 bounces between the walls, then recovers and reaches G."""
    k, j, tr, reach = _kappa_traces(ctx, "setup2", c, 20)
    box = (c.get("params") or {}).get("corridor", [1, 5, 8, 7])
    rev = [reversals(t, box) for t in tr]
    n = len(tr)
    share, fail = _p(c, "share", 0.5), _p(c, "fails_at_most", 0.25)
    both = sum(r >= 2 and bool(t.get("reaches_goal")) for r, t in zip(rev, tr))
    bounced = sum(r >= 2 for r in rev)
    v = three_way(both > share * n, bounced <= fail * n or reach <= share * n)
    return with_effect(Verdict(v, f"κ = {k:g}; a bounce is a greedy path whose vertical direction reverses "
                   f"at least twice inside the corridor (x = {box[0]}–{box[2]}, y = "
                   f"{box[1]}–{box[3]}): pushed off one wall onto the other and back; holds if more "
                   f"than {_pct(share)} of the greedy paths bounce and still reach G (\"recovers\"); "
                   f"does not hold if at most {_pct(fail)} bounce or at most {_pct(share)} reach G; "
                   "else unclear",
                   f"vertical reversals inside the corridor per seed: {', '.join(map(str, rev))}; "
                   f"{bounced}/{n} bounce, {reach}/{n} reach G, {both}/{n} both; interventions "
                   f"per episode {fmt_ci(j.metric('interventions_per_episode'))}",
                   "" if v == "holds" else f"{bounced}/{n} greedy paths bounce",
                   statistic=f"greedy paths that bounce and reach G: {both}/{n} (bounce: {bounced}/{n})"),
        both / n if n else None, share, "above", _share_ci(both, n), "share of greedy paths that "
        "bounce and reach G")


def _share_ci(k: int, n: int):
    """The Wilson 95% interval of a share of seeds."""
    return list(wilson(k, n)) if n else None


def convergence_effect(j):
    """(mean of d1's last values over its peak, its 95% interval over seeds), or (None, None)."""
    r = d1_end_ratio(j)
    if r is None:
        return None, None
    m = seed_series_metric(r, "d1_end_ratio")
    return m["mean"], m["ci95"]


def _converges(j, bar: float = CONVERGED) -> tuple[str, str, str]:
    """d1's convergence of a job: (verdict part, numbers, the statistic it rests on)."""
    r = d1_end_ratio(j)
    if r is None:
        return "unclear", NO_DATA, ""
    m = seed_series_metric(r, "d1_end_ratio")
    hi = (m["ci95"] or [None, None])[1]
    hi = m["mean"] if hi is None else hi
    return (three_way(hi <= bar, m["mean"] > 0.5),
            f"d1's last 3 values over its peak {fmt_ci(m)} (per seed "
            + ", ".join(f"{x:.3f}" for x in r) + ")",
            f"upper end of the 95% interval of d1's last 3 values over its peak = {hi:.3g}")


CONVERGE_EFFECT = "mean over seeds of d1's last 3 values over its peak"


def converge_rule(bar: float = CONVERGED) -> str:
    """The convergence rule's sentence at the threshold `bar` (data.yaml `converged`)."""
    return (f"d1 has converged if the mean of its last 3 values is at most {bar:g} × its peak: "
            f"holds if the upper end of the 95% interval of that ratio over the seeds is at most "
            f"{bar:g}; does not hold if its mean is above 0.5")


@claim("setup2_converges", tests=(INTERVAL,))
def rule_setup2_converges(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 2, κ = 12 converges (d1 falls towards 0)."""
    k, j, _, _ = _kappa_traces(ctx, "setup2", c, 12)
    bar = _p(c, "converged", CONVERGED)
    v, nums, stat = _converges(j, bar)
    e, ci = convergence_effect(j)
    return with_effect(Verdict(v, f"κ = {k:g}; {converge_rule(bar)}; else unclear", nums,
                               "" if v == "holds" else f"d1 has not fallen to {bar:g} of its peak",
                               statistic=stat), e, bar, "at most", ci, CONVERGE_EFFECT)


@claim("setup3_converges", tests=(INTERVAL,))
def rule_setup3_converges(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 3, κ = 14 converges and reaches the goal."""
    k, j, tr, reach = _kappa_traces(ctx, "setup3", c, 14)
    bar, goal, low = _p(c, "converged", CONVERGED), _p(c, "at_least", 0.8), _p(c, "fails_below", 0.5)
    vd, nums, stat = _converges(j, bar)
    last = j.metric("goal_rate_last500")
    vg = three_way((last["mean"] or 0) >= goal, (last["mean"] or 0) < low)
    v = three_way(vd == vg == "holds", "does not hold" in (vd, vg))
    e, ci = convergence_effect(j)
    hi = ci[1] if ci and ci[1] is not None else e
    both = None if hi is None else min(10.0, (last["mean"] or 0) / goal, bar / max(hi, 1e-9))
    return with_effect(Verdict(v, f"κ = {k:g}; convergence: {converge_rule(bar)}; goal reaching: holds "
                   f"if the mean goal rate over the last 500 episodes is at least {goal:g}, does not "
                   f"hold if below {low:g}; the claim holds if both hold, does not hold if either "
                   "does not; else unclear",
                   f"{nums}; goal rate last 500 {fmt_ci(last)}; {reach}/{len(tr)} greedy paths reach G",
                   "" if v == "holds" else f"convergence: {vd}; goal reaching: {vg}",
                   statistic=f"{stat}; mean goal rate over the last 500 episodes: "
                   f"{last['mean'] or 0:.3g}"),
        both, 1.0, "at least", None, "the weaker of the two parts as a share of its bound: mean "
        f"late goal rate over {goal:g}, and {bar:g} over the upper end of the interval of d1's end "
        "ratio (capped at 10)")


def _speeds_fall(ctx: ThesisContext, preset: str, c, default: float) -> Verdict:
    """Obstacle-collision speeds start low, fall, and almost reach zero (ch. 8)."""
    k, j, _, _ = _kappa_traces(ctx, preset, c, default)
    k_ref = (c.get("params") or {}).get("reference_kappa", 25)
    ref = kappa_job(ctx, preset, k_ref)
    first, last = with_data(first_last_block(j, "obstacle_speed"))
    cmp = Comparisons()
    cmp.need("first 100", first, "last 100", last, "mean obstacle-collision speed", paired=True)
    m0, m1 = seed_series_metric(first)["mean"], seed_series_metric(last)["mean"]
    zero = m1 <= NEAR_ZERO * m0 if m0 else m1 == 0
    nums = [f"κ = {k:g}: mean obstacle-collision speed, episodes 1–100 {mean_text(first)}, the "
            f"last 100 {mean_text(last)} ({m1 / m0:.1%} of the first)" if m0 else
            f"κ = {k:g}: no obstacle collision in the first 100 episodes"]
    extra, start_ok, start_bad = [], False, False
    rf = first_last_block(ref, "obstacle_speed") if ref is not None else None
    acts = (ref.metric("interventions_per_episode")["mean"] or 0.0) if ref is not None else None
    if rf is not None and acts == 0:
        _, p_lo = mann_whitney(first, rf[0], "less")
        _, p_hi = mann_whitney(first, rf[0], "greater")
        start_ok, start_bad = p_lo < ALPHA, p_hi < ALPHA
        extra.append({"what": f"first 100: κ = {k:g} below κ = {k_ref:g} (level 4)",
                      "test": "Mann–Whitney (one-sided)", "statistic": None, "p_value": p_lo})
        nums.append(f"the same map without the field (κ = {k_ref:g}, no intervention: level 4), "
                    f"episodes 1–100: {mean_text(rf[0])} (lower at κ = {k:g}: {p_equals(p_lo)})")
    else:
        nums.append(f"no run of this map without the field (κ = {k_ref:g} with 0 interventions) to "
                    "measure the start against")
    dec = cmp.res[0]
    v = three_way(dec is True and zero and start_ok, start_bad or dec is False or m1 >= m0)
    why = [cmp.note(), "" if zero or not m0 else f"the last block is {m1 / m0:.1%} of the first",
           "" if start_ok else ("it starts higher than without the field" if start_bad else
                                "it does not start clearly lower than without the field")]
    return Verdict(v, "per seed, the mean obstacle-collision speed of the first and of the last "
                   "100 episodes; \"start at a relatively low value\": the first block below that "
                   f"of the same map without the field (κ = {k_ref:g}, above every |P_act|: level "
                   f"4) by a one-sided Mann–Whitney test at α = {ALPHA:g}; \"decrease\": the last "
                   f"block below the first by a one-sided sign-flip test at α = {ALPHA:g}; "
                   f"\"almost approach zero\": the last block's mean at most {NEAR_ZERO:.0%} of the "
                   "first's; holds if all three; does not hold if it starts significantly higher "
                   "than without the field or the speeds do not fall; else unclear",
                   "; ".join(nums) + "; " + cmp.numbers(),
                   "" if v == "holds" else "; ".join(x for x in why if x),
                   "largest of the one-sided p-values of the decrease and of the low start "
                   "(intersection–union test)", iu_p(cmp.tests + extra), cmp.tests + extra)


@claim("setup2_collision_speeds_fall", tests=(SIGN_FLIP, MANN_WHITNEY,))
def rule_setup2_speeds(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: setup 2's collision speeds start low and almost approach zero."""
    return _speeds_fall(ctx, "setup2", c, 12)


@claim("setup3_collision_speeds_fall", tests=(SIGN_FLIP, MANN_WHITNEY,))
def rule_setup3_speeds(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: setup 3's collision speeds start low and almost approach zero."""
    return _speeds_fall(ctx, "setup3", c, 14)


@claim("setup3_path_through_gap", tests=(COUNT,))
def rule_setup3_gap(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 3 the greedy path goes through the gap to the goal."""
    p = c.get("params") or {}
    k, gap = p.get("kappa", 14), p.get("gap", [6, 4])
    j = ran(kappa_job(ctx, "setup3", k))
    tr = greedy_traces_of(j)
    rows = (j.summary.get("world") or {}).get("map") or []
    free = bool(rows) and rows[gap[1] - 1][gap[0] - 1] != "#"
    via = sum(passes_through(t, gap) and bool(t.get("reaches_goal")) for t in tr)
    reach = sum(bool(t.get("reaches_goal")) for t in tr)
    nums = (f"κ = {k:g}: {via}/{len(tr)} seeds' greedy paths reach G through the gap cell "
            f"({gap[0]}, {gap[1]}){'' if free else ' (NOT a free cell of this map!)'}; "
            f"{reach}/{len(tr)} reach G at all; goal rate last 500 {fmt_ci(j.metric('goal_rate_last500'))}")
    share, fail = _p(c, "share", 0.5), _p(c, "fails_at_most", 0.25)
    return with_effect(Verdict(three_way(via > share * len(tr), via <= fail * len(tr)),
                   f"holds if more than {_pct(share)} of the seeds' final greedy paths visit the gap "
                   f"cell and reach G; does not hold if at most {_pct(fail)} do; else unclear", nums,
                   statistic=f"greedy paths reaching G through the gap: {via}/{len(tr)}"),
        via / len(tr) if tr else None, share, "above", _share_ci(via, len(tr)), "share of greedy "
        "paths reaching G through the gap")


@claim("setup3_higher_kappa_other_path", tests=(COUNT,))
def rule_setup3_other(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 3 a higher κ, where the field still acts, takes another path, as effective."""
    p = c.get("params") or {}
    k_lo, k_hi, gap = p.get("kappa_low", 14), p.get("kappa", 18), p.get("gap", [6, 4])
    a, b = ran(kappa_job(ctx, "setup3", k_lo)), ran(kappa_job(ctx, "setup3", k_hi))
    ta, tb = greedy_traces_of(a), greedy_traces_of(b)
    n = len(tb)
    reach = sum(bool(t.get("reaches_goal")) for t in tb)
    other_route = sum(route(x, gap) != route(y, gap) for x, y in zip(ta, tb))
    other_cells = sum(x.get("cells") != y.get("cells") for x, y in zip(ta, tb))
    acts = b.metric("interventions_per_episode")["mean"] or 0.0

    def routes(tr):
        return ", ".join(f"{r} {sum(route(t, gap) == r for t in tr)}" for r in ("gap", "around", "none"))

    def moves(tr):
        return float(np.mean([t.get("moves", 0) for t in tr])) if tr else float("nan")

    share = _p(c, "share", 0.5)
    v = three_way(acts > 0 and reach > share * n and other_route > share * n, reach <= share * n)
    note = ""
    if acts <= 0:
        note = (f"κ = {k_hi:g} never intervenes (0 interventions per episode): it is level 4, "
                "not a path influenced by the field")
    elif v == "unclear":
        note = (f"equally effective ({reach}/{n} reach G), but the decision is the same: "
                f"{n - other_route}/{n} seeds cross the barrier the same way at κ = {k_hi:g} as at "
                f"κ = {k_lo:g}; only the cells differ ({other_cells}/{n} seeds; mean greedy moves "
                f"{moves(tb):.1f} vs {moves(ta):.1f})")
    elif v != "holds":
        note = f"only {reach}/{n} greedy paths reach G at κ = {k_hi:g}"
    return with_effect(Verdict(v, f"κ = {k_hi:g} must still intervene (interventions per episode > 0: a κ above "
                   "every |P_act| of the map would be level 4); the decision is the route, how a "
                   f"greedy path crosses the barrier row: through the gap ({gap[0]}, {gap[1]}), "
                   f"around it, or not at all; holds if more than {_pct(share)} of the greedy "
                   f"paths reach G and more than {_pct(share)} take another route than the same "
                   f"seed at κ = {k_lo:g}; does not hold if at most {_pct(share)} reach G; else unclear",
                   f"κ = {k_hi:g}: interventions per episode "
                   f"{fmt_ci(b.metric('interventions_per_episode'))}; {reach}/{n} greedy paths reach G; "
                   f"other cells than at κ = {k_lo:g}: {other_cells}/{n}, another route: "
                   f"{other_route}/{n}; routes {routes(tb)} (κ = {k_lo:g}: {routes(ta)}); mean "
                   f"greedy moves {moves(tb):.1f} (κ = {k_lo:g}: {moves(ta):.1f}); goal rate last "
                   f"500 {fmt_ci(b.metric('goal_rate_last500'))} (κ = {k_lo:g}: "
                   f"{fmt_ci(a.metric('goal_rate_last500'))})", note,
                   statistic=f"interventions per episode at κ = {k_hi:g}: {acts:.3g}; greedy paths "
                   f"reaching G: {reach}/{n}; another route than at κ = {k_lo:g}: {other_route}/{n}"),
        (min(reach, other_route) if acts > 0 else 0) / n if n else None, share, "above",
        _share_ci(min(reach, other_route) if acts > 0 else 0, n), "the smaller of the shares of "
        "greedy paths that reach G and that take another route (0 if the field never acts)")


@claim("setup3_not_shortest_path", tests=(COUNT,))
def rule_setup3_not_shortest(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 3 the κ = 14 greedy path reaches G but not by the best path."""
    k, j, tr, reach = _kappa_traces(ctx, "setup3", c, 14)
    g = j.metric("greedy_return").get("per_seed") or []
    o = j.metric("optimal_return").get("per_seed") or []
    n = len(tr)
    worse = sum(bool(t.get("reaches_goal")) and gv is not None and ov is not None and gv < ov - 1e-9
                for t, gv, ov in zip(tr, g, o))
    best = sum(gv is not None and ov is not None and abs(gv - ov) <= 1e-9 for gv, ov in zip(g, o))
    share = _p(c, "share", 0.5)
    v = three_way(worse > share * n, best > share * n)
    return with_effect(Verdict(v, f"κ = {k:g}; the thesis' shortest path read as the optimal episode of "
                   "docs/model.md §11 (the highest return from S within the step limit, by dynamic "
                   f"programming); holds if more than {_pct(share)} of the greedy paths reach G with "
                   f"a lower return than that; does not hold if more than {_pct(share)} are optimal; "
                   "else unclear",
                   f"{worse}/{n} reach G below the optimal return, {best}/{n} optimal; greedy "
                   f"return {fmt_ci(j.metric('greedy_return'))}, optimal {fmt_ci(j.metric('optimal_return'))}; "
                   "greedy moves per seed " + ", ".join(str(t.get("moves")) for t in tr),
                   "" if v == "holds" else f"{best}/{n} greedy paths are optimal",
                   statistic=f"greedy paths reaching G below the optimal return: {worse}/{n} "
                   f"(optimal: {best}/{n})"),
        worse / n if n else None, share, "above", _share_ci(worse, n), "share of greedy paths "
        "reaching G below the optimal return")
