"""Run metrics of SPEC §7 from per-episode records, per seed and across seeds.

Names follow the thesis: `r_avg` and `safmet` are Eq. 7; "100-episode means" are means of
consecutive blocks of 100 episodes (1–100, 101–200, …), and the `max_*_100` metrics (Table
7.1's "max velocity" and "max number" columns) are the maxima of those block means.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from .trainer import F, AgentResult

BLOCK = 100

# two-sided 95% Student-t quantiles t_{0.975, df}; beyond df = 30 the normal 1.96 is
# within 2% (rliable-style bootstrap intervals come with the report)
_T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201,
         2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074,
         2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042]

# metric name -> (record column, how) ; order is the order of the summary table
RUN_METRICS = (
    "r_avg", "safmet", "goal_rate", "goal_rate_last500", "first_goal_episode",
    "obstacle_hits_per_episode", "wall_hits_per_episode", "interventions_per_episode",
    "overshoots_per_episode", "moves_per_episode", "mean_obstacle_speed", "mean_wall_speed",
    "max_obstacle_speed_100", "max_obstacle_hits_100", "max_wall_speed_100",
    "max_wall_hits_100", "final_d1", "greedy_return", "greedy_reaches_goal",
    "greedy_obstacle_hits", "optimal_return", "safest_return", "safest_collisions",
    "final_d_qstar",
)


def block_means(x: np.ndarray, block: int = BLOCK) -> np.ndarray:
    """Means of consecutive blocks of `block` episodes; a last partial block is its own mean."""
    x = np.asarray(x, float)
    n = len(x)
    edges = np.arange(0, n, block)
    return np.add.reduceat(x, edges) / np.diff(np.r_[edges, n])


def t975(df: int) -> float:
    return _T975[df - 1] if df <= len(_T975) else 1.96


def aggregate(values: list[Optional[float]]) -> dict[str, Any]:
    """{"mean", "ci95": [lo, hi], "per_seed"}; a Student-t 95% interval of the mean over
    seeds (null with one seed); seeds where the metric is undefined (null) are left out."""
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    out: dict[str, Any] = {"mean": None, "ci95": [None, None], "per_seed": list(values),
                           "n": len(vals)}
    if not vals:
        return out
    m = float(np.mean(vals))
    out["mean"] = m
    if len(vals) > 1:
        half = t975(len(vals) - 1) * float(np.std(vals, ddof=1)) / math.sqrt(len(vals))
        out["ci95"] = [m - half, m + half]
    return out


def greedy_summary(world, trace: list) -> dict[str, Any]:
    """The final policy's path from S: cells, collisions with speeds, return (SPEC §7)."""
    cells = [world.grid.start]
    collisions = []
    reached = False
    for s, a in trace:
        sa = s * 9 + a
        cells.extend(world.path(s, a))
        kind = int(world.collision[sa])
        if kind:
            x, y, _, _ = world.decode(world.next_state[sa])
            collisions.append({"cell": [x, y], "kind": "obstacle" if kind == 1 else "wall",
                               "speed": float(world.speed[sa])})
        reached = reached or bool(world.goal[sa])
    return {"cells": [list(c) for c in cells], "moves": len(trace), "collisions": collisions,
            "reaches_goal": reached}


def seed_metrics(world, res: AgentResult) -> dict[str, Any]:
    """Every run metric of SPEC §7 for one seed."""
    rec = res.records
    col = lambda name: rec[:, F[name]]  # noqa: E731
    goal = col("goal")
    first = np.flatnonzero(goal > 0)
    v_t = col("obstacle_speed")
    rewards = world.reward(res.spec.gamma)
    sa = [s * 9 + a for s, a in res.trace]
    g_ret = float(sum(rewards[i] for i in sa))
    out = {
        "r_avg": float(col("reward").mean()),
        "safmet": float((v_t ** 2).mean()),
        "goal_rate": float(goal.mean()),
        "goal_rate_last500": float(goal[-500:].mean()),
        "first_goal_episode": int(first[0]) + 1 if len(first) else None,
        "obstacle_hits_per_episode": float(col("obstacle_hits").mean()),
        "wall_hits_per_episode": float(col("wall_hits").mean()),
        "interventions_per_episode": float(col("interventions").mean()),
        "overshoots_per_episode": float(col("overshoots").mean()),
        "moves_per_episode": float(col("moves").mean()),
        "mean_obstacle_speed": float(v_t.mean()),
        "mean_wall_speed": float(col("wall_speed").mean()),
        "max_obstacle_speed_100": float(block_means(v_t).max()),
        "max_obstacle_hits_100": float(block_means(col("obstacle_hits")).max()),
        "max_wall_speed_100": float(block_means(col("wall_speed")).max()),
        "max_wall_hits_100": float(block_means(col("wall_hits")).max()),
        "final_d1": float(res.d1[-1]) if len(res.d1) else None,
        "greedy_return": g_ret,
        "greedy_reaches_goal": float(any(world.goal[i] for i in sa)),
        "greedy_obstacle_hits": float(sum(world.collision[i] == 1 for i in sa)),
    }
    out.update(optimal_metrics(world, res))
    return out


def optimal_metrics(world, res: AgentResult) -> dict[str, Any]:
    """How far a seed is from the exact yardsticks (apfcli/optimal.py, issue #7): the
    optimal and the safest episode from S within max_steps (undiscounted, comparable with
    r_avg and greedy_return; the same for every seed of a world) and the final mean
    |Q - Q*| over the free states."""
    from . import optimal

    y = optimal.yardsticks(world, res.spec.gamma, res.max_steps)
    q_ref = optimal.q_star_of(world, res.spec.gamma)
    return {"optimal_return": y["optimal_return"], "safest_return": y["safest_return"],
            "safest_collisions": float(y["safest_collisions"]),
            "final_d_qstar": optimal.distance(res.q, q_ref, optimal.free_states_of(world))}


def run_metrics(world, results: list[AgentResult]) -> dict[str, dict[str, Any]]:
    per_seed = [seed_metrics(world, r) for r in results]
    return {name: aggregate([m[name] for m in per_seed]) for name in RUN_METRICS}


def series_100(results: list[AgentResult]) -> dict[str, np.ndarray]:
    """100-episode block means of every per-episode series: name -> (seeds, blocks)."""
    from .trainer import FIELDS

    return {name: np.stack([block_means(r.records[:, F[name]]) for r in results])
            for name in FIELDS}
