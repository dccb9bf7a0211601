"""Claims on setups 2 and 3 (thesis ch. 8; presets setup2, setup3)."""
from __future__ import annotations

import numpy as np

from ...numbers import fci
from ..context import (NOT_RUN, ThesisContext, Verdict, all_ran, greedy_traces_of, kappa_job,
                       passes_through, route, three_way)
from .registry import claim


def _setup2_kappa(ctx: ThesisContext, c, default: float):
    """The setup-2 job of the claim's κ: (κ, job, greedy traces, how many reach G, goal
    rate over the last 500 episodes), or None if it was not run."""
    k = (c.get("params") or {}).get("kappa", default)
    j = kappa_job(ctx, "setup2", k)
    if j is None:
        return None
    tr = greedy_traces_of(j)
    return k, j, tr, sum(bool(t.get("reaches_goal")) for t in tr), j.metric("goal_rate_last500")


@claim("setup2_kappa2_never_reaches_goal")
def rule_setup2_k2(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 2, κ = 2 never reaches the goal."""
    found = _setup2_kappa(ctx, c, 2)
    if found is None:
        return NOT_RUN
    k, j, tr, reach, last = found
    per_last = [v for v in last.get("per_seed") or [] if v is not None]
    never_late = all(v < 0.05 for v in per_last)
    nums = (f"greedy path reaches G for {reach}/{len(tr)} seeds; goal rate last 500 {fci(last)} "
            f"(max over seeds {max(per_last) if per_last else float('nan'):.3g}); whole run "
            f"{fci(j.metric('goal_rate'))}; seeds that ever reached G: "
            f"{sum(1 for v in j.metric('goal_rate')['per_seed'] if v)}/{len(tr)}")
    return Verdict(three_way(reach == 0 and never_late, reach * 2 > len(tr)),
                   f"κ = {k:g}: holds if no seed's final greedy path reaches G and every seed's "
                   "goal rate over the last 500 episodes is below 5%; does not hold if the greedy "
                   "path reaches G for more than half the seeds; else unclear", nums)


@claim("setup2_kappa12_reaches_goal")
def rule_setup2_k12(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 2, κ = 12 reaches the goal."""
    found = _setup2_kappa(ctx, c, 12)
    if found is None:
        return NOT_RUN
    k, j, tr, reach, last = found
    ok = reach == len(tr) and (last["mean"] or 0) >= 0.8
    bad = (last["mean"] or 0) < 0.5 or reach * 2 < len(tr)
    return Verdict(three_way(ok, bad), f"κ = {k:g}: holds if every seed's final greedy path reaches G "
                   "and the mean goal rate over the last 500 episodes is at least 0.8; does not "
                   "hold if that rate is below 0.5 or fewer than half the greedy paths reach G; "
                   "else unclear",
                   f"greedy path reaches G for {reach}/{len(tr)} seeds; goal rate last 500 "
                   f"{fci(last)}; first goal at episode {fci(j.metric('first_goal_episode'))}")


@claim("setup3_path_through_gap")
def rule_setup3_gap(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 3 the greedy path goes through the gap to the goal."""
    p = c.get("params") or {}
    k, gap = p.get("kappa", 14), p.get("gap", [6, 4])
    j = kappa_job(ctx, "setup3", k)
    if j is None:
        return NOT_RUN
    tr = greedy_traces_of(j)
    rows = (j.summary.get("world") or {}).get("map") or []
    free = bool(rows) and rows[gap[1] - 1][gap[0] - 1] != "#"
    via = sum(passes_through(t, gap) and bool(t.get("reaches_goal")) for t in tr)
    reach = sum(bool(t.get("reaches_goal")) for t in tr)
    nums = (f"κ = {k:g}: {via}/{len(tr)} seeds' greedy paths reach G through the gap cell "
            f"({gap[0]}, {gap[1]}){'' if free else ' (NOT a free cell of this map!)'}; "
            f"{reach}/{len(tr)} reach G at all; goal rate last 500 {fci(j.metric('goal_rate_last500'))}")
    return Verdict(three_way(via * 2 > len(tr), via * 4 <= len(tr)),
                   "holds if more than half of the seeds' final greedy paths visit the gap cell "
                   "and reach G; does not hold if at most a quarter do; else unclear", nums)


@claim("setup3_higher_kappa_other_path")
def rule_setup3_other(ctx: ThesisContext, c) -> Verdict:
    """Ch. 8: in setup 3 a higher κ takes another path, as effective."""
    p = c.get("params") or {}
    k_lo, k_hi, gap = p.get("kappa_low", 14), p.get("kappa", 25), p.get("gap", [6, 4])
    a, b = kappa_job(ctx, "setup3", k_lo), kappa_job(ctx, "setup3", k_hi)
    if not all_ran(a, b):
        return NOT_RUN
    ta, tb = greedy_traces_of(a), greedy_traces_of(b)
    n = len(tb)
    reach = sum(bool(t.get("reaches_goal")) for t in tb)
    other_route = sum(route(x, gap) != route(y, gap) for x, y in zip(ta, tb))
    other_cells = sum(x.get("cells") != y.get("cells") for x, y in zip(ta, tb))
    routes = lambda tr: ", ".join(f"{r} {sum(route(t, gap) == r for t in tr)}"  # noqa: E731
                                  for r in ("gap", "around", "none"))
    moves = lambda tr: float(np.mean([t.get("moves", 0) for t in tr])) if tr else float("nan")  # noqa: E731
    ok = reach * 2 > n and other_route * 2 > n
    bad = reach * 2 <= n
    v = three_way(ok, bad)
    note = ""
    if v == "unclear":
        note = (f"equally effective ({reach}/{n} reach G), but the route decision is the same: "
                f"{n - other_route}/{n} seeds cross the barrier the same way at κ = {k_hi:g} as at "
                f"κ = {k_lo:g}; only the cells differ ({other_cells}/{n} seeds; mean greedy moves "
                f"{moves(tb):.1f} vs {moves(ta):.1f})")
    return Verdict(v, f"a route is how the greedy path crosses the barrier row: through the gap "
                   f"({gap[0]}, {gap[1]}), around it, or not at all; holds if more than half of the "
                   f"κ = {k_hi:g} greedy paths reach G and more than half take another route than "
                   f"the same seed at κ = {k_lo:g}; does not hold if at most half reach G; else unclear",
                   f"κ = {k_hi:g}: {reach}/{n} greedy paths reach G; routes {routes(tb)} "
                   f"(κ = {k_lo:g}: {routes(ta)}); another route than at κ = {k_lo:g}: "
                   f"{other_route}/{n}, other cells: {other_cells}/{n}; mean greedy moves "
                   f"{moves(tb):.1f} (κ = {k_lo:g}: {moves(ta):.1f}); goal rate last 500 "
                   f"{fci(b.metric('goal_rate_last500'))} (κ = {k_lo:g}: {fci(a.metric('goal_rate_last500'))})",
                   note)
