"""In-memory runs as the report's Jobs, and each claim judged by its rule from the registry.

The claim rules (apfcli/report/thesis/claims, `CLAIMS`) read a ThesisContext whose
`.jobs[preset]` are report Jobs (summary.json and episodes.npz of a run directory). Here a
Job is made from a Run in memory, with the summary and the arrays that writing its run
directory would give (apfcli/rundir.py), so a rule cannot tell the two apart: REPORT.md and
a robustness study use the same rule functions.

A claim's numeric statistic is the rule's own when its Verdict carries one (`statistic`,
and optionally `threshold`); otherwise `STATISTICS` below gives a number that describes
what the rule compares (for the figures only; the verdict is always the rule's).
"""
from __future__ import annotations

import math
import traceback
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from ..atomic import finite
from ..report.jobs import Job, flatten, goal_halves
from ..report.sections.kappa import best_tradeoff, kappa_points
from ..report.thesis.claims import CLAIMS
from ..report.thesis.context import (NOT_RUN, PRESETS, ThesisContext, Verdict, greedy_traces_of,
                                     kappa_job, passes_through, route, t72_cells)
from ..measure.stats import spearman
from ..rundir import EPISODES, episodes_arrays, summary_dict


class MemoryContext(ThesisContext):
    """A ThesisContext over jobs in memory instead of preset directories under a root."""

    def __init__(self, jobs: dict[str, list[Job]], thesis: dict[str, Any]):
        self.root = None
        self.thesis = thesis
        self.jobs = {p: list(jobs.get(p, [])) for p in {*PRESETS, *jobs}}
        self.missing = [p for p, js in self.jobs.items() if not js]


def job_of(run, where: str, name: str, overrides: list[str]) -> Job:
    """The report Job of an in-memory Run: what its run directory would hold."""
    summary = finite(summary_dict(run, {"files": [EPISODES]}))
    j = Job(path=Path(where), summary=summary, overrides=list(overrides),
            flat=flatten(summary["config"]), name=name)
    j._episodes = episodes_arrays(run)
    return j


def judge(ctx: ThesisContext, claim: dict, marks: dict) -> dict[str, Any]:
    """One claim on one map: the rule's verdict, its words and numbers, the statistic.
    A claim parameter named like one of the map's marks (setup 3's `gap`) takes the map's
    cell. A rule that raises gives `unclear`, with the error as its note."""
    c = dict(claim)
    params = dict(c.get("params") or {})
    params.update({k: list(v) for k, v in marks.items() if k in params})
    c["params"] = params
    rule = CLAIMS.get(c["id"])
    if rule is None:
        v = Verdict("unclear", "", f"no rule for claim id {c['id']!r}")
    elif not ctx.jobs.get(c.get("experiment", "")):
        v = NOT_RUN
    else:
        try:
            v = rule(ctx, c)
        except Exception as ex:  # noqa: BLE001 — one odd map must not end a study
            last = traceback.extract_tb(ex.__traceback__)[-1]
            v = Verdict("unclear", "", f"the rule raised {type(ex).__name__}: {ex} "
                        f"({Path(last.filename).name}:{last.lineno})")
    stat, threshold, what = statistic_of(ctx, c, v)
    return {"verdict": v.verdict, "rule": v.rule, "numbers": v.numbers, "note": v.note,
            "statistic": stat, "threshold": threshold, "statistic_is": what}


def statistic_of(ctx, claim: dict, v: Verdict) -> tuple[Optional[float], Any, str]:
    """(value, threshold, what it is) of a claim's statistic on one map; (None, None, "")
    if neither the rule nor STATISTICS gives one."""
    own = getattr(v, "statistic", None)
    if isinstance(own, (int, float)) and not isinstance(own, bool):
        what = str(getattr(v, "statistic_is", "") or "the rule's statistic")
        return _num(own), getattr(v, "threshold", None), what
    fn = STATISTICS.get(claim["id"])
    if fn is None or v.verdict == "not run":
        return None, None, ""
    try:
        val, thr, what = fn(ctx, claim)
    except Exception:  # noqa: BLE001 — a descriptive number only
        return None, None, ""
    return _num(val), thr, what


def _num(x: Any) -> Optional[float]:
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


# --------------------------------------------------------------------------- statistics

Stat = Callable[[ThesisContext, dict], tuple[Any, Any, str]]
STATISTICS: dict[str, Stat] = {}


def statistic(claim_id: str):
    """Register a descriptive statistic for a claim whose rule states none."""
    def register(fn: Stat) -> Stat:
        STATISTICS[claim_id] = fn
        return fn
    return register


def _m(j, name: str) -> float:
    v = j.metric(name)["mean"]
    return float("nan") if v is None else float(v)


def _rows(ctx) -> dict:
    return {k: j for k, j in ctx.t71().items() if j is not None}


@statistic("level4_best_reward")
def _s_l4(ctx, c):
    r = _rows(ctx)
    return (_m(r["L4"], "r_avg") - max(_m(j, "r_avg") for k, j in r.items() if k != "L4"), 0.0,
            "mean r_avg of level 4 minus the best other row's")


@statistic("kappa0_stops_reaching_goal")
def _s_k0(ctx, c):
    first, last, n = goal_halves(ctx.t71()["L1_kappa0"])
    return first["mean"] - last["mean"], 0.0, f"κ = 0: goal rate of the first {n} episodes minus the last {n}"


@statistic("level1_safer_than_level4")
def _s_l1(ctx, c):
    r = _rows(ctx)
    return (_m(r["L4"], "max_obstacle_hits_100") - max(_m(r[k], "max_obstacle_hits_100")
                                                       for k in ("L1_kappa0", "L1_kappa15")), 0.0,
            "max_obstacle_hits_100 of level 4 minus the larger level-1 row's")


@statistic("walls_hit_more_than_obstacles")
def _s_walls(ctx, c):
    r = _rows(ctx)
    return (min(_m(j, "max_wall_hits_100") - _m(j, "max_obstacle_hits_100") for j in r.values()), 0.0,
            "smallest (max_wall_hits_100 − max_obstacle_hits_100) over Table 7.1's rows")


@statistic("level3c_worst")
def _s_3c(ctx, c):
    r = _rows(ctx)
    return (min(_m(j, "r_avg") for k, j in r.items() if k != "L3c") - _m(r["L3c"], "r_avg"), 0.0,
            "lowest other row's mean r_avg minus 3c's")


@statistic("level3c_most_collisions")
def _s_3c_hits(ctx, c):
    r = _rows(ctx)
    return (_m(r["L3c"], "max_obstacle_hits_100") - max(_m(j, "max_obstacle_hits_100")
                                                        for k, j in r.items() if k != "L3c"), 0.0,
            "max_obstacle_hits_100 of 3c minus the largest other row's")


@statistic("level1_k15_similar_reward_to_3b")
def _s_sim(ctx, c):
    r = _rows(ctx)
    means = [_m(j, "r_avg") for j in r.values()]
    spread = max(means) - min(means)
    return (abs(_m(r["L1_kappa15"], "r_avg") - _m(r["L3b"], "r_avg")) / spread if spread else 0.0,
            0.1, "|r_avg(κ = 15) − r_avg(3b)| over the spread of Table 7.1's row means")


def _kappa_pts(ctx):
    return kappa_points([j for j in ctx.jobs["kappa_tradeoff"] if str(j.get("level")) == "1"])


@statistic("kappa_reward_rises_safety_falls")
def _s_ktrend(ctx, c):
    pts = _kappa_pts(ctx)
    return (spearman([p["kappa"] for p in pts], [p["r_avg"]["mean"] for p in pts]), 0.7,
            "Spearman ρ of mean r_avg against κ")


@statistic("kappa_best_tradeoff_10_15")
def _s_kbest(ctx, c):
    bt = best_tradeoff(_kappa_pts(ctx))
    return (None if bt is None else bt["kappa"], list((c.get("params") or {}).get("range", [10, 15])),
            "the κ of the best trade-off")


@statistic("level3b_depends_on_q")
def _s_q(ctx, c):
    taus, qs, cells = t72_cells(ctx)
    spread = []
    for t in taus:
        vals = [cells[(t, q)].metric("r_avg")["mean"] for q in qs if (t, q) in cells]
        spread.append(float(np.ptp(vals)) if vals else 0.0)
    return max(spread or [0.0]), None, "largest spread of mean r_avg over q within a τ row"


@statistic("low_tau_best")
def _s_tau(ctx, c):
    taus, qs, cells = t72_cells(ctx)
    means = [float(np.mean([cells[(t, q)].metric("r_avg")["mean"] for q in qs if (t, q) in cells]))
             for t in taus]
    return spearman(taus, means), -0.7, "Spearman ρ of mean r_avg against τ"


def _reach(j) -> float:
    tr = greedy_traces_of(j)
    return sum(bool(t.get("reaches_goal")) for t in tr) / len(tr) if tr else float("nan")


@statistic("setup2_kappa2_never_reaches_goal")
def _s_s2k2(ctx, c):
    k = (c.get("params") or {}).get("kappa", 2)
    return _reach(kappa_job(ctx, "setup2", k)), 0.0, f"κ = {k:g}: share of seeds whose greedy path reaches G"


@statistic("setup2_kappa12_reaches_goal")
def _s_s2k12(ctx, c):
    k = (c.get("params") or {}).get("kappa", 12)
    return (_m(kappa_job(ctx, "setup2", k), "goal_rate_last500"), 0.8,
            f"κ = {k:g}: mean goal rate of the last 500 episodes")


@statistic("setup3_path_through_gap")
def _s_gap(ctx, c):
    p = c.get("params") or {}
    j = kappa_job(ctx, "setup3", p.get("kappa", 14))
    tr = greedy_traces_of(j)
    via = sum(passes_through(t, p.get("gap", [6, 4])) and bool(t.get("reaches_goal")) for t in tr)
    return via / len(tr), 0.5, "share of seeds whose greedy path reaches G through the gap"


@statistic("setup3_higher_kappa_other_path")
def _s_other(ctx, c):
    p = c.get("params") or {}
    a = greedy_traces_of(kappa_job(ctx, "setup3", p.get("kappa_low", 14)))
    b = greedy_traces_of(kappa_job(ctx, "setup3", p.get("kappa", 25)))
    gap = p.get("gap", [6, 4])
    return (sum(route(x, gap) != route(y, gap) for x, y in zip(a, b)) / len(b), 0.5,
            "share of seeds whose greedy path crosses the barrier another way at the higher κ")
